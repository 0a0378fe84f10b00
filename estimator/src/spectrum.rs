//! Real FFTs of whole cycles, planned once per length and reused for every channel and cycle.

use num_complex::Complex64;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use std::sync::Arc;

/// The FFT planner a campaign shares among its identification and its law: RustFFT's planner
/// caches every plan it makes, so the transforms of one cycle length are planned once and
/// shared (`Arc`) by every [`CycleFft`] planned from it.
pub type FftPlanner = RealFftPlanner<f64>;

/// A forward/inverse real FFT pair for one cycle length, with its scratch buffers.
pub struct CycleFft {
    n: usize,
    forward: Arc<dyn RealToComplex<f64>>,
    inverse: Arc<dyn ComplexToReal<f64>>,
    time: Vec<f64>,
    freq: Vec<Complex64>,
    scratch: Vec<Complex64>,
}

impl CycleFft {
    /// Plans both transforms for cycles of `n` samples with a planner of its own (one-off
    /// transforms: target set-up, tests).
    pub fn new(n: usize) -> CycleFft {
        CycleFft::planned(n, &mut FftPlanner::new())
    }

    /// Both transforms for cycles of `n` samples from the shared `planner`.
    pub fn planned(n: usize, planner: &mut FftPlanner) -> CycleFft {
        let forward = planner.plan_fft_forward(n);
        let inverse = planner.plan_fft_inverse(n);
        let scratch_len = forward.get_scratch_len().max(inverse.get_scratch_len());
        CycleFft {
            n,
            forward,
            inverse,
            time: vec![0.0; n],
            freq: vec![Complex64::new(0.0, 0.0); n / 2 + 1],
            scratch: vec![Complex64::new(0.0, 0.0); scratch_len],
        }
    }

    /// Samples per cycle.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Always false: a cycle has samples.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Number of frequency lines (`n/2 + 1`, DC to Nyquist).
    pub fn lines(&self) -> usize {
        self.n / 2 + 1
    }

    /// Forward transform of channel `ch` of an interleaved cycle (`channels` per sample) into
    /// `out` (unnormalised: `X_k = sum x_n e^{-2 pi i k n / N}`).
    pub fn forward_channel(&mut self, data: &[f64], channels: usize, ch: usize, out: &mut [Complex64]) {
        for (t, x) in self.time.iter_mut().zip(data.iter().skip(ch).step_by(channels)) {
            *t = *x;
        }
        // Lengths are ours, so the transform cannot fail.
        let _ = self.forward.process_with_scratch(&mut self.time, out, &mut self.scratch);
    }

    /// Forward transform of one contiguous channel `time` into `out`, for callers that gather
    /// their channels themselves (no copy here). `time` is used as the transform's work space and
    /// holds garbage afterwards. Same result as [`forward_channel`](Self::forward_channel) on the
    /// same samples.
    pub fn forward_in_place(&mut self, time: &mut [f64], out: &mut [Complex64]) {
        // Lengths are the caller's cycle length; a mismatch leaves `out` untouched.
        let _ = self.forward.process_with_scratch(time, out, &mut self.scratch);
    }

    /// Inverse transform of `spec` into one contiguous channel `out`, **unscaled** (the caller
    /// applies `1/N` where it writes the result) and without a copy: `spec` is used as the
    /// transform's work space and holds garbage afterwards. Like
    /// [`inverse_channel`](Self::inverse_channel), the imaginary parts of the DC and (even
    /// length) Nyquist lines are taken as zero.
    pub fn inverse_in_place(&mut self, spec: &mut [Complex64], out: &mut [f64]) {
        spec[0].im = 0.0;
        if self.n.is_multiple_of(2) {
            let last = spec.len() - 1;
            spec[last].im = 0.0;
        }
        let _ = self.inverse.process_with_scratch(spec, out, &mut self.scratch);
    }

    /// Inverse transform of `spec` into channel `ch` of an interleaved cycle, scaled by `1/N` so
    /// that it inverts [`forward_channel`](Self::forward_channel); `add` accumulates instead of
    /// overwriting.
    pub fn inverse_channel(&mut self, spec: &[Complex64], data: &mut [f64], channels: usize, ch: usize, add: bool) {
        self.freq.copy_from_slice(spec);
        // A real signal's DC and (even length) Nyquist lines are real.
        self.freq[0].im = 0.0;
        if self.n.is_multiple_of(2) {
            let last = self.freq.len() - 1;
            self.freq[last].im = 0.0;
        }
        let _ = self.inverse.process_with_scratch(&mut self.freq, &mut self.time, &mut self.scratch);
        let scale = 1.0 / self.n as f64;
        for (x, t) in data.iter_mut().skip(ch).step_by(channels).zip(&self.time) {
            if add {
                *x += t * scale;
            } else {
                *x = t * scale;
            }
        }
    }
}
