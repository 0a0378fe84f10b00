//! The plant process of `rigloop run`: receive a drive block, integrate it straight into the
//! loaned response sample, publish it. A play starts at (repetition 0, block 0), whose header
//! carries the play's phase, cycle, lead-in and measured repetitions; the integrator keeps its
//! state across blocks and noise streams are per (phase, cycle, channel), so the results equal a
//! whole-cycle play bit for bit.
//!
//! Paced mode: within a play, block `b` is due at `t0 + b * period` (`t0` the arrival of the
//! play's first block, `period = block * dt / pace`); the plant waits for the slot (sleep, then
//! spin in spin mode), and a block not queued at its slot is a deadline miss (processed when it
//! arrives, so results do not change). Every block's lateness goes to the recorder.

use crate::model::{Model, ModelError};
use crate::rig::{SensorNoise, SimulatedRig};
use crate::simulator::Simulator;
use rigloop_shared::ipc::stats::{StatsWriter, KIND_PLANT_BLOCK, PLANT_STATS};
use rigloop_shared::ipc::{
    monotonic_ns, Block, BlockHeader, BlockSubscriber, Channel, IpcError, RunIpc, ServiceSpec, WaitMode,
};
use rigloop_shared::pipeline::{
    check_peers, handshake, load_run_scenario, read_f64_file, sensor_noise_file, wait_until_unsubscribed, Mode,
    ProcessArgs, LIVENESS_PERIOD,
};
use rigloop_shared::play::{Phase, PlayRequest};
use rigloop_shared::scenario::NoiseOn;
use std::time::{Duration, Instant};

/// Queue depth of the drive and response services (the estimator's value).
pub const BLOCK_QUEUE: usize = 16;

/// Why the plant process failed.
#[derive(Debug, thiserror::Error)]
pub enum PlantError {
    /// The run directory's scenario could not be read (bad input, exit 2).
    #[error("{0}")]
    Scenario(String),
    /// The model is invalid (bad input, exit 2).
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The transport failed, a peer died or the protocol was broken (exit 3).
    #[error(transparent)]
    Ipc(#[from] IpcError),
}

impl PlantError {
    /// Exit code of DESIGN 4: 2 for bad input, 3 for runtime failures.
    pub fn exit_code(&self) -> u8 {
        match self {
            PlantError::Ipc(_) => 3,
            _ => 2,
        }
    }
}

fn receive(run: &RunIpc, sub: &mut BlockSubscriber, wait: WaitMode) -> Result<Block, IpcError> {
    loop {
        if let Some(b) = sub.receive(wait, Instant::now() + LIVENESS_PERIOD)? {
            return Ok(b);
        }
        check_peers(run, "the plant waited for a drive block")?;
    }
}

/// Waits until `slot_ns` (monotonic): sleeps, then in spin mode spins the last stretch.
fn wait_until(slot_ns: u64, wait: WaitMode) {
    let now = monotonic_ns();
    if slot_ns <= now {
        return;
    }
    let margin = match wait {
        WaitMode::Spin => 200_000,
        WaitMode::Event => 0,
    };
    if slot_ns - now > margin {
        std::thread::sleep(Duration::from_nanos(slot_ns - now - margin));
    }
    if wait == WaitMode::Spin {
        while monotonic_ns() < slot_ns {
            std::hint::spin_loop();
        }
    }
}

/// The plant process: handshake, then blocks until the estimator's end-of-run block.
pub fn run_plant(args: &ProcessArgs) -> Result<(), PlantError> {
    if args.wait == rigloop_shared::ipc::WaitMode::Spin {
        rigloop_shared::pipeline::pin_for_spin(rigloop_shared::pipeline::SpinRole::Plant);
    }
    let (scenario, _) = load_run_scenario(&args.run_dir).map_err(PlantError::Scenario)?;
    let model = Model::from_spec(&scenario.model)?;
    let (n_in, n_out) = (model.n_inputs(), model.n_outputs());
    let block = scenario.block;
    let dt = scenario.dt();
    let with_sensor_noise = scenario.target.noise.as_ref().is_some_and(|n| n.on == NoiseOn::All);
    let run = RunIpc::new(args.run_id, "plant")?;
    let mut drive =
        run.subscriber(Channel::Drive, ServiceSpec { block, channels: n_in, buffer: BLOCK_QUEUE }, args.wait)?;
    let mut response = run.publisher(Channel::Response, ServiceSpec { block, channels: n_out, buffer: BLOCK_QUEUE })?;
    let mut stats = StatsWriter::new(&run, PLANT_STATS)?;
    handshake(&run, response.service(), 1, |t| response.wait_for_peers(1, t))?;
    handshake(&run, stats.publisher().service(), 1, |t| stats.publisher().wait_for_peers(1, t))?;
    handshake(&run, drive.service(), 1, |t| drive.wait_for_peers(1, t))?;

    let period_ns = (block as f64 * dt / args.pace * 1e9) as u64;
    let paced = args.mode == Mode::Paced;
    let mut rig: Option<SimulatedRig> = None;
    let mut in_play = false;
    let mut play_t0 = 0u64;
    let mut play_index = 0u64;
    let mut diverged = false;
    loop {
        let (blk, lateness, miss) = if paced && in_play {
            let slot = play_t0 + play_index * period_ns;
            wait_until(slot, args.wait);
            match drive.try_receive()? {
                Some(b) => (b, monotonic_ns().saturating_sub(slot), 0.0),
                None => {
                    let b = receive(&run, &mut drive, args.wait)?;
                    (b, monotonic_ns().saturating_sub(slot), 1.0)
                }
            }
        } else {
            (receive(&run, &mut drive, args.wait)?, 0, 0.0)
        };
        let recv_ns = monotonic_ns();
        let h = *blk.header();
        if h.has_flag(BlockHeader::FLAG_END_OF_RUN) {
            break;
        }
        let phase = Phase::from_u32(h.phase).ok_or_else(|| IpcError::Protocol {
            service: drive.service().to_string(),
            reason: format!("phase {} is not a signal phase", h.phase),
        })?;
        if h.repetition == 0 && h.block_index == 0 {
            let rig = match &mut rig {
                Some(r) => r,
                None => {
                    let noise = if with_sensor_noise {
                        let path = sensor_noise_file(&args.run_dir);
                        let sigma = read_f64_file(&path).map_err(|e| {
                            PlantError::Scenario(format!("{}: cannot read the sensor noise: {e}", path.display()))
                        })?;
                        Some(SensorNoise { seed: scenario.seed, sigma })
                    } else {
                        None
                    };
                    rig.insert(SimulatedRig::new(Simulator::new(&model, dt), noise))
                }
            };
            rig.begin(&PlayRequest { phase, cycle: h.cycle, lead_in: h.lead_in, measured: h.measured });
            in_play = true;
            play_t0 = recv_ns;
            play_index = 0;
            diverged = false;
        }
        let Some(rig) = rig.as_mut().filter(|_| in_play) else {
            return Err(IpcError::Protocol {
                service: drive.service().to_string(),
                reason: format!(
                    "block {} of repetition {} arrived before the start of its play",
                    h.block_index, h.repetition
                ),
            }
            .into());
        };
        let measured = h.repetition >= h.lead_in;
        let valid = h.valid_samples as usize;
        let input = blk.valid();
        let compute_ns = response.publish_with(|rh, out| {
            *rh = h;
            rh.flags &= BlockHeader::FLAG_LAST_BLOCK_OF_CYCLE;
            let t0 = monotonic_ns();
            if !diverged {
                let dst = &mut out[..valid * n_out];
                if rig.process_block(input, dst, measured).is_err() {
                    diverged = true;
                }
            }
            if diverged {
                out.fill(0.0);
                rh.flags |= BlockHeader::FLAG_DIVERGED;
            }
            monotonic_ns() - t0
        })?;
        drop(blk);
        let late = if paced { lateness as f64 } else { -1.0 };
        stats.push(KIND_PLANT_BLOCK, [recv_ns.saturating_sub(h.publish_ns) as f64, compute_ns as f64, late, miss])?;
        play_index += 1;
        let last_rep = h.repetition + 1 >= h.lead_in + h.measured;
        if last_rep && h.block_index + 1 >= h.blocks_per_cycle {
            in_play = false;
            stats.flush()?;
        }
    }
    stats.finish()?;
    wait_until_unsubscribed(stats.publisher(), Duration::from_secs(5));
    Ok(())
}
