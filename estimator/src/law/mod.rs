//! Correction laws: how the next drive follows from the last one. A law is built once from the
//! identified FRF by the [`LawPlanner`] (in the spirit of RustFFT's planner: ask for a law by
//! kind, get a ready trait object with its buffers allocated) and then called once per drive
//! cycle. Its inputs are the identified FRF, the target, the played drives and the measured
//! responses: nothing else of the rig reaches it, and its constructor shows that.
//!
//! The campaign applies the gain and the drive limit: a law returns the direction of the change,
//! the campaign plays `drive + gain * step` (`docs/method.md`).

mod auto;
mod fixed_frf;
mod framed_frf;
pub mod linconv;
pub mod noise;
pub mod restoring;

pub use auto::AutoLaw;
pub use fixed_frf::FixedFrfLaw;
pub use framed_frf::FramedFrfLaw;
pub use restoring::RestoringForceLaw;

use crate::frf::FrfMatrix;
use crate::spectrum::FftPlanner;
use rigloop_scenario::scenario::{CycleKind, IterationSpec, LawKind, Structure};

/// What a law sees of a cycle: the target, and the drive just played with its measured
/// response (`None` before the first drive, when the drive is zero).
#[derive(Debug, Clone, Copy)]
pub struct PlayedCycle<'a> {
    /// The target, outputs interleaved.
    pub target: &'a [f64],
    /// The drive just played, inputs interleaved (zero before the first drive).
    pub drive: &'a [f64],
    /// Its measured response, outputs interleaved.
    pub response: Option<&'a [f64]>,
}

/// One control law of the drive iteration.
pub trait CorrectionLaw {
    /// Which law this is: the one that runs, which for `auto` with a declared structure is
    /// `restoring-force` (the campaign result reports it beside the one asked for).
    fn kind(&self) -> LawKind;

    /// Writes the direction of the next drive change into `step` (inputs interleaved, one cycle).
    fn step(&mut self, cycle: &PlayedCycle<'_>, step: &mut [f64]);

    /// Called once with the target (outputs interleaved) right after the law is planned, and
    /// again when a checkpoint restores it, before any step: what a law derives from the target
    /// alone (a noise-floor estimate, a denoised target) is derived here, so a restored law is
    /// in the same state as one that never stopped.
    fn prepare(&mut self, target: &[f64]) {
        let _ = target;
    }

    /// One identification play (handed over right after planning when the planner says
    /// [`LawPlanner::wants_identification`]): its drive (one cycle, inputs interleaved) and its measured
    /// periods (outputs interleaved, one cycle after the other).
    fn observe_identification(&mut self, drive: &[f64], response: &[f64]) {
        let _ = (drive, response);
    }

    /// The estimated noise floor per output channel, percent, when the law acts on it (known
    /// after the first step).
    fn noise_floor_pct(&self) -> Option<&[f64]> {
        None
    }

    /// The target the correction aims at when it is not the target itself (a noise-aware law's
    /// producible, denoised target; outputs interleaved): how close a response is to it says
    /// whether more cycles can still improve it once the error is at the noise floor.
    fn aimed_target(&self) -> Option<&[f64]> {
        None
    }

    /// The law's state carried across cycles, as opaque bytes for the estimator's checkpoint
    /// (`docs/reliability.md`). A law without such state (one that depends only on the FRF it
    /// was planned from) returns nothing. [`CorrectionLaw::restore_state`] must accept what this
    /// returns and bring a freshly planned law to the same state, so a restarted estimator
    /// produces bit-identical drives.
    fn save_state(&self) -> Vec<u8> {
        Vec::new()
    }

    /// Restores the state [`CorrectionLaw::save_state`] returned, into a law freshly planned
    /// from the same FRF. Bytes it cannot read are an error, never a panic.
    fn restore_state(&mut self, bytes: &[u8]) -> Result<(), LawStateError> {
        let _ = bytes;
        Ok(())
    }
}

/// A checkpointed law state that cannot be restored.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("law state of {len} bytes cannot be restored: {reason}")]
pub struct LawStateError {
    /// Length of the rejected state.
    pub len: usize,
    /// Why it was rejected.
    pub reason: String,
}

/// Writes law state as little-endian bytes.
#[derive(Debug, Default)]
pub struct StateWriter {
    bytes: Vec<u8>,
}

impl StateWriter {
    /// Appends one f64.
    pub fn f64(&mut self, x: f64) {
        self.bytes.extend_from_slice(&x.to_le_bytes());
    }
    /// Appends a length-prefixed slice of f64.
    pub fn slice(&mut self, xs: &[f64]) {
        self.bytes.extend_from_slice(&(xs.len() as u64).to_le_bytes());
        xs.iter().for_each(|x| self.f64(*x));
    }
    /// The bytes written.
    pub fn into_bytes(self) -> Vec<u8> {
        self.bytes
    }
}

/// Reads what a [`StateWriter`] wrote.
#[derive(Debug)]
pub struct StateReader<'a> {
    bytes: &'a [u8],
}

impl<'a> StateReader<'a> {
    /// A reader over `bytes`.
    pub fn new(bytes: &'a [u8]) -> StateReader<'a> {
        StateReader { bytes }
    }
    fn take8(&mut self) -> Option<[u8; 8]> {
        let (head, rest) = self.bytes.split_at_checked(8)?;
        self.bytes = rest;
        head.try_into().ok()
    }
    /// The next f64.
    pub fn f64(&mut self) -> Option<f64> {
        self.take8().map(f64::from_le_bytes)
    }
    /// Fills `out` from a length-prefixed slice; false when the length differs or bytes run out.
    pub fn slice(&mut self, out: &mut [f64]) -> bool {
        let Some(len) = self.take8().map(u64::from_le_bytes) else { return false };
        if len != out.len() as u64 {
            return false;
        }
        for o in out.iter_mut() {
            match self.f64() {
                Some(x) => *o = x,
                None => return false,
            }
        }
        true
    }
}

/// Builds correction laws from an identified FRF.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LawPlanner {
    kind: LawKind,
    regularisation: f64,
    tolerance_pct: f64,
    structure: Option<Structure>,
}

impl LawPlanner {
    /// A planner for `kind` with the relative Tikhonov regularisation `regularisation`.
    pub fn new(kind: LawKind, regularisation: f64) -> LawPlanner {
        LawPlanner { kind, regularisation, tolerance_pct: 1.5, structure: None }
    }

    /// The same planner with a declared lumped structure (`iteration.structure`), which the
    /// `restoring-force` law fits.
    pub fn with_structure(self, structure: Option<Structure>) -> LawPlanner {
        LawPlanner { structure, ..self }
    }

    /// True when the planned law learns from the identification plays (the campaign keeps
    /// them for it).
    pub fn wants_identification(&self) -> bool {
        matches!(self.kind, LawKind::RestoringForce | LawKind::Auto) && self.structure.is_some()
    }

    /// The same planner with the campaign's tolerance (noise-aware laws compare their noise
    /// floor with it).
    pub fn with_tolerance(self, tolerance_pct: f64) -> LawPlanner {
        LawPlanner { tolerance_pct, ..self }
    }

    /// The planner a scenario's `[iteration]` section asks for.
    pub fn from_spec(spec: &IterationSpec) -> LawPlanner {
        let structure = spec.structure.as_ref().and_then(|s| Structure::parse(s).ok());
        LawPlanner::new(spec.law, spec.regularisation).with_tolerance(spec.tolerance_pct).with_structure(structure)
    }

    /// The law kind this planner builds.
    pub fn kind(&self) -> LawKind {
        self.kind
    }

    /// A law for cycles of `frf.n` samples of the declared kind `cycle` around the identified
    /// `frf`, its FFTs planned by the campaign's `fft` planner (one planner per campaign, as
    /// RustFFT's planners compose: every transform of a length is planned once).
    pub fn plan(&self, frf: &FrfMatrix, cycle: CycleKind, fft: &mut FftPlanner) -> Box<dyn CorrectionLaw> {
        self.plan_for(frf, frf.n, cycle, fft)
    }

    /// A law for cycles of `n` samples around `frf`, identified on `frf.n` samples. When the
    /// two are equal this is [`LawPlanner::plan`]'s whole-cycle law; for a longer cycle the
    /// regularised inverse is applied frame by frame ([`crate::framed`]): `fixed-frf` as
    /// [`FramedFrfLaw`], `padded` and `auto` with their frame-wise correction (`auto` keeps its
    /// line search and multisecant on whole-cycle spectra, without noise awareness, which needs
    /// the target's spectrum at the FRF's resolution). A declared structure needs whole-cycle
    /// spectra: the campaign setup refuses it on a long drive.
    pub fn plan_for(
        &self,
        frf: &FrfMatrix,
        n: usize,
        cycle: CycleKind,
        fft: &mut FftPlanner,
    ) -> Box<dyn CorrectionLaw> {
        let r = self.regularisation;
        if n != frf.n {
            return match self.kind {
                LawKind::FixedFrf => Box::new(FramedFrfLaw::new(frf, cycle, r, fft)),
                LawKind::Padded => Box::new(AutoLaw::with_cycle(self.kind, frf, n, cycle, r, self.tolerance_pct, fft)),
                LawKind::Auto | LawKind::RestoringForce => {
                    Box::new(AutoLaw::with_cycle(LawKind::Auto, frf, n, cycle, r, self.tolerance_pct, fft))
                }
            };
        }
        match self.kind {
            LawKind::FixedFrf => Box::new(FixedFrfLaw::new(frf, r, fft)),
            LawKind::Padded => Box::new(AutoLaw::new(self.kind, frf, cycle, r, self.tolerance_pct, fft)),
            // A declared structure is the strongest knowledge of the rig there is: auto fits it.
            LawKind::Auto | LawKind::RestoringForce => match self.structure {
                Some(s) if frf.n_in == 1 && frf.n_out == 1 => Box::new(RestoringForceLaw::new(frf, s, cycle, r, fft)),
                // No structure declared (or a rig setup refuses for one): the usual auto law.
                _ => Box::new(AutoLaw::new(LawKind::Auto, frf, cycle, r, self.tolerance_pct, fft)),
            },
        }
    }
}
