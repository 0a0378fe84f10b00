//! `rigloop solo`: the whole campaign in this process, on the simulated rig, with the same
//! library code the processes use, then the run directory and the summary.

use crate::error::CliError;
use crate::load::{load, ScenarioArgs};
use crate::progress::Progress;
use crate::rundir;
use crate::summary::Summary;
use rigloop_estimator::{run_campaign, CampaignResult, CampaignSetup, Observer};
use std::path::PathBuf;
use std::time::Instant;

/// A finished in-process campaign.
pub struct SoloOutcome {
    /// The setup it ran.
    pub setup: CampaignSetup,
    /// Its result.
    pub result: CampaignResult,
}

/// Runs a set-up campaign on a simulated rig.
pub fn run_setup(setup: CampaignSetup, observer: &mut dyn Observer) -> Result<SoloOutcome, CliError> {
    let mut rig = setup.rig();
    let result = run_campaign(&setup, &mut rig, observer).map_err(CliError::runtime)?;
    Ok(SoloOutcome { setup, result })
}

/// Writes the run directory: results, then the summary that `summary` builds once they are on
/// disk (so its wall time covers them, as `rigloop run`'s does), then the plots.
pub fn write_run_dir(
    dir: &std::path::Path,
    outcome: &SoloOutcome,
    summary: impl FnOnce() -> Summary,
) -> Result<Summary, CliError> {
    rundir::create(dir)?;
    rundir::write_results(dir, &outcome.setup, &outcome.result)?;
    let summary = summary();
    rundir::write_summary(dir, &summary)?;
    crate::report::render_or_warn(dir);
    Ok(summary)
}

/// The `solo` command: returns the summary (already written to the run directory).
pub fn solo(args: &ScenarioArgs) -> Result<Summary, CliError> {
    let t0 = Instant::now();
    let loaded = load(args)?;
    let setup = CampaignSetup::new(&loaded.scenario, loaded.measured)?;
    let mut progress = Progress::new(&setup.scenario.name, setup.scenario.iteration.tolerance_pct, args.quiet);
    let outcome = run_setup(setup, &mut progress)?;
    progress.finish();
    let dir: PathBuf = args.out.clone().unwrap_or_else(|| rundir::default_run_dir(&outcome.setup.scenario.name));
    let run_dir = dir.display().to_string();
    write_run_dir(&dir, &outcome, || {
        Summary::new(&outcome.setup.scenario, &outcome.result, t0.elapsed().as_secs_f64(), 1, &run_dir)
    })
}
