//! `rigloop solo`: the whole campaign in this process, on the simulated rig, with the same
//! library code the processes use, then the run directory and the summary.

use crate::error::CliError;
use crate::load::{load, ScenarioArgs};
use crate::prepare::{prepare, Prepared};
use crate::progress::Progress;
use rigloop_estimator::{run_campaign, CampaignResult, LawPlanner, Observer};
use rigloop_rundir::{Convergence, RunDir, Summary};
use std::time::Instant;

/// A finished in-process campaign.
pub struct SoloOutcome {
    /// The campaign it ran.
    pub prepared: Prepared,
    /// Its result.
    pub result: CampaignResult,
}

/// Runs a prepared campaign on its simulated rig.
pub fn run_prepared(prepared: Prepared, observer: &mut dyn Observer) -> Result<SoloOutcome, CliError> {
    let mut rig = prepared.rig();
    let planner = LawPlanner::from_spec(&prepared.setup.scenario.iteration);
    let result = run_campaign(&prepared.setup, planner, &mut rig, observer).map_err(CliError::runtime)?;
    Ok(SoloOutcome { prepared, result })
}

/// Writes the run directory: results, then the summary that `summary` builds once they are on
/// disk (so its wall time covers them, as `rigloop run`'s does), then the plots.
pub fn write_run_dir(
    dir: &RunDir,
    outcome: &SoloOutcome,
    summary: impl FnOnce() -> Summary,
) -> Result<Summary, CliError> {
    dir.create().map_err(CliError::runtime)?;
    let p = &outcome.prepared;
    dir.write_results(&p.setup, &outcome.result, &p.channels, Convergence::Write).map_err(CliError::runtime)?;
    let _ = std::fs::remove_dir(dir.pipeline_dir());
    let summary = summary();
    dir.write_summary(&summary).map_err(CliError::runtime)?;
    crate::report::render_or_warn(dir.path());
    Ok(summary)
}

/// The `solo` command: returns the summary (already written to the run directory).
pub fn solo(args: &ScenarioArgs) -> Result<Summary, CliError> {
    let t0 = Instant::now();
    let prepared = prepare(load(args)?)?;
    let scenario = &prepared.setup.scenario;
    let mut progress = Progress::new(&scenario.name, scenario.iteration.tolerance_pct, args.quiet);
    let dir = crate::outdir::choose(args.out.as_deref(), args.force, &scenario.name)?;
    let outcome = run_prepared(prepared, &mut progress)?;
    progress.finish();
    let run_dir = dir.path().display().to_string();
    write_run_dir(&dir, &outcome, || {
        let mut s = Summary::new(&outcome.prepared.setup, &outcome.result, t0.elapsed().as_secs_f64(), 1, &run_dir);
        outcome.prepared.annotate(&mut s);
        s
    })
}
