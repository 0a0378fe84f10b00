//! The identified FRF as plain data: what `frf.bin` and `frf.csv` are written from. The
//! estimator's `FrfMatrix` becomes one at its edge (`rigloop_estimator::record`), so the run
//! directory needs none of the estimator's numerics.

use num_complex::Complex64;

/// The identified (active) lines of an FRF with their coherence, channels by name.
#[derive(Debug, Clone, PartialEq)]
pub struct IdentifiedFrf {
    /// The response channels (the FRF's outputs).
    pub outputs: Vec<String>,
    /// The drive channels (the FRF's inputs).
    pub inputs: Vec<String>,
    /// Samples per cycle: line `k` is at `k / (n dt)` Hz.
    pub n: usize,
    /// Sample interval, s.
    pub dt: f64,
    /// The identified lines' indices, increasing (within `0..=n/2`).
    pub lines: Vec<usize>,
    /// `H` per stored line, row-major (output, input): index `(r * n_out + o) * n_in + i` for
    /// the `r`-th entry of `lines`.
    pub h: Vec<Complex64>,
    /// Coherence per stored line and (output, input), same indexing: the multiple coherence of
    /// the output, repeated across the inputs of the row.
    pub coherence: Vec<f64>,
}

impl IdentifiedFrf {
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

    /// `H` of the `r`-th stored line (row-major n_out x n_in).
    pub fn at(&self, r: usize) -> &[Complex64] {
        let m = self.n_out() * self.n_in();
        &self.h[r * m..(r + 1) * m]
    }

    /// Coherence of the `r`-th stored line (row-major n_out x n_in).
    pub fn coherence_at(&self, r: usize) -> &[f64] {
        let m = self.n_out() * self.n_in();
        &self.coherence[r * m..(r + 1) * m]
    }
}
