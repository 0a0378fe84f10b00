//! `rigloop run`: the campaign as three supervised processes over iceoryx2.
//!
//! The supervisor loads the scenario exactly as `solo` does, writes the resolved scenario (and a
//! measured target) into the run directory, cleans stale runs, starts `rigloop-recorder`,
//! `rigloop-plant` and `rigloop-estimator` from the directory of its own executable, and then
//! blocks in `waitpid` (never spins). SIGINT/SIGTERM are forwarded to the children. When a child
//! dies, fails or stalls (its heartbeat stops, `stall_deadline`), the others are killed, the
//! run's shared memory removed and all three started again from the estimator's checkpoint, up to
//! [`MAX_RESTARTS`] times per process; then, or for bad input, the run fails (exit 3, or 2).
//! Whatever happens, the run's shared memory and iceoryx2 root path are removed at the end. On success it
//! merges the estimator's results and the recorder's timing into `summary.json`.

//!
//! [`run`] reads as the campaign goes: the options checked, the run directory prepared
//! ([`setup`]), the run id claimed, then generations of the three processes ([`children`]) until
//! one ends the campaign, each failure booked and judged ([`faults`]), and last the summary.

mod args;
mod children;
mod faults;
mod setup;

pub use args::{parse_fault, PipelineArgs};
pub use children::PROCESSES;
pub use faults::MAX_RESTARTS;
pub use rigloop_runtime::heartbeat::{stall_deadline, STALL_FLOOR, STALL_PERIODS};

/// The directory of the pipeline binaries (see [`crate::binaries`]).
pub use crate::binaries::binary_dir;

use crate::error::CliError;
use crate::load::ScenarioArgs;
use crate::remote::PlantSide;
use children::Generation;
use faults::{FaultLog, Verdict};
use rigloop_launch::{Mode, ProcessArgs, Role};
use rigloop_rundir::{RunDir, Summary};
use rigloop_runtime::heartbeat::Heartbeat;
use rigloop_runtime::{cleanup, cleanup_stale_runs, RunIpc};
use setup::CampaignDir;
use std::path::PathBuf;
use std::time::Instant;

/// Runs the campaign as three processes and returns the merged summary (also in `summary.json`).
pub fn run(
    scenario: &ScenarioArgs,
    pipeline: &PipelineArgs,
    from: &crate::from::FromArgs,
) -> Result<Summary, CliError> {
    let t0 = Instant::now();
    // The options, the plant's side and the binaries, before anything is written.
    if !(pipeline.pace.is_finite() && pipeline.pace > 0.0) {
        return Err(CliError::input(format!("--pace {} is not a positive number", pipeline.pace)));
    }
    let plant_side = PlantSide::new(pipeline.rig.as_deref(), pipeline.auth.as_deref())?;
    if plant_side != PlantSide::Local && !pipeline.inject.is_empty() {
        return Err(CliError::input(
            "--inject cannot be combined with --rig: faults are injected into local processes only",
        ));
    }
    let bins = plant_side.processes(PROCESSES).map(crate::binaries::binary);
    let bins: Vec<PathBuf> = bins.into_iter().collect::<Result<_, _>>()?;

    if let Some(r) = &pipeline.resume {
        let given = [
            (scenario.scenario.is_some(), "--scenario"),
            (scenario.config.is_some(), "--config"),
            (scenario.target.is_some(), "--target"),
            (!scenario.set.is_empty(), "--set"),
            (!scenario.unset.is_empty(), "--unset"),
            (scenario.dt.is_some(), "--dt"),
            (scenario.out.is_some(), "--out"),
            (from.from.is_some(), "--from"),
        ];
        if let Some((_, flag)) = given.iter().find(|(g, _)| *g) {
            return Err(CliError::input(format!(
                "{flag} cannot be combined with --resume: the campaign goes on with the scenario in {}/scenario.toml; start a new run to change it",
                r.display()
            )));
        }
    }
    // The run directory: a fresh campaign's, or the one to resume.
    let CampaignDir { dir, target_channels, mut warnings, realtime, block, dt } =
        setup::campaign_dir(scenario, from, pipeline.resume.as_deref())?;
    let launch = crate::resume::Launch {
        rig: pipeline.rig.clone(),
        auth: pipeline
            .auth
            .as_ref()
            .map(|a| std::path::absolute(a).unwrap_or_else(|_| a.clone()).display().to_string()),
        mode: pipeline.mode.as_str().to_string(),
    };
    if pipeline.resume.is_some() {
        if let Some(before) = crate::resume::Launch::read(&dir)? {
            let shown = dir.path().display();
            match (&before.rig, &pipeline.rig) {
                (Some(rig), None) => {
                    return Err(CliError::input(format!(
                        "{shown}: the campaign ran on the rig host at {rig}; resume it there with `rigloop run --resume {shown}{}` (it does not go on on the local simulator)",
                        before.resume_options()
                    )))
                }
                (None, Some(rig)) => {
                    return Err(CliError::input(format!(
                        "{shown}: the campaign ran on the local simulated rig; --rig {rig} would go on on another rig: resume it without --rig"
                    )))
                }
                _ => {}
            }
            if before.mode != launch.mode {
                warn(
                    &mut warnings,
                    format!("the campaign ran in --mode {}; it goes on in --mode {}", before.mode, launch.mode),
                );
            }
        }
    }
    launch.write(&dir)?;
    let rt_priority = (pipeline.rt || realtime.enabled).then(|| pipeline.rt_priority.unwrap_or(realtime.priority));
    if let Some(p) = pipeline.rt_priority.filter(|_| !(pipeline.rt || realtime.enabled)) {
        warn(
            &mut warnings,
            format!("--rt-priority {p} is ignored: it applies only with --rt (or realtime.enabled in the scenario)"),
        );
    }
    if pipeline.mode == Mode::Free && pipeline.pace != 1.0 {
        warn(&mut warnings, format!("--pace {} is ignored: it applies only with --mode paced", pipeline.pace));
    }

    // The run id, claimed: the run is ours while this process lives (`rigloop clean` and
    // stale-run clean-up of other runs leave it alone); the claim is dropped, and its file
    // removed, on return.
    if let Err(e) = cleanup_stale_runs() {
        eprintln!("warning: stale runs not cleaned: {e}");
    }
    let run_id = match &pipeline.run_id {
        Some(v) => u64::from_str_radix(v.trim(), 16)
            .map_err(|_| CliError::input(format!("--run-id {v} is not a hexadecimal run id")))?,
        None => RunIpc::fresh_run_id(),
    };
    let _owner = rigloop_runtime::owner::RunOwner::claim(run_id, dir.path()).map_err(CliError::runtime)?;
    let args = ProcessArgs {
        run_id,
        run_dir: dir.path().to_path_buf(),
        mode: pipeline.mode,
        pace: pipeline.pace,
        wait: pipeline.wait,
        quiet: scenario.quiet,
        skip_sequence: pipeline.test_skip_sequence,
        rt_priority,
        inject: pipeline.inject.clone(),
    }
    .to_args();
    // Markers of faults fired by an earlier run on this directory (`--resume`) do not count.
    rigloop_runtime::inject::clear(dir.path(), pipeline.inject.len());
    let deadline = stall_deadline(block, dt, pipeline.mode.pace(pipeline.pace));
    children::install_signal_handlers();

    // Generations of the three processes, each started from the estimator's checkpoint after
    // the last one's fault, until one ends the campaign (or a fault ends the run).
    let mut log = FaultLog::new(&pipeline.inject, scenario.quiet);
    log.resume_options = launch.resume_options();
    let mut scheduling;
    let interrupted = loop {
        let heartbeat = Heartbeat::create(run_id).map_err(CliError::runtime)?;
        let started_ns = rigloop_runtime::monotonic_ns();
        let generation = children::generation(&bins, &args, &plant_side, &heartbeat, deadline);
        // what the last generation's loops reported of their scheduling
        scheduling = Some(scheduling_of(&heartbeat));
        let cleaned = cleanup(run_id);
        if let Some(e) = generation.spawn_error {
            return Err(e);
        }
        if let Some(sig) = generation.interrupted {
            check_saved(&generation, &dir, sig)?;
        }
        let Some((child, failure)) = generation.fault() else {
            if let Err(e) = cleaned {
                eprintln!("warning: shared memory of run {run_id:016x} not fully removed: {e}");
            }
            break generation.interrupted;
        };
        // The sentence the failed process (the bridge, for a remote plant) left for us.
        let error = dir.read_process_error(plant_side.error_name(child.role));
        let remote = plant_side != PlantSide::Local;
        match log.failed(child, &failure, &heartbeat, &dir, started_ns, remote, error) {
            Verdict::Stop(e) => return Err(e),
            Verdict::Restart => remove_stale_outputs(&dir),
        }
    };

    // The summary: the estimator's results, the recorder's timing, the faults.
    for w in log.never_fired(&dir) {
        warn(&mut warnings, w);
    }
    let mut summary: Summary = rigloop_rundir::read_json(&dir.estimator_summary()).map_err(CliError::runtime)?;
    let timing = match dir.read_timing() {
        Ok(t) => t,
        // a recorder that had to be killed after an interrupt leaves no timing: report none
        Err(_) if interrupted.is_some() => {
            rigloop_rundir::TimingReport { timing: Default::default(), deadline_misses: None }
        }
        Err(e) => return Err(CliError::runtime(e)),
    };
    summary.timing = Some(timing.timing);
    summary.deadline_misses = timing.deadline_misses;
    if let Some(s) = &scheduling {
        dir.write_scheduling(s).map_err(CliError::runtime)?;
    }
    if let Some(p) = rt_priority {
        let grant = |role| dir.read_rt_grant(role).map_err(CliError::runtime);
        let mut rt = rigloop_rundir::RtSummary::merge(p, grant("plant")?, grant("estimator")?);
        rt.scheduling = scheduling;
        summary.rt = Some(rt);
    }
    plant_side.merge(&dir, &mut summary)?;
    summary.processes = 3;
    summary.run_dir = dir.path().display().to_string();
    summary.target_channels = target_channels;
    summary.warnings.extend(warnings);
    summary.wall_s = t0.elapsed().as_secs_f64();
    summary.faults = log.faults;
    summary.lost_timing_samples = Some(log.lost_timing);
    if pipeline.resume.is_some() || !summary.faults.is_empty() {
        crate::resume::rewrite_convergence(&dir, &summary)?;
    }
    dir.write_summary(&summary).map_err(CliError::runtime)?;
    let _ = std::fs::remove_dir_all(dir.pipeline_dir());
    crate::report::render_or_warn(dir.path());
    if let Some(sig) = interrupted {
        eprintln!(
            "rigloop: interrupted by {} after {} cycle(s); the results so far are in {}",
            rigloop_runtime::stop::signal_name(sig),
            summary.iterations,
            dir.path().display()
        );
    }
    Ok(summary)
}

/// The run's `scheduling` report: what the plant's and the estimator's block loops put in the
/// heartbeat when they started (policy, priority and CPUs read back from the kernel, and how
/// they wait; `rigloop_runtime::wait`), and the kernel's real-time bandwidth from `/proc`.
fn scheduling_of(heartbeat: &Heartbeat) -> rigloop_rundir::SchedulingSummary {
    use rigloop_runtime::wait::{policy_name, rt_throttling};
    let process = |role| {
        heartbeat.sched(role).map(|r| rigloop_rundir::ProcessScheduling {
            policy: policy_name(r.policy),
            priority: r.priority,
            cpus: r.cpus,
            deadline_wait: r.deadline_wait.and_then(|w| w.describe()),
            receive_wait: r.receive_wait.describe(),
        })
    };
    let (plant, estimator) = (process(Role::Plant), process(Role::Estimator));
    let (runtime, period) = rt_throttling();
    rigloop_rundir::SchedulingSummary {
        wait: rigloop_rundir::SchedulingSummary::describe_wait(plant.as_ref(), estimator.as_ref()),
        sched_rt_runtime_us: runtime,
        sched_rt_period_us: period,
        plant,
        estimator,
    }
}

/// Prints warning `w` and keeps it for the summary.
fn warn(warnings: &mut Vec<String>, w: String) {
    eprintln!("warning: {w}");
    warnings.push(w);
}

/// After an interrupt: the estimator wound down and wrote what it finished (merged like a
/// finished run), or the run fails with the signal's exit code.
fn check_saved(generation: &Generation, dir: &RunDir, sig: i32) -> Result<(), CliError> {
    if generation.estimator_finished() && dir.estimator_summary().is_file() {
        return Ok(());
    }
    let name = rigloop_runtime::stop::signal_name(sig);
    Err(CliError::new(rigloop_runtime::stop::exit_code(sig), format!(
            "rigloop run was interrupted by {name} before it could save its results; its processes were stopped and its shared memory removed"
        )))
}

/// What the stricken processes left for their supervisor, stale once they are restarted.
fn remove_stale_outputs(dir: &RunDir) {
    for role in Role::ALL {
        let _ = std::fs::remove_file(dir.process_error(role.as_str()));
    }
    let _ = std::fs::remove_file(dir.estimator_summary());
    let _ = std::fs::remove_file(dir.timing_json());
}
