//! The estimator process of `rigloop run`: the same [`run_campaign`] as `rigloop solo`, with the
//! rig behind [`IpcRig`], which streams every drive cycle to the plant process block by block
//! over iceoryx2 and collects the measured repetitions' response blocks.
//!
//! Free mode keeps one block in flight (lock-step); paced mode keeps up to
//! [`PACED_AHEAD`] blocks in flight, since a cycle's whole drive is known before it starts. The
//! rig is deterministic, so the campaign gives the same drive digest as solo.

use crate::campaign::{run_campaign, IterationRecord, Observer, Rig, RigError};
use crate::frf::FrfMatrix;
use crate::setup::{CampaignSetup, SetupError};
use crate::summary::Summary;
use rigloop_shared::ipc::stats::{StatsWriter, ESTIMATOR_STATS, KIND_CONVERGENCE, KIND_RESPONSE};
use rigloop_shared::ipc::{
    monotonic_ns, BlockHeader, BlockPublisher, BlockSubscriber, Channel, IpcError, RunIpc, ServiceSpec, WaitMode,
};
use rigloop_shared::pipeline::{
    check_peers, handshake, load_run_scenario, wait_until_unsubscribed, Mode, ProcessArgs, LIVENESS_PERIOD, PACED_AHEAD,
};
use rigloop_shared::play::{Phase, PlayRequest};
use std::cell::RefCell;
use std::rc::Rc;
use std::time::{Duration, Instant};

/// Queue depth of the drive and response services (more than [`PACED_AHEAD`]).
pub const BLOCK_QUEUE: usize = 16;

/// Why the estimator process failed.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    /// The run directory's scenario could not be read (bad input, exit 2).
    #[error("{0}")]
    Scenario(String),
    /// The scenario could not be set up (bad input, exit 2).
    #[error(transparent)]
    Setup(#[from] SetupError),
    /// The transport failed or a peer died (exit 3).
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// The rig failed (exit 3).
    #[error(transparent)]
    Rig(#[from] RigError),
    /// Writing the results failed (exit 3).
    #[error(transparent)]
    RunDir(#[from] crate::rundir::RunDirError),
}

impl PipelineError {
    /// Exit code of DESIGN 4: 2 for bad input, 3 for runtime failures.
    pub fn exit_code(&self) -> u8 {
        match self {
            PipelineError::Scenario(_) | PipelineError::Setup(_) => 2,
            _ => 3,
        }
    }
}

/// The plant process as a [`Rig`]: drive blocks out, response blocks back.
pub struct IpcRig {
    drive: BlockPublisher,
    response: BlockSubscriber,
    stats: Rc<RefCell<StatsWriter>>,
    wait: WaitMode,
    window: usize,
    block: usize,
    n_in: usize,
    n_out: usize,
    run: Rc<RunIpc>,
}

impl IpcRig {
    /// A rig over the run's drive and response services; `window` blocks may be in flight.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        run: Rc<RunIpc>,
        drive: BlockPublisher,
        response: BlockSubscriber,
        stats: Rc<RefCell<StatsWriter>>,
        wait: WaitMode,
        window: usize,
        block: usize,
        n_in: usize,
        n_out: usize,
    ) -> IpcRig {
        IpcRig { drive, response, stats, wait, window: window.max(1), block, n_in, n_out, run }
    }

    /// Tells the plant that the run is over.
    pub fn end_of_run(&mut self) -> Result<(), IpcError> {
        self.drive.publish_with(|h, _| {
            h.phase = BlockHeader::PHASE_CONTROL;
            h.flags = BlockHeader::FLAG_END_OF_RUN;
            h.valid_samples = 0;
        })
    }

    /// The drive publisher (for waiting until the plant left).
    pub fn drive(&self) -> &BlockPublisher {
        &self.drive
    }

    fn play_blocks(&mut self, request: &PlayRequest, drive: &[f64], response: &mut [f64]) -> Result<bool, IpcError> {
        let (block, n_in, n_out) = (self.block, self.n_in, self.n_out);
        let n = drive.len() / n_in;
        let bpc = n.div_ceil(block);
        let reps = request.repetitions() as usize;
        let total = reps * bpc;
        let (mut sent, mut received) = (0usize, 0usize);
        let mut diverged = false;
        while received < total {
            if sent < total && sent - received < self.window {
                let (rep, b) = (sent / bpc, sent % bpc);
                let start = b * block;
                let valid = block.min(n - start);
                let src = &drive[start * n_in..(start + valid) * n_in];
                self.drive.publish_with(|h, out| {
                    h.phase = request.phase as u32;
                    h.cycle = request.cycle;
                    h.repetition = rep as u32;
                    h.block_index = b as u32;
                    h.blocks_per_cycle = bpc as u32;
                    h.valid_samples = valid as u32;
                    h.lead_in = request.lead_in;
                    h.measured = request.measured;
                    if b + 1 == bpc {
                        h.flags = BlockHeader::FLAG_LAST_BLOCK_OF_CYCLE;
                    }
                    out[..valid * n_in].copy_from_slice(src);
                })?;
                sent += 1;
                continue;
            }
            let blk = loop {
                match self.response.receive(self.wait, Instant::now() + LIVENESS_PERIOD)? {
                    Some(blk) => break blk,
                    None => check_peers(&self.run, "the estimator waited for a response block")?,
                }
            };
            let recv_ns = monotonic_ns();
            let h = *blk.header();
            let (rep, b) = (received / bpc, received % bpc);
            if h.phase != request.phase as u32
                || h.cycle != request.cycle
                || h.repetition as usize != rep
                || h.block_index as usize != b
            {
                return Err(IpcError::Protocol {
                    service: self.response.service().to_string(),
                    reason: format!(
                        "expected phase {} cycle {} repetition {rep} block {b}, got phase {} cycle {} repetition {} block {}",
                        request.phase as u32, request.cycle, h.phase, h.cycle, h.repetition, h.block_index
                    ),
                });
            }
            diverged |= h.has_flag(BlockHeader::FLAG_DIVERGED);
            if rep >= request.lead_in as usize && !diverged {
                let m = rep - request.lead_in as usize;
                let start = b * block;
                let valid = h.valid_samples as usize;
                let dst = &mut response[(m * n + start) * n_out..(m * n + start + valid) * n_out];
                dst.copy_from_slice(&blk.valid()[..valid * n_out]);
            }
            drop(blk);
            self.stats
                .borrow_mut()
                .push(KIND_RESPONSE, [recv_ns.saturating_sub(h.publish_ns) as f64, 0.0, 0.0, 0.0])?;
            received += 1;
        }
        self.stats.borrow_mut().flush()?;
        Ok(diverged)
    }
}

impl Rig for IpcRig {
    fn play(&mut self, request: &PlayRequest, drive: &[f64], response: &mut [f64]) -> Result<(), RigError> {
        match self.play_blocks(request, drive, response) {
            Ok(false) => Ok(()),
            Ok(true) => Err(RigError::Diverged(rigloop_plant::Diverged { sample: 0 })),
            Err(e) => Err(RigError::Failure(e.to_string())),
        }
    }
}

/// Progress on stderr and convergence records to the recorder.
struct PipelineObserver {
    stats: Rc<RefCell<StatsWriter>>,
    quiet: bool,
    scenario: String,
    error: Option<IpcError>,
}

impl Observer for PipelineObserver {
    fn play_started(&mut self, request: &PlayRequest, _total: u32) {
        if !self.quiet && request.phase == Phase::Identification {
            eprintln!("{}: identification play {}", self.scenario, request.cycle + 1);
        }
    }

    fn identified(&mut self, frf: &FrfMatrix) {
        if !self.quiet {
            let active = frf.active.iter().filter(|a| **a).count();
            eprintln!("{}: FRF identified on {active} of {} lines", self.scenario, frf.lines());
        }
    }

    fn iteration(&mut self, r: &IterationRecord) {
        if !self.quiet {
            let errs: Vec<String> = r.error_pct.iter().map(|e| format!("{e:.4}")).collect();
            eprintln!(
                "{}: iteration {:>3}: error % [{}] united {:.4}",
                self.scenario,
                r.iteration,
                errs.join(", "),
                r.united_error_pct
            );
        }
        let mut stats = self.stats.borrow_mut();
        for (c, e) in r.error_pct.iter().enumerate() {
            let row = [r.iteration as f64, c as f64, *e, r.correction_ns as f64];
            if let Err(err) = stats.push(KIND_CONVERGENCE, row) {
                self.error.get_or_insert(err);
            }
        }
        if let Err(err) = stats.flush() {
            self.error.get_or_insert(err);
        }
    }
}

/// The estimator process: set up, handshake, campaign, results into the run directory
/// (`pipeline/estimator.json` holds its [`Summary`], without timing).
pub fn run_estimator(args: &ProcessArgs) -> Result<(), PipelineError> {
    if args.wait == rigloop_shared::ipc::WaitMode::Spin {
        rigloop_shared::pipeline::pin_for_spin(rigloop_shared::pipeline::SpinRole::Estimator);
    }
    let (scenario, measured) = load_run_scenario(&args.run_dir).map_err(PipelineError::Scenario)?;
    let setup = CampaignSetup::new(&scenario, measured)?;
    let (n_in, n_out) = (setup.model.n_inputs(), setup.model.n_outputs());
    let block = scenario.block;
    if let Some(noise) = &setup.sensor_noise {
        let path = rigloop_shared::pipeline::sensor_noise_file(&args.run_dir);
        rigloop_shared::pipeline::write_f64_file(&path, &noise.sigma)
            .map_err(|e| crate::rundir::RunDirError(format!("{}: cannot write: {e}", path.display())))?;
    }
    let run = Rc::new(RunIpc::new(args.run_id, "estimator")?);
    let drive = run.publisher(Channel::Drive, ServiceSpec { block, channels: n_in, buffer: BLOCK_QUEUE })?;
    let response =
        run.subscriber(Channel::Response, ServiceSpec { block, channels: n_out, buffer: BLOCK_QUEUE }, args.wait)?;
    let stats = Rc::new(RefCell::new(StatsWriter::new(&run, ESTIMATOR_STATS)?));
    handshake(&run, drive.service(), 1, |t| drive.wait_for_peers(1, t))?;
    {
        let s = stats.borrow();
        handshake(&run, s.publisher().service(), 1, |t| s.publisher().wait_for_peers(1, t))?;
    }
    handshake(&run, response.service(), 1, |t| response.wait_for_peers(1, t))?;
    let window = match args.mode {
        Mode::Free => 1,
        Mode::Paced => PACED_AHEAD,
    };
    let mut rig = IpcRig::new(run.clone(), drive, response, stats.clone(), args.wait, window, block, n_in, n_out);
    let mut observer =
        PipelineObserver { stats: stats.clone(), quiet: args.quiet, scenario: scenario.name.clone(), error: None };
    let result = run_campaign(&setup, &mut rig, &mut observer)?;
    if let Some(e) = observer.error.take() {
        return Err(e.into());
    }
    rig.end_of_run()?;
    stats.borrow_mut().finish()?;
    crate::rundir::write_data(&args.run_dir, &setup, &result)?;
    let summary = Summary::new(&setup.scenario, &result, 0.0, 3, &args.run_dir.display().to_string());
    let pdir = args.pipeline_dir();
    crate::rundir::write_file(&pdir.join("estimator.json"), &summary.to_json())?;
    wait_until_unsubscribed(rig.drive(), Duration::from_secs(5));
    wait_until_unsubscribed(stats.borrow().publisher(), Duration::from_secs(5));
    Ok(())
}
