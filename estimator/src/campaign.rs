//! The drive iteration (`docs/method.md`): identify, build the correction law, then per drive
//! cycle play, measure, correct `D += gain * step` until the error meets the tolerance, the
//! cycle budget ends, the loop diverges or the drive limit aborts it.
//!
//! [`Campaign`] is the estimator's task: a state machine that says which play comes next
//! ([`Campaign::next_play`]) and takes its outcome ([`Campaign::complete`]), so that whoever
//! owns the rig (the in-process simulated rig of `rigloop solo`, or the block streamer of the
//! estimator process) drives it, and its whole state is plain data between plays.
//! [`run_campaign`] drives it against any [`Rig`].

mod checkpoint;
mod result;
mod shaping;
pub use checkpoint::CheckpointError;
pub use result::{
    meets, peak_ratio, stagnated, CampaignResult, FinalAcceptance, IterationRecord, RigTime, Stagnation, Status,
};
pub use shaping::taper_weights;
use shaping::{limited_candidate, scale_outputs, Weighting};

use crate::acceptance::{held_last, CycleAcceptance, CycleJudge};
use crate::frf::{plan_identification, FrfMatrix, H1Accumulator, IdentificationPlan};
use crate::law::{CorrectionLaw, LawPlanner, PlayedCycle};
use crate::metrics::{channel_errors_pct, criterion_error, united_error_pct};
use crate::setup::{CampaignSetup, DriveAbort};
use crate::spectrum::{CycleFft, FftPlanner};
use rigloop_rig::{Phase, PlayRequest, Rig, RigError};
use rigloop_scenario::scenario::LimitAction;

/// Events for progress display and statistics.
pub trait Observer {
    /// A play is about to start; `plays_hint` is the most plays the campaign may take.
    fn play_started(&mut self, _request: &PlayRequest, _plays_hint: u32) {}
    /// The FRF was identified and the law built.
    fn identified(&mut self, _frf: &FrfMatrix) {}
    /// A drive cycle was played and evaluated.
    fn iteration(&mut self, _record: &IterationRecord) {}
    /// Where the campaign stands in rig time, before every play: the samples the rig has played
    /// so far and the most it may play in all ([`Campaign::rig_samples`]), so a display can show
    /// the fraction done and estimate the time left of plays of very different lengths (short
    /// identification periods, long drive cycles).
    fn rig_progress(&mut self, _played: u64, _at_most: u64) {}
}

/// An observer that ignores everything.
pub struct NoObserver;
impl Observer for NoObserver {}

/// What happened when a play was completed.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// Identification is over: [`Campaign::frf`] holds the FRF.
    Identified,
    /// A drive cycle was evaluated.
    Iteration(IterationRecord),
}

/// The next play: what to play and where its measured response goes.
#[derive(Debug)]
pub struct Play<'c> {
    /// The request.
    pub request: PlayRequest,
    /// One cycle of drive, inputs interleaved.
    pub drive: &'c [f64],
    /// The measured repetitions' response, outputs interleaved, back to back.
    pub response: &'c mut [f64],
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Stage {
    Identify(usize),
    Iterate,
    Done(Status),
}

/// A campaign in progress (see the module documentation).
pub struct Campaign<'s> {
    setup: &'s CampaignSetup,
    planner: LawPlanner,
    /// The one FFT planner of the campaign: identification and the law plan their transforms
    /// from it.
    fft_planner: FftPlanner,
    plan: IdentificationPlan,
    stage: Stage,
    pending: Option<PlayRequest>,
    // identification
    fft: Option<CycleFft>,
    accumulator: Option<H1Accumulator>,
    ident_drive: Vec<f64>,
    ident_response: Vec<f64>,
    /// The identification plays (drive, measured periods), kept for a law that learns from them.
    ident_plays: Vec<(Vec<f64>, Vec<f64>)>,
    frf: Option<FrfMatrix>,
    // iteration
    law: Option<Box<dyn CorrectionLaw>>,
    drive: Vec<f64>,
    step: Vec<f64>,
    candidate: Vec<f64>,
    response: Vec<f64>,
    best_drive: Vec<f64>,
    best_response: Vec<f64>,
    best_crit: f64,
    best_iteration: u32,
    history: Vec<IterationRecord>,
    growth_streak: u32,
    last_crit: f64,
    correction_ns: u64,
    gain: f64,
    gain_used: f64,
    k: u32,
    abort: Option<DriveAbort>,
    /// The per-cycle acceptance judge (`None` when the target's own figures cannot be
    /// computed: `acceptance_problem` says why).
    judge: Option<CycleJudge>,
    acceptance_problem: Option<String>,
    /// Acceptance stopped the iteration.
    accepted: bool,
    /// The drive the first cycle plays instead of the first correction (`--from`).
    start_drive: Option<Vec<f64>>,
    /// Per-sample weights every drive cycle is multiplied by before it is played
    /// (`iteration.taper_s`).
    taper: Option<Vec<f64>>,
    /// `iteration.channel_weights` as the law sees them.
    weighting: Option<Weighting>,
    /// Samples the rig played (lead-in included): identification, drive cycles.
    pub(crate) played: [u64; 2],
}

/// What a campaign may start from instead of nothing (`--from RUN_DIR`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Start {
    /// An FRF identified before on this rig and cycle: identification is skipped.
    pub frf: Option<FrfMatrix>,
    /// A drive played before (inputs interleaved): the first cycle plays it as it is.
    pub drive: Option<Vec<f64>>,
}

/// A start that does not fit the campaign: one sentence saying why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct StartError(pub String);

impl<'s> Campaign<'s> {
    /// A campaign on `setup` whose law `planner` builds once the FRF is identified.
    pub fn new(setup: &'s CampaignSetup, planner: LawPlanner) -> Campaign<'s> {
        let scn = &setup.spec;
        let plan =
            plan_identification(&scn.identification, setup.id_n, setup.dt, setup.n_in, scn.settle_cycles, scn.seed);
        let stage = if plan.requests.is_empty() { Stage::Done(Status::Diverged) } else { Stage::Identify(0) };
        let (n, n_in, n_out) = (setup.n, setup.n_in, setup.n_out);
        let mut fft_planner = FftPlanner::new();
        let (judge, acceptance_problem) = match CycleJudge::new(&setup.acceptance, &setup.target.values, n_out) {
            Ok(j) => (Some(j), None),
            Err(e) => (None, Some(format!("the target: {e}"))),
        };
        Campaign {
            setup,
            planner,
            stage,
            pending: None,
            fft: Some(CycleFft::planned(setup.id_n, &mut fft_planner)),
            accumulator: Some(H1Accumulator::new(&plan, n_out, &mut fft_planner)),
            fft_planner,
            ident_drive: vec![0.0; setup.id_n * n_in],
            ident_response: vec![0.0; setup.id_n * n_out * scn.identification.periods as usize],
            plan,
            ident_plays: Vec::new(),
            frf: None,
            law: None,
            drive: vec![0.0; n * n_in],
            step: vec![0.0; n * n_in],
            candidate: vec![0.0; n * n_in],
            response: vec![0.0; n * n_out],
            best_drive: vec![0.0; n * n_in],
            best_response: vec![0.0; n * n_out],
            best_crit: f64::INFINITY,
            best_iteration: 0,
            history: Vec::new(),
            growth_streak: 0,
            last_crit: f64::NAN,
            correction_ns: 0,
            gain: scn.iteration.first_gain.unwrap_or(scn.iteration.gain),
            gain_used: 0.0,
            k: 0,
            abort: None,
            judge,
            acceptance_problem,
            accepted: false,
            start_drive: None,
            taper: scn.iteration.taper_s.map(|t| taper_weights(n, setup.dt, t)),
            weighting: scn.iteration.channel_weights.as_ref().map(|w| Weighting::new(w, &setup.target.values)),
            played: [0, 0],
        }
    }

    /// The most plays this campaign may take (identification plus the cycle budget).
    pub fn plays_hint(&self) -> u32 {
        self.plan.requests.len() as u32 + self.setup.spec.iteration.max_iterations
    }

    /// The rig samples played so far (lead-in repetitions included) and the most the campaign
    /// may play in all: the identification plays still to come and the rest of the cycle
    /// budget (a campaign that converges early plays less).
    pub fn rig_samples(&self) -> (u64, u64) {
        let played = self.played[0] + self.played[1];
        let cycle = u64::from(self.setup.cycle_lead_in() + 1) * self.setup.n as u64;
        let cycles_left = |k: u32| u64::from(self.setup.spec.iteration.max_iterations.saturating_sub(k)) * cycle;
        let left = match self.stage {
            Stage::Done(_) => 0,
            Stage::Identify(i) => {
                let id: u64 =
                    self.plan.requests[i..].iter().map(|r| u64::from(r.repetitions()) * self.setup.id_n as u64).sum();
                id + cycles_left(0)
            }
            Stage::Iterate => cycles_left(self.k),
        };
        (played, played + left)
    }

    /// The identified FRF, once identification is over.
    pub fn frf(&self) -> Option<&FrfMatrix> {
        self.frf.as_ref()
    }

    /// The rig time the plays completed so far used.
    pub fn rig_time(&self) -> RigTime {
        RigTime {
            identification_s: self.played[0] as f64 * self.setup.dt,
            cycles_s: self.played[1] as f64 * self.setup.dt,
        }
    }

    /// The iterations evaluated so far.
    pub fn history(&self) -> &[IterationRecord] {
        &self.history
    }

    /// The status, once the campaign has ended.
    pub fn status(&self) -> Option<Status> {
        match self.stage {
            Stage::Done(s) => Some(s),
            _ => None,
        }
    }

    /// Every identification play in playing order, its request and its drive cycle (inputs
    /// interleaved) handed to `visit` one at a time, without playing any: what an offline loop
    /// writes out for a rig controller to play. Only the drive being visited is in memory.
    /// Visits nothing once identification is over.
    pub fn visit_identification<E>(
        &mut self,
        mut visit: impl FnMut(&PlayRequest, &[f64]) -> Result<(), E>,
    ) -> Result<(), E> {
        let Some(fft) = self.fft.as_mut() else { return Ok(()) };
        let mut drive = vec![0.0; self.setup.id_n * self.setup.n_in];
        for (index, request) in self.plan.requests.iter().enumerate() {
            self.plan.render(index, fft, &mut drive);
            visit(request, &drive)?;
        }
        Ok(())
    }

    /// The next play, or `None` when the campaign has ended. Asking again before
    /// [`Campaign::complete`] returns the same play.
    pub fn next_play(&mut self) -> Option<Play<'_>> {
        match self.stage {
            Stage::Done(_) => None,
            Stage::Identify(index) => {
                let request = self.plan.requests[index];
                if self.pending.is_none() {
                    let fft = self.fft.as_mut().expect("identification keeps its FFT");
                    self.plan.render(index, fft, &mut self.ident_drive);
                    self.pending = Some(request);
                }
                let len = request.measured as usize * self.setup.id_n * self.setup.n_out;
                Some(Play { request, drive: &self.ident_drive, response: &mut self.ident_response[..len] })
            }
            Stage::Iterate => {
                if self.pending.is_none() {
                    let limit = self.setup.drive_limit.as_deref();
                    let clip = self.setup.spec.iteration.limit_action == Some(LimitAction::Clip);
                    let used = match limited_candidate(
                        &self.drive,
                        &self.step,
                        self.gain,
                        limit,
                        clip,
                        self.taper.as_deref(),
                        self.setup.n_in,
                        &mut self.candidate,
                    ) {
                        Ok(used) => used,
                        Err(abort) => {
                            self.abort = Some(abort);
                            self.stage = Stage::Done(Status::Aborted);
                            return None;
                        }
                    };
                    std::mem::swap(&mut self.drive, &mut self.candidate);
                    self.gain_used = used;
                    self.k += 1;
                    let lead_in = self.setup.cycle_lead_in();
                    self.pending = Some(PlayRequest { phase: Phase::Iteration, cycle: self.k, lead_in, measured: 1 });
                }
                let request = self.pending.expect("set above");
                Some(Play { request, drive: &self.drive, response: &mut self.response })
            }
        }
    }

    /// Takes the outcome of the play [`Campaign::next_play`] returned. A diverged plant is a
    /// campaign outcome; any other rig failure is returned as it is and leaves the campaign
    /// where it was (the play may be repeated).
    pub fn complete(&mut self, outcome: Result<(), RigError>) -> Result<Option<Event>, RigError> {
        let Some(request) = self.pending else { return Ok(None) };
        let diverged = match outcome {
            Ok(()) => false,
            Err(RigError::Diverged { .. }) => true,
            Err(e) => return Err(e),
        };
        self.pending = None;
        let reps = u64::from(request.repetitions());
        match self.stage {
            Stage::Identify(_) => self.played[0] += reps * self.setup.id_n as u64,
            Stage::Iterate => self.played[1] += reps * self.setup.n as u64,
            Stage::Done(_) => {}
        }
        match self.stage {
            Stage::Done(_) => Ok(None),
            Stage::Identify(index) => {
                if diverged {
                    // Identification itself blew up: nothing to invert, no drive played.
                    let empty = H1Accumulator::new(&self.plan, self.setup.n_out, &mut self.fft_planner);
                    self.frf = Some(empty.finish(&self.plan));
                    self.stage = Stage::Done(Status::Diverged);
                    self.release_identification();
                    return Ok(None);
                }
                let len = request.measured as usize * self.setup.id_n * self.setup.n_out;
                let acc = self.accumulator.as_mut().expect("identification keeps its accumulator");
                acc.add(&request, &self.ident_drive, &self.ident_response[..len]);
                if self.planner.wants_identification() {
                    self.ident_plays.push((self.ident_drive.clone(), self.ident_response[..len].to_vec()));
                }
                if index + 1 < self.plan.requests.len() {
                    self.stage = Stage::Identify(index + 1);
                    return Ok(None);
                }
                let frf = self.accumulator.take().expect("present").finish(&self.plan);
                self.release_identification();
                self.begin_iteration(frf);
                Ok(Some(Event::Identified))
            }
            Stage::Iterate => Ok(Some(Event::Iteration(self.evaluate(diverged)))),
        }
    }

    /// From an FRF to the first drive cycle: the law is built (and shown the identification
    /// plays), and the first step computed, or the start drive taken as the first cycle's drive.
    fn begin_iteration(&mut self, frf: FrfMatrix) {
        let mut law = self.plan_law(&frf);
        for (drive, mut response) in std::mem::take(&mut self.ident_plays) {
            if let Some(w) = &self.weighting {
                scale_outputs(&mut response, &w.scale);
            }
            law.observe_identification(&drive, &response);
        }
        self.frf = Some(frf);
        match self.start_drive.take() {
            Some(drive) => {
                // the first cycle plays the start drive as it is
                self.drive = drive;
                self.step.iter_mut().for_each(|x| *x = 0.0);
                self.correction_ns = 0;
            }
            None => {
                let t0 = std::time::Instant::now();
                let target = self.weighting.as_ref().map_or(self.setup.target.values.as_slice(), |w| &w.target);
                let first = PlayedCycle { target, drive: &self.drive, response: None };
                law.step(&first, &mut self.step);
                self.correction_ns = t0.elapsed().as_nanos() as u64;
            }
        }
        self.law = Some(law);
        self.stage = Stage::Iterate;
    }

    /// The law for `frf`, planned and shown the target (both weighted when the scenario weighs
    /// its channels).
    pub(crate) fn plan_law(&mut self, frf: &FrfMatrix) -> Box<dyn CorrectionLaw> {
        let cycle = self.setup.spec.cycle;
        match &self.weighting {
            Some(w) => {
                let mut law = self.planner.plan_for(&w.frf(frf), self.setup.n, cycle, &mut self.fft_planner);
                law.prepare(&w.target);
                law
            }
            None => {
                let mut law = self.planner.plan_for(frf, self.setup.n, cycle, &mut self.fft_planner);
                law.prepare(&self.setup.target.values);
                law
            }
        }
    }

    /// A campaign on `setup` that starts from what an earlier campaign on the same rig and
    /// cycle left (`--from RUN_DIR`): with an FRF it identifies nothing, with a drive its first
    /// cycle plays that drive as it is. A law that learns from the identification plays cannot
    /// start without them.
    pub fn starting_from(
        setup: &'s CampaignSetup,
        planner: LawPlanner,
        start: Start,
    ) -> Result<Campaign<'s>, StartError> {
        let (n, n_in, n_out) = (setup.n, setup.n_in, setup.n_out);
        if let Some(d) = &start.drive {
            if d.len() != n * n_in {
                return Err(StartError(format!(
                    "the start drive holds {} values, the campaign needs {n} samples of {n_in} inputs",
                    d.len()
                )));
            }
            if let Some(i) = d.iter().position(|x| !x.is_finite()) {
                return Err(StartError(format!("the start drive's sample {} is not finite", i / n_in)));
            }
        }
        if let Some(f) = &start.frf {
            let id_n = setup.id_n;
            if (f.n, f.n_out, f.n_in) != (id_n, n_out, n_in) || f.h.len() != f.lines() * n_out * n_in {
                return Err(StartError(format!(
                    "the start FRF is {} x {} on a period of {} samples, the campaign's {n_out} x {n_in} on {id_n}",
                    f.n_out, f.n_in, f.n
                )));
            }
            if planner.wants_identification() {
                return Err(StartError(format!(
                    "iteration.law = \"{}\" learns from the identification plays, which a start from an FRF skips; identify again or use fixed-frf or padded",
                    planner.kind().as_str()
                )));
            }
        }
        let mut c = Campaign::new(setup, planner);
        c.start_drive = start.drive;
        if let Some(frf) = start.frf {
            c.release_identification();
            c.begin_iteration(frf);
        }
        Ok(c)
    }

    fn release_identification(&mut self) {
        self.fft = None;
        self.accumulator = None;
        self.ident_drive = Vec::new();
        self.ident_response = Vec::new();
    }

    /// Evaluates the cycle just played, decides whether the campaign goes on, and if so
    /// computes the next step.
    fn evaluate(&mut self, diverged: bool) -> IterationRecord {
        let setup = self.setup;
        let it = &setup.spec.iteration;
        let target = &setup.target.values;
        let n_out = setup.n_out;
        let finite = !diverged && self.response.iter().all(|x| x.is_finite());
        let (errors, united) = if finite {
            let united = match self.weighting.as_mut() {
                Some(w) => {
                    w.response.copy_from_slice(&self.response);
                    scale_outputs(&mut w.response, &w.scale);
                    united_error_pct(&w.target, &w.response)
                }
                None => united_error_pct(target, &self.response),
            };
            (channel_errors_pct(target, &self.response, n_out), united)
        } else {
            (vec![f64::NAN; n_out], f64::NAN)
        };
        let crit = criterion_error(it.criterion, &errors, united);
        let t0 = std::time::Instant::now();
        let acceptance = match self.judge.as_mut().filter(|_| finite) {
            None => None,
            Some(judge) => match judge.assess(&setup.acceptance, &self.response) {
                Ok(a) => Some(a),
                Err(e) => {
                    self.acceptance_problem.get_or_insert_with(|| format!("cycle {}: {e}", self.k));
                    None
                }
            },
        };
        let accepted = setup.acceptance.stop && acceptance.as_ref().is_some_and(|a| a.pass);
        let record = IterationRecord {
            iteration: self.k,
            error_pct: errors,
            united_error_pct: united,
            gain_used: self.gain_used,
            correction_ns: self.correction_ns,
            acceptance,
            acceptance_ns: t0.elapsed().as_nanos() as u64,
        };
        self.history.push(record.clone());
        let k = self.k;
        let status = (|| {
            if !finite {
                return Some(Status::Diverged);
            }
            let previous_best = self.best_crit;
            if crit < self.best_crit {
                self.best_crit = crit;
                self.best_iteration = k;
                self.best_drive.copy_from_slice(&self.drive);
                self.best_response.copy_from_slice(&self.response);
            }
            let met = match &it.channel_tolerance_pct {
                // every channel within its own tolerance (the setup checked one per output)
                Some(tolerances) => record.error_pct.iter().zip(tolerances).all(|(e, t)| e <= t),
                None => crit <= it.tolerance_pct,
            };
            if met {
                if it.channel_tolerance_pct.is_some() && self.best_iteration != k {
                    // An earlier cycle had a lower criterion error but missed some channel's
                    // tolerance: the converged drive is this one.
                    self.best_crit = crit;
                    self.best_iteration = k;
                    self.best_drive.copy_from_slice(&self.drive);
                    self.best_response.copy_from_slice(&self.response);
                }
                return Some(Status::Converged);
            }
            if accepted {
                // The accepted drive is the one the campaign ends with, whatever its RMS error.
                self.accepted = true;
                self.best_crit = crit;
                self.best_iteration = k;
                self.best_drive.copy_from_slice(&self.drive);
                self.best_response.copy_from_slice(&self.response);
                return Some(Status::Converged);
            }
            // A noise-aware law states the noise floor and the target it aims at. An error within
            // the tolerance of the floor whose response is also within the tolerance of the
            // aimed target (nothing producible is left to correct), or one that stopped
            // improving (by 1 %) within the tolerance of 1.25 times the floor, is as converged
            // as the target's noise allows.
            if let Some(floor) = self.law.as_ref().and_then(|l| l.noise_floor_pct()) {
                let floor = criterion_error(
                    it.criterion,
                    floor,
                    floor.iter().map(|f| f * f).sum::<f64>().sqrt() / (floor.len() as f64).sqrt(),
                );
                let aimed_met = match self.law.as_ref().and_then(|l| l.aimed_target()) {
                    Some(aimed) => {
                        let united = match self.weighting.as_ref() {
                            Some(w) => {
                                let mut a = aimed.to_vec();
                                scale_outputs(&mut a, &w.scale);
                                united_error_pct(&a, &w.response)
                            }
                            None => united_error_pct(aimed, &self.response),
                        };
                        criterion_error(it.criterion, &channel_errors_pct(aimed, &self.response, n_out), united)
                            <= it.tolerance_pct
                    }
                    None => true,
                };
                let stalled = self.last_crit.is_finite() && crit >= 0.99 * self.last_crit;
                if (aimed_met && crit <= it.tolerance_pct + floor)
                    || (stalled && crit <= it.tolerance_pct + 1.25 * floor)
                {
                    return Some(Status::Converged);
                }
            }
            if crit > 2.0 * previous_best {
                return Some(Status::Diverged);
            }
            if self.last_crit.is_finite() && crit > 1.05 * self.last_crit {
                self.growth_streak += 1;
            } else {
                self.growth_streak = 0;
            }
            if self.growth_streak >= 3 {
                return Some(Status::Diverged);
            }
            self.last_crit = crit;
            // The error no longer moves: more cycles would only wear the specimen. The status is
            // the cycle budget's (the summary's `reason` says it was stagnation).
            if it.stagnation().is_some_and(|(n, margin)| stagnated(&self.history, it.criterion, n, margin)) {
                return Some(Status::MaxIterations);
            }
            (k >= it.max_iterations).then_some(Status::MaxIterations)
        })();
        match status {
            Some(s) => self.stage = Stage::Done(s),
            None => {
                let t0 = std::time::Instant::now();
                let cycle = match &self.weighting {
                    Some(w) => PlayedCycle { target: &w.target, drive: &self.drive, response: Some(&w.response) },
                    None => PlayedCycle { target, drive: &self.drive, response: Some(&self.response) },
                };
                self.law.as_mut().expect("iteration has a law").step(&cycle, &mut self.step);
                self.correction_ns = t0.elapsed().as_nanos() as u64;
                self.gain = it.gain;
            }
        }
        record
    }

    /// The campaign's result: the final drive is the best one played. A campaign stopped
    /// before it ended on its own reports [`Status::Interrupted`].
    pub fn finish(self) -> CampaignResult {
        let setup = self.setup;
        let rig_time = self.rig_time();
        let status = self.status().unwrap_or(Status::Interrupted);
        // a cycle whose play was interrupted is not finished: it does not count
        let iterations = if self.pending.is_some() && self.stage == Stage::Iterate { self.k - 1 } else { self.k };
        // With no played cycle that gave a finite response (interrupted before the first ended,
        // or the first blew up) there is no drive to offer: the rig at rest, and its response.
        let (final_drive, final_response) = if self.best_iteration > 0 {
            (self.best_drive, self.best_response)
        } else {
            (vec![0.0; self.drive.len()], vec![0.0; self.response.len()])
        };
        let mut fft_planner = self.fft_planner;
        let frf = self
            .frf
            .unwrap_or_else(|| H1Accumulator::new(&self.plan, setup.n_out, &mut fft_planner).finish(&self.plan));
        let target = &setup.target.values;
        let error_pct = channel_errors_pct(target, &final_response, setup.n_out);
        let united = match &self.weighting {
            Some(w) => {
                let mut r = final_response.clone();
                scale_outputs(&mut r, &w.scale);
                united_error_pct(&w.target, &r)
            }
            None => united_error_pct(target, &final_response),
        };
        let noise_floor_pct = self.law.as_ref().and_then(|l| l.noise_floor_pct().map(<[f64]>::to_vec));
        let acceptance_problem = self.acceptance_problem;
        let it = &setup.spec.iteration;
        let stagnation = it
            .stagnation()
            .filter(|&(n, margin)| status == Status::MaxIterations && stagnated(&self.history, it.criterion, n, margin))
            .map(|(cycles, margin_pct)| Stagnation { cycles, margin_pct });
        // The final drive is the best cycle's: its figures are already in the history.
        let best = self.history.iter().find(|r| r.iteration == self.best_iteration).and_then(|r| r.acceptance.clone());
        let acceptance = match (&self.judge, best) {
            (Some(judge), Some(cycle)) if self.best_iteration > 0 => {
                let cycles: Vec<(u32, Option<&CycleAcceptance>)> =
                    self.history.iter().map(|r| (r.iteration, r.acceptance.as_ref())).collect();
                let stats = |x: &[f64], c: usize, n_out: usize| {
                    let (mut sq, mut peak) = (0.0, 0.0_f64);
                    for v in x.iter().skip(c).step_by(n_out) {
                        sq += v * v;
                        peak = peak.max(v.abs());
                    }
                    let rms = (sq / setup.n as f64).sqrt();
                    (rms, (rms > 0.0).then(|| peak / rms))
                };
                let n_out = setup.n_out;
                let (rms, crest_factor) = (0..n_out)
                    .map(|c| {
                        let (tr, tc) = stats(target, c, n_out);
                        let (rr, rc) = stats(&final_response, c, n_out);
                        ([tr, rr], [tc, rc])
                    })
                    .unzip();
                Some(FinalAcceptance {
                    pass: cycle.pass,
                    target_damage: judge.target_damage(),
                    rms,
                    crest_factor,
                    cycle,
                    stopped: self.accepted,
                    held_last: if self.accepted { held_last(&cycles) } else { None },
                })
            }
            _ => None,
        };
        CampaignResult {
            status,
            law: self.planner.kind(),
            law_ran: self.law.as_ref().map(|l| l.kind()),
            iterations,
            best_iteration: self.best_iteration,
            history: self.history,
            final_drive,
            final_response,
            error_pct,
            united_error_pct: united,
            clean_error_pct: None,
            force_error_pct: None,
            drive_peak_ratio: None,
            noise_floor_pct,
            frf,
            abort: self.abort,
            acceptance,
            acceptance_problem,
            stagnated: stagnation,
            force_error_bands: None,
            rig_time,
        }
    }
}

/// Runs a whole campaign on `rig`, its law built by `planner`.
pub fn run_campaign(
    setup: &CampaignSetup,
    planner: LawPlanner,
    rig: &mut dyn Rig,
    observer: &mut dyn Observer,
) -> Result<CampaignResult, RigError> {
    let mut campaign = Campaign::new(setup, planner);
    let hint = campaign.plays_hint();
    loop {
        let (played, at_most) = campaign.rig_samples();
        let Some(play) = campaign.next_play() else { break };
        observer.rig_progress(played, at_most);
        observer.play_started(&play.request, hint);
        let outcome = rig.play(&play.request, play.drive, play.response);
        match campaign.complete(outcome)? {
            Some(Event::Identified) => observer.identified(campaign.frf().expect("identified")),
            Some(Event::Iteration(record)) => observer.iteration(&record),
            None => {}
        }
    }
    Ok(campaign.finish())
}
