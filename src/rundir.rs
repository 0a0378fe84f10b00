//! The run directory of DESIGN section 6; the writers live in the estimator crate (the estimator
//! process writes its results itself), wrapped here with the orchestrator's error type.

use crate::error::CliError;
use crate::summary::Summary;
use rigloop_estimator::rundir as lib;
use rigloop_estimator::{CampaignResult, CampaignSetup};
use std::path::Path;

pub use lib::{convergence_csv, default_run_dir, frf_csv};

/// Creates the run directory (and `plots/`).
pub fn create(dir: &Path) -> Result<(), CliError> {
    lib::create(dir).map_err(CliError::runtime)
}

/// Writes everything but the plots and the summary.
pub fn write_results(dir: &Path, setup: &CampaignSetup, result: &CampaignResult) -> Result<(), CliError> {
    lib::write_results(dir, setup, result).map_err(CliError::runtime)
}

/// Writes `summary.json` (last: its presence marks a complete run directory).
pub fn write_summary(dir: &Path, summary: &Summary) -> Result<(), CliError> {
    lib::write_summary(dir, summary).map_err(CliError::runtime)
}
