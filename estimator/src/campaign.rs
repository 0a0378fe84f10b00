//! The drive iteration of DESIGN 1.4: identify, invert, then per drive cycle play, measure,
//! correct `D += gain * H+ (T - Y)` until the error meets the tolerance, the cycle budget ends,
//! the loop diverges or the drive limit aborts it. The rig is behind [`Rig`], so the same loop
//! runs in one process (`rigloop solo`) and against the plant process.

use crate::frf::{estimate_h1, plan_identification, FrfMatrix};
use crate::inverse::InverseFrf;
use crate::metrics::{channel_errors_pct, criterion_error, united_error_pct};
use crate::setup::CampaignSetup;
use crate::spectrum::CycleFft;
use num_complex::Complex64;
use rigloop_shared::play::{Phase, PlayRequest};
use rigloop_shared::scenario::Criterion;

/// A rig failure that is not the plant's own divergence.
#[derive(Debug, thiserror::Error)]
pub enum RigError {
    /// The plant state blew up during the play (a campaign outcome, not a fault).
    #[error(transparent)]
    Diverged(#[from] rigloop_plant::Diverged),
    /// The rig could not be reached or failed (a runtime failure).
    #[error("rig failure: {0}")]
    Failure(String),
}

/// Something that plays drive cycles: the simulated rig, or the plant process over IPC.
pub trait Rig {
    /// Plays `drive` (one cycle, inputs interleaved) as `request` says and writes the measured
    /// repetitions (outputs interleaved, back to back) into `response`.
    fn play(&mut self, request: &PlayRequest, drive: &[f64], response: &mut [f64]) -> Result<(), RigError>;
}

impl Rig for rigloop_plant::SimulatedRig {
    fn play(&mut self, request: &PlayRequest, drive: &[f64], response: &mut [f64]) -> Result<(), RigError> {
        rigloop_plant::SimulatedRig::play(self, request, drive, response).map_err(RigError::Diverged)
    }
}

/// How a campaign ended (contract spelling via [`Status::as_str`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// The criterion error met the tolerance.
    Converged,
    /// `max_iterations` cycles played without converging.
    MaxIterations,
    /// Non-finite response, error over twice the best, or three growing iterations.
    Diverged,
    /// The drive limit could not be respected by halving the step.
    Aborted,
}

impl Status {
    /// The contract's spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Converged => "converged",
            Status::MaxIterations => "max-iterations",
            Status::Diverged => "diverged",
            Status::Aborted => "aborted",
        }
    }
}

/// One played drive cycle's errors.
#[derive(Debug, Clone, PartialEq)]
pub struct IterationRecord {
    /// Cycle number (1 = the first drive after identification).
    pub iteration: u32,
    /// Error per output channel, percent.
    pub error_pct: Vec<f64>,
    /// All channels as one vector, percent.
    pub united_error_pct: f64,
    /// The gain actually used for the step that produced this drive (halved by drive limits).
    pub gain_used: f64,
    /// Wall time of the correction that produced this drive, ns (0 for the first).
    pub correction_ns: u64,
}

/// Events for progress display and statistics.
pub trait Observer {
    /// A play is about to start.
    fn play_started(&mut self, _request: &PlayRequest, _plays_total_hint: u32) {}
    /// The FRF was identified and inverted.
    fn identified(&mut self, _frf: &FrfMatrix) {}
    /// A drive cycle was played and evaluated.
    fn iteration(&mut self, _record: &IterationRecord) {}
}

/// An observer that ignores everything.
pub struct NoObserver;
impl Observer for NoObserver {}

/// The correction step behind one small interface, so control laws can be swapped: given the
/// inverse, target, last drive and response, write the unscaled step (`gain` is applied, and
/// halved on drive limits, by the loop).
pub trait CorrectionLaw {
    /// Writes the correction direction for the next drive into `step` (inputs interleaved).
    fn step(&mut self, target: &[f64], drive: &[f64], response: &[f64], step: &mut [f64]);
}

/// The thesis' fixed-FRF law: `step = H+ (T - Y)`, line by line in the frequency domain.
pub struct FixedFrfLaw {
    inverse: InverseFrf,
    fft: CycleFft,
    n_in: usize,
    n_out: usize,
    error: Vec<f64>,
    e_spec: Vec<Vec<Complex64>>,
    d_spec: Vec<Vec<Complex64>>,
}

impl FixedFrfLaw {
    /// A law around an inverse for cycles of `n` samples; buffers are allocated here, once.
    pub fn new(inverse: InverseFrf, n: usize) -> FixedFrfLaw {
        let fft = CycleFft::new(n);
        let lines = fft.lines();
        let (n_in, n_out) = (inverse.n_in, inverse.n_out);
        FixedFrfLaw {
            inverse,
            fft,
            n_in,
            n_out,
            error: vec![0.0; n * n_out],
            e_spec: vec![vec![Complex64::new(0.0, 0.0); lines]; n_out],
            d_spec: vec![vec![Complex64::new(0.0, 0.0); lines]; n_in],
        }
    }

    /// The inverse in use.
    pub fn inverse(&self) -> &InverseFrf {
        &self.inverse
    }
}

impl CorrectionLaw for FixedFrfLaw {
    fn step(&mut self, target: &[f64], _drive: &[f64], response: &[f64], step: &mut [f64]) {
        for ((e, t), y) in self.error.iter_mut().zip(target).zip(response) {
            *e = t - y;
        }
        for i in 0..self.n_out {
            self.fft.forward_channel(&self.error, self.n_out, i, &mut self.e_spec[i]);
        }
        self.inverse.apply(&self.e_spec, &mut self.d_spec);
        for j in 0..self.n_in {
            self.fft.inverse_channel(&self.d_spec[j], step, self.n_in, j, false);
        }
    }
}

/// The outcome of a campaign.
#[derive(Debug, Clone)]
pub struct CampaignResult {
    /// How it ended.
    pub status: Status,
    /// Drive cycles played after identification.
    pub iterations: u32,
    /// Iteration of the final (best) drive; 0 when no drive was played.
    pub best_iteration: u32,
    /// Per-iteration errors.
    pub history: Vec<IterationRecord>,
    /// Final drive: `n` samples, inputs interleaved.
    pub final_drive: Vec<f64>,
    /// Its measured response: `n` samples, outputs interleaved.
    pub final_response: Vec<f64>,
    /// Errors of the final drive per channel, percent.
    pub error_pct: Vec<f64>,
    /// United error of the final drive, percent.
    pub united_error_pct: f64,
    /// Final response against the noise-free target (simulated targets).
    pub clean_error_pct: Option<Vec<f64>>,
    /// Final drive against the true force (simulated targets).
    pub force_error_pct: Option<Vec<f64>>,
    /// The identified FRF.
    pub frf: FrfMatrix,
    /// Its pseudo-inverse.
    pub inverse: InverseFrf,
}

/// Runs a whole campaign on `rig`.
pub fn run_campaign(
    setup: &CampaignSetup,
    rig: &mut dyn Rig,
    observer: &mut dyn Observer,
) -> Result<CampaignResult, RigError> {
    let scn = &setup.scenario;
    let n = setup.n;
    let (n_in, n_out) = (setup.model.n_inputs(), setup.model.n_outputs());
    let it = &scn.iteration;
    let criterion = it.criterion;
    let target = &setup.target.values;

    // Identification.
    let plan = plan_identification(&scn.identification, n, setup.dt, n_in, scn.settle_cycles, scn.seed);
    let total_hint = plan.plays.len() as u32 + it.max_iterations;
    let mut responses = Vec::with_capacity(plan.plays.len());
    for (req, drive) in &plan.plays {
        observer.play_started(req, total_hint);
        let mut resp = vec![0.0; req.measured as usize * n * n_out];
        match rig.play(req, drive, &mut resp) {
            Ok(()) => responses.push(resp),
            Err(RigError::Diverged(_)) => {
                // Identification itself blew up: nothing to invert, no drive played.
                let frf = estimate_h1(&plan, &[], n_out);
                let inverse = InverseFrf::new(&frf, it.regularisation);
                return Ok(finish(
                    setup,
                    Status::Diverged,
                    0,
                    0,
                    Vec::new(),
                    vec![0.0; n * n_in],
                    vec![0.0; n * n_out],
                    frf,
                    inverse,
                ));
            }
            Err(e) => return Err(e),
        }
    }
    let frf = estimate_h1(&plan, &responses, n_out);
    drop(responses);
    let inverse = InverseFrf::new(&frf, it.regularisation);
    observer.identified(&frf);
    let mut law = FixedFrfLaw::new(inverse.clone(), n);

    // Iteration.
    let lead_in = setup.cycle_lead_in();
    let first_gain = it.first_gain.unwrap_or(it.gain);
    let zeros_out = vec![0.0; n * n_out];
    let mut drive = vec![0.0; n * n_in];
    let mut step = vec![0.0; n * n_in];
    let mut candidate = vec![0.0; n * n_in];
    let mut response = vec![0.0; n * n_out];
    let mut best: Option<(f64, u32, Vec<f64>, Vec<f64>)> = None;
    let mut history: Vec<IterationRecord> = Vec::new();
    let mut growth_streak = 0;
    let mut last_crit = f64::NAN;
    let mut correction_ns = 0u64;

    let t0 = std::time::Instant::now();
    law.step(target, &drive, &zeros_out, &mut step);
    correction_ns += t0.elapsed().as_nanos() as u64;
    let mut gain = first_gain;
    let mut k: u32 = 0;
    let status = loop {
        // Respect the drive limit by halving the step, up to three times.
        let Some(used) = limited_candidate(&drive, &step, gain, setup.drive_limit.as_deref(), n_in, &mut candidate)
        else {
            break Status::Aborted;
        };
        std::mem::swap(&mut drive, &mut candidate);
        k += 1;
        let req = PlayRequest { phase: Phase::Iteration, cycle: k, lead_in, measured: 1 };
        observer.play_started(&req, total_hint);
        let played = rig.play(&req, &drive, &mut response);
        let finite = match played {
            Ok(()) => response.iter().all(|x| x.is_finite()),
            Err(RigError::Diverged(_)) => false,
            Err(e) => return Err(e),
        };
        let (errors, united) = if finite {
            (channel_errors_pct(target, &response, n_out), united_error_pct(target, &response))
        } else {
            (vec![f64::NAN; n_out], f64::NAN)
        };
        let crit = criterion_error(criterion, &errors, united);
        let record = IterationRecord {
            iteration: k,
            error_pct: errors,
            united_error_pct: united,
            gain_used: used,
            correction_ns,
        };
        observer.iteration(&record);
        history.push(record);
        if !finite {
            break Status::Diverged;
        }
        let best_crit = best.as_ref().map(|b| b.0).unwrap_or(f64::INFINITY);
        if crit < best_crit {
            best = Some((crit, k, drive.clone(), response.clone()));
        }
        if crit <= it.tolerance_pct {
            break Status::Converged;
        }
        if crit > 2.0 * best_crit.min(crit) {
            break Status::Diverged;
        }
        if last_crit.is_finite() && crit > 1.05 * last_crit {
            growth_streak += 1;
        } else {
            growth_streak = 0;
        }
        if growth_streak >= 3 {
            break Status::Diverged;
        }
        last_crit = crit;
        if k >= it.max_iterations {
            break Status::MaxIterations;
        }
        let t0 = std::time::Instant::now();
        law.step(target, &drive, &response, &mut step);
        correction_ns = t0.elapsed().as_nanos() as u64;
        gain = it.gain;
    };
    let (best_iteration, final_drive, final_response) = match best {
        Some((_, i, d, r)) => (i, d, r),
        None => (0, drive, response),
    };
    Ok(finish(setup, status, k, best_iteration, history, final_drive, final_response, frf, inverse))
}

/// Writes `drive + g * step` into `out` for the first `g` in gain, gain/2, gain/4, gain/8 that
/// respects the limit; `None` when none does.
fn limited_candidate(
    drive: &[f64],
    step: &[f64],
    gain: f64,
    limit: Option<&[f64]>,
    n_in: usize,
    out: &mut [f64],
) -> Option<f64> {
    let mut g = gain;
    for _ in 0..4 {
        for ((o, d), s) in out.iter_mut().zip(drive).zip(step) {
            *o = d + g * s;
        }
        let ok = match limit {
            None => true,
            Some(l) => out.chunks_exact(n_in).all(|frame| frame.iter().zip(l).all(|(x, lim)| x.abs() <= *lim)),
        };
        if ok {
            return Some(g);
        }
        g *= 0.5;
    }
    None
}

#[allow(clippy::too_many_arguments)]
fn finish(
    setup: &CampaignSetup,
    status: Status,
    iterations: u32,
    best_iteration: u32,
    history: Vec<IterationRecord>,
    final_drive: Vec<f64>,
    final_response: Vec<f64>,
    frf: FrfMatrix,
    inverse: InverseFrf,
) -> CampaignResult {
    let n_out = setup.model.n_outputs();
    let n_in = setup.model.n_inputs();
    let target = &setup.target.values;
    let error_pct = channel_errors_pct(target, &final_response, n_out);
    let united = united_error_pct(target, &final_response);
    let clean_error_pct = setup.target.clean.as_ref().map(|c| channel_errors_pct(c, &final_response, n_out));
    let force_error_pct = setup.target.force.as_ref().map(|f| channel_errors_pct(f, &final_drive, n_in));
    CampaignResult {
        status,
        iterations,
        best_iteration,
        history,
        final_drive,
        final_response,
        error_pct,
        united_error_pct: united,
        clean_error_pct,
        force_error_pct,
        frf,
        inverse,
    }
}

/// True when a criterion error meets the tolerance.
pub fn meets(criterion: Criterion, errors: &[f64], united: f64, tolerance: f64) -> bool {
    criterion_error(criterion, errors, united) <= tolerance
}
