//! `rigloop-estimator`: the estimator process of `rigloop run` (started by the supervisor). It
//! runs the same [`Campaign`] as `rigloop solo`, with the plant process as its rig
//! ([`ipc_rig::IpcRig`]), sends every cycle's errors to the recorder, and writes the campaign's
//! results into the run directory (its summary, without timing, to `pipeline/estimator.json`).

mod ipc_rig;

use ipc_rig::IpcRig;
use rigloop_estimator::{record, Campaign, CampaignSetup, CheckpointError, Event, LawPlanner, SetupError};
use rigloop_launch::{Mode, ProcessArgs};
use rigloop_protocol::{Channel, ServiceSpec, PACED_AHEAD};
use rigloop_rig::{Phase, Rig, RigError};
use rigloop_rundir::{Convergence, ProcessError, RunDir, RunDirError};
use rigloop_runtime::process::{handshake, pin_if_spinning, process_main, SpinRole};
use rigloop_runtime::runtime::PlayStreamer;
use rigloop_runtime::stats::StatsWriter;
use rigloop_runtime::{IpcError, RunIpc};
use std::time::Duration;

/// Why the estimator process failed.
#[derive(Debug, thiserror::Error)]
enum EstimatorError {
    /// The run directory could not be read or written (exit 2 when reading, 3 when writing).
    #[error(transparent)]
    RunDir(#[from] RunDirError),
    /// The scenario could not be set up (bad input, exit 2).
    #[error(transparent)]
    Setup(#[from] SetupError),
    /// The transport failed or a peer died (exit 3); the transport's error is the source, so a
    /// sequence gap's lost blocks reach the supervisor.
    #[error("{0}")]
    Ipc(#[from] IpcError),
    /// The rig failed (exit 3).
    #[error(transparent)]
    Rig(#[from] RigError),
    /// The checkpoint of a resumed run cannot be restored (exit 2).
    #[error("{path}: {source}")]
    Checkpoint {
        /// The checkpoint file.
        path: String,
        /// Why it was refused.
        source: CheckpointError,
    },
}

impl EstimatorError {
    fn exit_code(&self) -> u8 {
        match self {
            EstimatorError::Setup(_)
            | EstimatorError::RunDir(RunDirError::Scenario(_))
            | EstimatorError::Checkpoint { .. } => 2,
            _ => 3,
        }
    }
}

fn run_estimator(args: &ProcessArgs) -> Result<(), EstimatorError> {
    pin_if_spinning(args, SpinRole::Estimator);
    let dir = RunDir::new(&args.run_dir);
    let scenario = dir.read_scenario()?;
    let handover = dir.read_handover()?;
    let channels = handover.channels.clone();
    let (target, truths) = record::target(handover);
    let setup = CampaignSetup::new(&scenario, channels.input_names(), channels.output_names(), target)?;
    let block = scenario.block;

    let run = RunIpc::new(args.run_id, "estimator")?;
    let drive = run.publisher(Channel::Drive, ServiceSpec::signal(block, setup.n_in))?;
    let response = run.subscriber(Channel::Response, ServiceSpec::signal(block, setup.n_out))?;
    let mut stats = StatsWriter::new(&run, Channel::EstimatorStats)?;
    handshake(&run, drive.service(), 1, |t| drive.wait_for_peers(1, t))?;
    let publisher = stats.publisher();
    handshake(&run, publisher.service(), 1, |t| publisher.wait_for_peers(1, t))?;
    handshake(&run, response.service(), 1, |t| response.wait_for_peers(1, t))?;
    let name = &scenario.name;
    if let Some(g) = rigloop_runtime::realtime::harden_if_asked("estimator", args.rt_priority) {
        let grant = rigloop_rundir::RtGrant { mlockall: g.mlockall, sched_fifo: g.sched_fifo, priority: g.priority };
        dir.write_rt_grant("estimator", &grant)?;
    }
    let window = match args.mode {
        Mode::Free => 1,
        Mode::Paced => PACED_AHEAD,
    };
    let mut streamer = PlayStreamer::new(drive, response, args.wait, window);
    if !args.inject.is_empty() {
        streamer.set_injector(rigloop_runtime::inject::Injector::arm(&args.run_dir, &args.inject));
    }
    let mut rig = IpcRig::new(run, streamer, stats);

    // A checkpoint in pipeline/ means `rigloop run --resume`: go on where the last estimator
    // stopped (a fresh run starts with an empty pipeline/). It is rewritten atomically after
    // identification and after every cycle (`docs/reliability.md`).
    let checkpoint = dir.pipeline_dir().join("estimator.ckpt");
    let planner = LawPlanner::from_spec(&scenario.iteration);
    let mut campaign = match std::fs::read(&checkpoint) {
        Ok(bytes) => {
            let c = Campaign::resume(&setup, planner, &bytes)
                .map_err(|source| EstimatorError::Checkpoint { path: checkpoint.display().to_string(), source })?;
            if !args.quiet {
                eprintln!("{name}: resumed after cycle {} from {}", c.history().len(), checkpoint.display());
            }
            c
        }
        Err(_) => {
            // a campaign started `--from` an earlier run: the supervisor left what it starts from
            let (table, drive) = dir.read_start()?;
            let frf = match table {
                Some(t) => {
                    Some(record::frf_from_table(&t, &setup.outputs, &setup.inputs, setup.id_n, setup.dt).map_err(
                        |message| RunDirError::Handover {
                            path: dir.pipeline_dir().join(rigloop_rundir::START_FRF),
                            message,
                        },
                    )?)
                }
                None => None,
            };
            let start = rigloop_estimator::Start { frf, drive };
            Campaign::starting_from(&setup, planner, start)
                .map_err(|e| RunDirError::Handover { path: dir.pipeline_dir(), message: e.to_string() })?
        }
    };
    // written with fsync: a slow disk must not look like a stall
    let save = |campaign: &Campaign<'_>| -> Result<(), EstimatorError> {
        rigloop_runtime::heartbeat::busy(|| -> Result<(), EstimatorError> {
            if campaign.checkpointable() {
                rigloop_rundir::write_atomic_with(&checkpoint, |w| campaign.write_checkpoint(w).map(|_| ()))?;
            }
            Ok(())
        })
    };
    while let Some(play) = campaign.next_play() {
        rigloop_runtime::heartbeat::beat();
        if rigloop_runtime::stop::requested().is_some() {
            break;
        }
        rigloop_runtime::heartbeat::set_position(play.request.phase as u32, play.request.cycle);
        if !args.quiet && play.request.phase == Phase::Identification {
            eprintln!("{name}: identification play {}", play.request.cycle + 1);
        }
        let outcome = rig.play(&play.request, play.drive, play.response);
        let completed = match rigloop_runtime::heartbeat::busy(|| campaign.complete(outcome)) {
            // SIGINT/SIGTERM: the interrupted play is dropped, everything finished is kept.
            Err(_) if rigloop_runtime::stop::requested().is_some() => break,
            other => other?,
        };
        rigloop_runtime::heartbeat::beat();
        match completed {
            Some(Event::Identified) if !args.quiet => {
                let frf = campaign.frf().expect("identified");
                let active = frf.active.iter().filter(|a| **a).count();
                eprintln!("{name}: FRF identified on {active} of {} lines", frf.lines());
                save(&campaign)?;
            }
            Some(Event::Identified) => save(&campaign)?,
            Some(Event::Iteration(r)) => {
                if !args.quiet {
                    let errs: Vec<String> = r.error_pct.iter().map(|e| format!("{e:.4}")).collect();
                    eprintln!(
                        "{name}: iteration {:>3}: error % [{}] united {:.4}",
                        r.iteration,
                        errs.join(", "),
                        r.united_error_pct
                    );
                }
                rig.record_iteration(&r)?;
                save(&campaign)?;
            }
            _ => {}
        }
    }
    let mut result = campaign.finish();
    // the truths (clean target, true force) reach only the final report
    result.judge(&setup, &truths);
    rig.finish(Duration::from_secs(5))?;
    rigloop_runtime::heartbeat::beat();
    if !args.quiet {
        eprintln!("{name}: writing the results to {}", args.run_dir.display());
    }
    let results = record::results(&scenario, &setup, &result, &channels, &truths);
    rigloop_runtime::heartbeat::busy(|| dir.write_results(&results, &channels, Convergence::Recorded))?;
    let summary = record::summary(&setup, &result, &channels, 0.0, 3, &args.run_dir.display().to_string());
    rigloop_rundir::write_json(&dir.estimator_summary(), &summary)?;
    Ok(())
}

fn main() -> std::process::ExitCode {
    rigloop_runtime::stop::install();
    process_main("estimator", run_estimator, EstimatorError::exit_code, |args, message, lost_blocks| {
        let error = ProcessError { message: message.to_string(), lost_blocks };
        RunDir::new(&args.run_dir).write_process_error("estimator", &error)
    })
}
