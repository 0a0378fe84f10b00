//! The thesis' law: the FRF identified once, `step = H+ (T - Y)` line by line in the frequency
//! domain, `H+` the regularised pseudo-inverse.

use super::{CorrectionLaw, PlayedCycle};
use crate::frf::FrfMatrix;
use crate::inverse::InverseFrf;
use crate::spectrum::CycleFft;
use num_complex::Complex64;
use rigloop_scenario::scenario::LawKind;

/// `step = H+ (T - Y)` with a fixed `H+`.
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
    /// The law around the pseudo-inverse of `frf` with relative regularisation `r`; buffers are
    /// allocated here, once.
    pub fn new(frf: &FrfMatrix, r: f64) -> FixedFrfLaw {
        FixedFrfLaw::with_inverse(InverseFrf::new(frf, r), frf.n)
    }

    /// The law around an already computed inverse, for cycles of `n` samples.
    pub fn with_inverse(inverse: InverseFrf, n: usize) -> FixedFrfLaw {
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
    fn kind(&self) -> LawKind {
        LawKind::FixedFrf
    }

    fn step(&mut self, cycle: &PlayedCycle<'_>, step: &mut [f64]) {
        match cycle.response {
            Some(y) => {
                for ((e, t), y) in self.error.iter_mut().zip(cycle.target).zip(y) {
                    *e = t - y;
                }
            }
            None => self.error.copy_from_slice(cycle.target),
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
