//! rigloop's own laws beyond the thesis' fixed-FRF loop:
//!
//! - `padded`: the fixed FRF, but for transient cycles the step is the zero-padded
//!   linear-convolution least-squares correction of [`LinearConvolution`] (no end-of-cycle
//!   drive pile-up); periodic cycles keep the circular inverse, which is exact for them.
//! - `auto` (the product default): `padded`, plus noise awareness (the correction aims at a
//!   denoised target, see [`NoiseModel`]) and a global line search with back-off on the error.
//!
//! Inputs: the identified FRF, the declared cycle kind (transient or periodic), the regularisation
//! and the tolerance from `[iteration]`, then per cycle the target, the played drive and its
//! measured response. Nothing else of the rig reaches these laws.

use super::linconv::LinearConvolution;
use super::noise::NoiseModel;
use super::{CorrectionLaw, FixedFrfLaw, LawStateError, PlayedCycle, StateReader, StateWriter};
use crate::frf::FrfMatrix;
use rigloop_scenario::scenario::{CycleKind, LawKind};

/// Smallest line-search step before the law stops backing off.
const MIN_ALPHA: f64 = 1.0 / 64.0;

enum Corrector {
    Circular(FixedFrfLaw),
    Linear(LinearConvolution),
}

/// The `padded` and `auto` laws (see the module documentation).
pub struct AutoLaw {
    kind: LawKind,
    corrector: Corrector,
    n_out: usize,
    tolerance_pct: f64,
    noise: Option<NoiseModel>,
    /// The target the correction aims at (the denoised target when noise awareness is on).
    reference: Vec<f64>,
    error: Vec<f64>,
    dir: Vec<f64>,
    // line-search state (auto only): carried across cycles, see save_state
    best_err: f64,
    best_drive: Vec<f64>,
    best_dir: Vec<f64>,
    alpha: f64,
}

impl AutoLaw {
    /// The law `kind` (`padded` or `auto`) around the identified `frf`, for cycles of the
    /// declared kind `cycle`, with relative regularisation `r`; `tolerance_pct` decides whether
    /// the estimated noise floor matters (auto only).
    pub fn new(kind: LawKind, frf: &FrfMatrix, cycle: CycleKind, r: f64, tolerance_pct: f64) -> AutoLaw {
        let corrector = match cycle {
            CycleKind::Transient => Corrector::Linear(LinearConvolution::new(frf, r)),
            CycleKind::Periodic => Corrector::Circular(FixedFrfLaw::new(frf, r)),
        };
        let (n, n_in, n_out) = (frf.n, frf.n_in, frf.n_out);
        let noise = (kind == LawKind::Auto).then(|| NoiseModel::new(frf, r));
        AutoLaw {
            kind,
            corrector,
            n_out,
            tolerance_pct,
            noise,
            reference: Vec::new(),
            error: vec![0.0; n * n_out],
            dir: vec![0.0; n * n_in],
            best_err: f64::INFINITY,
            best_drive: vec![0.0; n * n_in],
            best_dir: vec![0.0; n * n_in],
            alpha: 1.0,
        }
    }

    fn direction(&mut self, drive: &[f64]) {
        match &mut self.corrector {
            Corrector::Linear(l) => l.solve(&self.error, &mut self.dir),
            Corrector::Circular(c) => {
                // The fixed-FRF step of `error` (a target with a zero response).
                let cycle = PlayedCycle { iteration: 0, target: &self.error, drive, response: None };
                c.step(&cycle, &mut self.dir);
            }
        }
    }

    /// Mean squared relative error per channel of `response` against the reference.
    fn score(&self, response: &[f64]) -> f64 {
        let n_out = self.n_out;
        let mut total = 0.0;
        for c in 0..n_out {
            let (mut e2, mut t2) = (0.0, 0.0);
            for (t, y) in self.reference.iter().skip(c).step_by(n_out).zip(response.iter().skip(c).step_by(n_out)) {
                e2 += (t - y) * (t - y);
                t2 += t * t;
            }
            total += if t2 > 0.0 { e2 / t2 } else { 0.0 };
        }
        total / n_out as f64
    }
}

impl CorrectionLaw for AutoLaw {
    fn kind(&self) -> LawKind {
        self.kind
    }

    fn prepare(&mut self, target: &[f64]) {
        self.reference = target.to_vec();
        if let Some(noise) = &mut self.noise {
            noise.estimate(target);
            if noise.matters(self.tolerance_pct) {
                self.reference.copy_from_slice(noise.denoised());
            }
        }
    }

    fn step(&mut self, cycle: &PlayedCycle<'_>, step: &mut [f64]) {
        if self.reference.is_empty() {
            self.prepare(cycle.target);
        }
        match cycle.response {
            None => {
                self.error.copy_from_slice(&self.reference);
                self.direction(cycle.drive);
                step.copy_from_slice(&self.dir);
                self.best_err = f64::INFINITY;
                self.best_drive.copy_from_slice(cycle.drive);
                self.best_dir.copy_from_slice(&self.dir);
                self.alpha = 1.0;
            }
            Some(y) => {
                for ((e, t), y) in self.error.iter_mut().zip(&self.reference).zip(y) {
                    *e = t - y;
                }
                let err = self.score(y);
                let search = self.kind == LawKind::Auto;
                if !search || err < self.best_err || self.alpha <= MIN_ALPHA {
                    // A better drive (or no line search): a fresh step from it.
                    if err < self.best_err {
                        self.best_err = err;
                        self.best_drive.copy_from_slice(cycle.drive);
                    }
                    self.direction(cycle.drive);
                    self.best_dir.copy_from_slice(&self.dir);
                    self.alpha = (2.0 * self.alpha).min(1.0);
                    for (s, d) in step.iter_mut().zip(&self.dir) {
                        *s = self.alpha * d;
                    }
                } else {
                    // Worse than the best drive: back off along the best drive's direction.
                    self.alpha *= 0.5;
                    for (((s, b), d), x) in step.iter_mut().zip(&self.best_drive).zip(&self.best_dir).zip(cycle.drive) {
                        *s = b + self.alpha * d - x;
                    }
                }
            }
        }
    }

    fn noise_floor_pct(&self) -> Option<&[f64]> {
        let noise = self.noise.as_ref()?;
        noise.matters(self.tolerance_pct).then(|| noise.floor_pct())
    }

    fn reference(&self) -> Option<&[f64]> {
        let noise = self.noise.as_ref()?;
        noise.matters(self.tolerance_pct).then_some(self.reference.as_slice())
    }

    fn save_state(&self) -> Vec<u8> {
        let mut w = StateWriter::default();
        w.f64(self.best_err);
        w.f64(self.alpha);
        w.slice(&self.best_drive);
        w.slice(&self.best_dir);
        w.into_bytes()
    }

    fn restore_state(&mut self, bytes: &[u8]) -> Result<(), LawStateError> {
        let bad = |reason: &str| LawStateError { len: bytes.len(), reason: reason.to_string() };
        let mut r = StateReader::new(bytes);
        let (Some(best_err), Some(alpha)) = (r.f64(), r.f64()) else {
            return Err(bad("too short for the auto law's best error and step fraction"));
        };
        if !(r.slice(&mut self.best_drive) && r.slice(&mut self.best_dir)) {
            return Err(bad("the best drive or direction does not match this cycle's length"));
        }
        self.best_err = best_err;
        self.alpha = alpha;
        Ok(())
    }
}
