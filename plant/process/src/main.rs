//! `rigloop-plant`: the plant process of `rigloop run` (started by the supervisor). It builds
//! the rig from the run directory's scenario and hand-over, then serves the [`task::PlantTask`]
//! on every drive block until the estimator ends its stream.

mod task;

use rigloop_launch::ProcessArgs;
use rigloop_plant::{Model, ModelError, SensorNoise, SimulatedRig, Simulator};
use rigloop_protocol::{Channel, ServiceSpec};
use rigloop_rundir::{ProcessError, RunDir, RunDirError};
use rigloop_runtime::process::{handshake, pin_if_spinning, process_main, wait_until_unsubscribed, SpinRole};
use rigloop_runtime::runtime::{serve, Schedule, ServeError};
use rigloop_runtime::stats::StatsWriter;
use rigloop_runtime::{IpcError, RunIpc};
use std::time::Duration;

/// Why the plant process failed.
#[derive(Debug, thiserror::Error)]
enum PlantError {
    /// The run directory could not be read (bad input, exit 2).
    #[error(transparent)]
    RunDir(#[from] RunDirError),
    /// The model is invalid (bad input, exit 2).
    #[error("model: {0}")]
    Model(#[from] ModelError),
    /// The FMU plant failed: it would not instantiate, or a call returned an error status
    /// mid-play (exit 3, with the FMU's message).
    #[error("{0}")]
    Fmu(String),
    /// The transport failed, a peer died or the protocol was broken (exit 3); the transport's
    /// error is the source, so a sequence gap's lost blocks reach the supervisor.
    #[error("{0}")]
    Ipc(#[from] IpcError),
}

impl PlantError {
    fn exit_code(&self) -> u8 {
        match self {
            PlantError::Ipc(_) | PlantError::Fmu(_) => 3,
            _ => 2,
        }
    }
}

fn run_plant(args: &ProcessArgs) -> Result<(), PlantError> {
    pin_if_spinning(args, SpinRole::Plant);
    let dir = RunDir::new(&args.run_dir);
    let scenario = dir.read_scenario()?;
    let handover = dir.read_handover()?;
    let model = Model::from_spec(&scenario.model)?;
    let (dt, block) = (scenario.dt(), scenario.block);
    let noise = handover.sensor_sigma.map(|sigma| SensorNoise { seed: scenario.seed, sigma });
    let sim = Simulator::try_new(&model, dt).map_err(|e| PlantError::Fmu(e.to_string()))?;
    let mut task = task::PlantTask::new(SimulatedRig::new(sim, noise));

    let run = RunIpc::new(args.run_id, "plant")?;
    let mut drive = run.subscriber(Channel::Drive, ServiceSpec::signal(block, model.n_inputs()))?;
    let mut response = run.publisher(Channel::Response, ServiceSpec::signal(block, model.n_outputs()))?;
    let mut stats = StatsWriter::new(&run, Channel::PlantStats)?;
    response.skip_sequence(args.skip_sequence);
    handshake(&run, response.service(), 1, |t| response.wait_for_peers(1, t))?;
    let publisher = stats.publisher();
    handshake(&run, publisher.service(), 1, |t| publisher.wait_for_peers(1, t))?;
    handshake(&run, drive.service(), 1, |t| drive.wait_for_peers(1, t))?;
    if let Some(g) = rigloop_runtime::realtime::harden_if_asked("plant", args.rt_priority) {
        let grant = rigloop_rundir::RtGrant { mlockall: g.mlockall, sched_fifo: g.sched_fifo, priority: g.priority };
        dir.write_rt_grant("plant", &grant)?;
    }

    let period_ns = (block as f64 * dt / args.pace * 1e9) as u64;
    let schedule = Schedule { mode: args.mode, wait: args.wait, period_ns };
    serve(&run, &mut drive, &mut response, &mut stats, schedule, &mut task).map_err(|e| match e {
        ServeError::Ipc(e) => PlantError::Ipc(e),
        ServeError::Task(fault) => PlantError::Fmu(fault.to_string()),
    })?;
    stats.finish()?;
    wait_until_unsubscribed(stats.publisher(), Duration::from_secs(5));
    Ok(())
}

fn main() -> std::process::ExitCode {
    // Ctrl-C reaches the whole process group: keep serving until the estimator ends the stream.
    rigloop_runtime::stop::ignore();
    process_main("plant", run_plant, PlantError::exit_code, |args, message, lost_blocks| {
        let error = ProcessError { message: message.to_string(), lost_blocks };
        RunDir::new(&args.run_dir).write_process_error("plant", &error)
    })
}
