//! `rigloop solo`: the whole campaign in this process, on the simulated rig, with the same
//! library code the processes use, then the run directory and the summary.

use crate::error::CliError;
use crate::load::{load, ScenarioArgs};
use crate::prepare::{prepare, Prepared};
use crate::progress::Progress;
use rigloop_estimator::{record, Campaign, CampaignResult, Event, LawPlanner, Observer};
use rigloop_rig::Rig as _;
use rigloop_rundir::{Convergence, RunDir, Summary};
use std::time::Instant;

/// A finished in-process campaign.
pub struct SoloOutcome {
    /// The campaign it ran.
    pub prepared: Prepared,
    /// Its result.
    pub result: CampaignResult,
}

/// Runs a prepared campaign on its simulated rig. A SIGINT/SIGTERM noted by
/// `rigloop_runtime::stop` (installed by `solo`) ends it between plays with status `interrupted`
/// and everything finished so far in the result.
pub fn run_prepared(mut prepared: Prepared, observer: &mut dyn Observer) -> Result<SoloOutcome, CliError> {
    let mut rig = prepared.rig()?;
    let planner = LawPlanner::from_spec(&prepared.setup.spec.iteration);
    let start = std::mem::take(&mut prepared.start);
    let mut campaign = Campaign::starting_from(&prepared.setup, planner, start).map_err(CliError::input)?;
    let hint = campaign.plays_hint();
    loop {
        let (played, at_most) = campaign.rig_samples();
        let Some(play) = campaign.next_play() else { break };
        if rigloop_runtime::stop::requested().is_some() {
            break;
        }
        observer.rig_progress(played, at_most);
        observer.play_started(&play.request, hint);
        let outcome = rig.play(&play.request, play.drive, play.response);
        match campaign.complete(outcome).map_err(CliError::runtime)? {
            Some(Event::Identified) => observer.identified(campaign.frf().expect("identified")),
            Some(Event::Iteration(record)) => observer.iteration(&record),
            None => {}
        }
    }
    let mut result = campaign.finish();
    result.judge(&prepared.setup, &prepared.truths);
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
    let results = record::results(&p.scenario, &p.setup, &outcome.result, &p.channels, &p.truths);
    dir.write_results(&results, &p.channels, Convergence::Write).map_err(CliError::runtime)?;
    let _ = std::fs::remove_dir(dir.pipeline_dir());
    let summary = summary();
    dir.write_summary(&summary).map_err(CliError::runtime)?;
    crate::report::render_or_warn(dir.path());
    Ok(summary)
}

/// The `solo` command: returns the summary (already written to the run directory).
pub fn solo(args: &ScenarioArgs, from: &crate::from::FromArgs) -> Result<Summary, CliError> {
    let t0 = Instant::now();
    rigloop_runtime::stop::install();
    let mut prepared = prepare(load(args)?)?;
    prepared.start_from(from)?;
    let scenario = &prepared.scenario;
    let mut progress = Progress::new(&scenario.name, scenario.iteration.tolerance_pct, args.quiet);
    let inputs = crate::outdir::inputs_of(args, scenario);
    let dir = crate::outdir::choose(args.out.as_deref(), args.force, &scenario.name, &inputs)?;
    let outcome = run_prepared(prepared, &mut progress)?;
    progress.finish();
    let run_dir = dir.path().display().to_string();
    if !args.quiet {
        // long cycles take seconds to write: say what is going on
        eprintln!("{}: writing the run directory {run_dir}", outcome.prepared.setup.spec.name);
    }
    let summary = write_run_dir(&dir, &outcome, || {
        let p = &outcome.prepared;
        let mut s = record::summary(&p.setup, &outcome.result, &p.channels, t0.elapsed().as_secs_f64(), 1, &run_dir);
        outcome.prepared.annotate(&mut s);
        s
    })?;
    if let Some(sig) = rigloop_runtime::stop::requested() {
        eprintln!(
            "rigloop: interrupted by {} after {}; the results so far are in {}",
            rigloop_runtime::stop::signal_name(sig),
            crate::plural(summary.iterations as u64, "cycle"),
            dir.path().display()
        );
    }
    Ok(summary)
}
