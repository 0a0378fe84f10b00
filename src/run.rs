//! `rigloop run`: the campaign as three supervised processes over iceoryx2 (being built).

use crate::error::CliError;
use crate::load::ScenarioArgs;
use crate::summary::Summary;

/// Pipeline options of `rigloop run`.
#[derive(Debug, Clone, clap::Args)]
pub struct PipelineArgs {
    /// free: lock-step, one block in flight; paced: blocks on an absolute real-time schedule.
    #[arg(long, default_value = "free", value_parser = ["free", "paced"])]
    pub mode: String,
    /// Paced mode: multiple of real time (block period = block * dt / pace).
    #[arg(long, default_value_t = 1.0)]
    pub pace: f64,
    /// spin: busy polling (plant and estimator only); event: iceoryx2 events and WaitSet.
    #[arg(long, default_value = "spin", value_parser = ["spin", "event"])]
    pub wait: String,
}

/// Runs the campaign as three processes.
pub fn run(_scenario: &ScenarioArgs, _pipeline: &PipelineArgs) -> Result<Summary, CliError> {
    Err(CliError::runtime("rigloop run: the process pipeline is not built yet; use rigloop solo"))
}
