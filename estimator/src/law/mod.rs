//! Correction laws: how the next drive follows from the last one. A law is built once from the
//! identified FRF by the [`LawPlanner`] (in the spirit of RustFFT's planner: ask for a law by
//! kind, get a ready trait object with its buffers allocated) and then called once per drive
//! cycle. Its inputs are the identified FRF, the target, the played drives and the measured
//! responses: nothing else of the rig reaches it, and its constructor shows that.
//!
//! The campaign applies the gain and the drive limit: a law returns the direction of the change,
//! the campaign plays `drive + gain * step` (`docs/method.md`).

mod fixed_frf;

pub use fixed_frf::FixedFrfLaw;

use crate::frf::FrfMatrix;
use rigloop_scenario::scenario::{IterationSpec, LawKind};

/// What a law sees of a cycle: the target, and the drive just played with its measured
/// response (`None` before the first drive, when the drive is zero).
#[derive(Debug, Clone, Copy)]
pub struct PlayedCycle<'a> {
    /// The cycle just played (0 before the first drive).
    pub iteration: u32,
    /// The target, outputs interleaved.
    pub target: &'a [f64],
    /// The drive just played, inputs interleaved (zero before the first drive).
    pub drive: &'a [f64],
    /// Its measured response, outputs interleaved.
    pub response: Option<&'a [f64]>,
}

/// One control law of the drive iteration.
pub trait CorrectionLaw {
    /// Which law this is (reported in the summary).
    fn kind(&self) -> LawKind;

    /// Writes the direction of the next drive change into `step` (inputs interleaved, one cycle).
    fn step(&mut self, cycle: &PlayedCycle<'_>, step: &mut [f64]);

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

/// Builds correction laws from an identified FRF.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LawPlanner {
    kind: LawKind,
    regularisation: f64,
}

impl LawPlanner {
    /// A planner for `kind` with the relative Tikhonov regularisation `regularisation`.
    pub fn new(kind: LawKind, regularisation: f64) -> LawPlanner {
        LawPlanner { kind, regularisation }
    }

    /// The planner a scenario's `[iteration]` section asks for.
    pub fn from_spec(spec: &IterationSpec) -> LawPlanner {
        LawPlanner::new(spec.law, spec.regularisation)
    }

    /// The law kind this planner builds.
    pub fn kind(&self) -> LawKind {
        self.kind
    }

    /// A law for cycles of `frf.n` samples around the identified `frf`.
    pub fn plan(&self, frf: &FrfMatrix) -> Box<dyn CorrectionLaw> {
        match self.kind {
            LawKind::FixedFrf => Box::new(FixedFrfLaw::new(frf, self.regularisation)),
        }
    }
}
