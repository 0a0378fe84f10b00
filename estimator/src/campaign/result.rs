//! What a campaign reports: how it ended ([`Status`]), each cycle ([`IterationRecord`]), the
//! whole ([`CampaignResult`], judged against a simulation's truths only here), the rig time it
//! used ([`RigTime`]) and why it stopped early ([`Stagnation`]).

use crate::acceptance::{CycleAcceptance, HeldLast};
use crate::force_bands::{force_error_bands, ForceBand};
use crate::frf::FrfMatrix;
use crate::metrics::{channel_errors_pct, criterion_error};
use crate::setup::{CampaignSetup, DriveAbort, Truths};
use rigloop_scenario::scenario::{Criterion, LawKind};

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
    /// Stopped from outside (a signal) before it ended on its own.
    Interrupted,
}

impl Status {
    /// The contract's spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Converged => "converged",
            Status::MaxIterations => "max-iterations",
            Status::Diverged => "diverged",
            Status::Aborted => "aborted",
            Status::Interrupted => "interrupted",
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
    /// Wall time of the correction that produced this drive, ns (diagnostics only).
    pub correction_ns: u64,
    /// The cycle's durability acceptance per output (`None` for a blown-up cycle, or when the
    /// figures could not be computed: [`CampaignResult::acceptance_problem`] says why).
    pub acceptance: Option<CycleAcceptance>,
    /// Wall time of the acceptance figures of this cycle, ns (diagnostics only).
    pub acceptance_ns: u64,
}

/// The outcome of a campaign.
#[derive(Debug, Clone)]
pub struct CampaignResult {
    /// How it ended.
    pub status: Status,
    /// The correction law asked for (`iteration.law`).
    pub law: LawKind,
    /// The correction law that ran, which `auto` picks (`restoring-force` when a structure is
    /// declared); `None` when no law was built (identification diverged).
    pub law_ran: Option<LawKind>,
    /// Drive cycles played after identification.
    pub iterations: u32,
    /// Iteration of the final (best) drive; 0 when no drive was played.
    pub best_iteration: u32,
    /// Per-iteration errors.
    pub history: Vec<IterationRecord>,
    /// Final drive: `n` samples, inputs interleaved; the best cycle's, all zeros when no cycle
    /// was finished with a finite response.
    pub final_drive: Vec<f64>,
    /// Its measured response: `n` samples, outputs interleaved (zeros with the zero drive).
    pub final_response: Vec<f64>,
    /// Errors of the final drive per channel, percent.
    pub error_pct: Vec<f64>,
    /// United error of the final drive, percent.
    pub united_error_pct: f64,
    /// Final response against the noise-free target (simulated targets, once [`CampaignResult::judge`]d).
    pub clean_error_pct: Option<Vec<f64>>,
    /// Final drive against the true force (simulated targets, once judged).
    pub force_error_pct: Option<Vec<f64>>,
    /// Peak of the final drive over the true force's peak per input (simulated targets, once judged).
    pub drive_peak_ratio: Option<Vec<f64>>,
    /// The noise floor the law estimated per output, percent (noise-aware laws, when it
    /// matters): the campaign converges once the error against the denoised target meets the
    /// tolerance.
    pub noise_floor_pct: Option<Vec<f64>>,
    /// The identified FRF (all lines inactive when identification itself diverged).
    pub frf: FrfMatrix,
    /// What stopped an aborted campaign: the worst sample of the smallest step tried.
    pub abort: Option<DriveAbort>,
    /// Every durability figure of the final drive's response per output, with the verdicts
    /// (`None` when no drive was played or the figures could not be computed).
    pub acceptance: Option<FinalAcceptance>,
    /// Why the acceptance figures are missing for a cycle, the first time it happened.
    pub acceptance_problem: Option<String>,
    /// The stagnation stop ended the campaign (`iteration.stagnation_cycles`; the status is
    /// then [`Status::MaxIterations`]).
    pub stagnated: Option<Stagnation>,
    /// The rig time the campaign used: what a lab pays for.
    pub rig_time: RigTime,
    /// Final drive against the true force, band by band per input (simulated targets, once
    /// judged).
    pub force_error_bands: Option<Vec<Vec<ForceBand>>>,
}

/// Seconds the rig played for a campaign (lead-in repetitions included), identification and
/// drive cycles apart; a play that blew up counts in full, an interrupted one not at all.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RigTime {
    /// Identification plays, s (zero when the FRF came from an earlier run).
    pub identification_s: f64,
    /// Drive cycles, s.
    pub cycles_s: f64,
}

impl RigTime {
    /// Both phases, s.
    pub fn total_s(&self) -> f64 {
        self.identification_s + self.cycles_s
    }
}

/// A stagnation stop (`iteration.stagnation_cycles`): the criterion error of the last `cycles`
/// cycles stayed within `margin_pct` percent (largest over smallest at most `1 + margin/100`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stagnation {
    /// The cycles the error stayed within the margin.
    pub cycles: u32,
    /// The relative margin, percent.
    pub margin_pct: f64,
}

impl Stagnation {
    /// The summary's `reason`, e.g. `the error stagnated: within 1 % for 5 cycles`.
    pub fn reason(&self) -> String {
        format!("the error stagnated: within {} % for {} cycles", self.margin_pct, self.cycles)
    }
}

/// Whether the criterion errors of the last `cycles` records of `history` stayed within
/// `margin_pct` percent of each other (largest over smallest at most `1 + margin_pct / 100`);
/// false with fewer records, or with a non-finite or zero error among them.
pub fn stagnated(history: &[IterationRecord], criterion: Criterion, cycles: u32, margin_pct: f64) -> bool {
    let n = cycles as usize;
    if n < 2 || history.len() < n {
        return false;
    }
    let (mut lo, mut hi) = (f64::INFINITY, 0.0_f64);
    for r in &history[history.len() - n..] {
        let e = criterion_error(criterion, &r.error_pct, r.united_error_pct);
        if !(e.is_finite() && e > 0.0) {
            return false;
        }
        lo = lo.min(e);
        hi = hi.max(e);
    }
    hi <= lo * (1.0 + margin_pct / 100.0)
}

impl CampaignResult {
    /// The final report's view of a simulated target: the final response against the
    /// noise-free target and the final drive against the true force, from `truths` (which the
    /// campaign that produced this result never saw).
    pub fn judge(&mut self, setup: &CampaignSetup, truths: &Truths) {
        let (n_in, n_out) = (setup.n_in, setup.n_out);
        self.clean_error_pct = truths.clean.as_ref().map(|c| channel_errors_pct(c, &self.final_response, n_out));
        self.force_error_pct = truths.force.as_ref().map(|f| channel_errors_pct(f, &self.final_drive, n_in));
        self.drive_peak_ratio = truths.force.as_ref().map(|f| peak_ratio(f, &self.final_drive, n_in));
        self.force_error_bands = truths.force.as_ref().map(|f| force_error_bands(f, &self.final_drive, n_in, setup.dt));
    }
}

/// The final drive's acceptance (`acceptance` of the summary): its cycle's figures and
/// verdicts, with the target's pseudo-damage and both signals' RMS and crest factor.
#[derive(Debug, Clone)]
pub struct FinalAcceptance {
    /// The final drive's cycle acceptance per output.
    pub cycle: CycleAcceptance,
    /// The target's pseudo-damage per output and slope.
    pub target_damage: Vec<Vec<f64>>,
    /// Target and response RMS per output.
    pub rms: Vec<[f64; 2]>,
    /// Target and response crest factor per output (`None` for an all-zero signal).
    pub crest_factor: Vec<[Option<f64>; 2]>,
    /// Every output passed.
    pub pass: bool,
    /// Acceptance stopped the iteration (`[acceptance] stop = true` and every channel passed).
    pub stopped: bool,
    /// When it stopped: the criterion that came within its limit last.
    pub held_last: Option<HeldLast>,
}

/// Peak of `actual` over the peak of `reference` per channel (`channels` interleaved).
pub fn peak_ratio(reference: &[f64], actual: &[f64], channels: usize) -> Vec<f64> {
    (0..channels)
        .map(|c| {
            let peak = |x: &[f64]| x.iter().skip(c).step_by(channels).fold(0.0_f64, |m, v| m.max(v.abs()));
            peak(actual) / peak(reference)
        })
        .collect()
}

/// True when a criterion error meets the tolerance.
pub fn meets(criterion: Criterion, errors: &[f64], united: f64, tolerance: f64) -> bool {
    criterion_error(criterion, errors, united) <= tolerance
}
