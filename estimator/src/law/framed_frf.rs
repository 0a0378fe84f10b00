//! The fixed-FRF law on a drive cycle longer than the identification period: `step = H+ (T - Y)`
//! with `H+` known on the identification period's lines and applied frame by frame
//! ([`FramedInverse`]), linear convolution for a transient cycle and circular over the whole
//! cycle for a periodic one.

use super::{CorrectionLaw, PlayedCycle};
use crate::framed::{Extension, FramedInverse};
use crate::frf::FrfMatrix;
use crate::inverse::InverseFrf;
use crate::spectrum::FftPlanner;
use rigloop_scenario::scenario::{CycleKind, LawKind};

/// `step = H+ (T - Y)` frame by frame, `H+` fixed.
pub struct FramedFrfLaw {
    inverse: FramedInverse,
    extension: Extension,
}

impl FramedFrfLaw {
    /// The law around the pseudo-inverse of `frf` (identified on `frf.n` samples) with relative
    /// regularisation `r`, for cycles of the declared kind `cycle` of any length.
    pub fn new(frf: &FrfMatrix, cycle: CycleKind, r: f64, fft: &mut FftPlanner) -> FramedFrfLaw {
        FramedFrfLaw { inverse: FramedInverse::new(&InverseFrf::new(frf, r), frf.n, fft), extension: extension(cycle) }
    }
}

/// How the error continues outside a cycle of kind `cycle`.
pub fn extension(cycle: CycleKind) -> Extension {
    match cycle {
        CycleKind::Transient => Extension::Zero,
        CycleKind::Periodic => Extension::Periodic,
    }
}

impl CorrectionLaw for FramedFrfLaw {
    fn kind(&self) -> LawKind {
        LawKind::FixedFrf
    }

    fn step(&mut self, cycle: &PlayedCycle<'_>, step: &mut [f64]) {
        self.inverse.apply(cycle.target, cycle.response, self.extension, step);
    }
}
