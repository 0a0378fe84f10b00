//! The identified FRF as the run directory sees it: what `frf.bin` and `frf.csv` are written
//! from. A borrowed view of plain slices: the estimator lends its `FrfMatrix`'s own storage at
//! its edge (`rigloop_estimator::record`), so writing the files copies nothing and the run
//! directory needs none of the estimator's numerics.

use num_complex::Complex64;

/// An FRF on every line `0..=n/2` with the lines that were identified marked, channels by name;
/// only the identified (active) lines are written.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IdentifiedFrf<'a> {
    /// The response channels (the FRF's outputs).
    pub outputs: &'a [String],
    /// The drive channels (the FRF's inputs).
    pub inputs: &'a [String],
    /// Samples per cycle: line `k` is at `k / (n dt)` Hz.
    pub n: usize,
    /// Sample interval, s.
    pub dt: f64,
    /// Per line `0..=n/2`: whether it was identified.
    pub active: &'a [bool],
    /// `H` per line `0..=n/2`, row-major (output, input): index `(k * n_out + o) * n_in + i`.
    pub h: &'a [Complex64],
    /// Coherence per line and (output, input), same indexing: the multiple coherence of the
    /// output, repeated across the inputs of the row.
    pub coherence: &'a [f64],
}

impl IdentifiedFrf<'_> {
    /// Output channels.
    pub fn n_out(&self) -> usize {
        self.outputs.len()
    }

    /// Input channels.
    pub fn n_in(&self) -> usize {
        self.inputs.len()
    }

    /// Frequency of line index `k` in Hz.
    pub fn frequency(&self, k: usize) -> f64 {
        k as f64 / (self.n as f64 * self.dt)
    }

    /// The identified lines' indices, increasing.
    pub fn lines(&self) -> impl Iterator<Item = usize> + '_ {
        self.active.iter().enumerate().filter(|(_, a)| **a).map(|(k, _)| k)
    }

    /// How many lines were identified.
    pub fn identified_lines(&self) -> usize {
        self.active.iter().filter(|a| **a).count()
    }

    /// `H` at line `k` (row-major n_out x n_in).
    pub fn at(&self, k: usize) -> &[Complex64] {
        let m = self.n_out() * self.n_in();
        &self.h[k * m..(k + 1) * m]
    }

    /// Coherence at line `k` (row-major n_out x n_in).
    pub fn coherence_at(&self, k: usize) -> &[f64] {
        let m = self.n_out() * self.n_in();
        &self.coherence[k * m..(k + 1) * m]
    }
}
