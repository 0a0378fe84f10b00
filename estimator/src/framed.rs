//! The regularised inverse applied frame by frame to a drive cycle longer than the
//! identification period (`docs/method.md`, "Drives longer than the identification").
//!
//! The FRF is identified on the `m` samples of one identification period, so `H+` is known on
//! its `m/2 + 1` lines. Per (input, output) pair its inverse transform is an impulse response
//! of `m` samples, circular, centred on lag zero (the regularised inverse of a causal rig is not
//! causal). It is windowed (Tukey: flat over the lags `|s| <= m/4`, a raised-cosine taper to zero
//! at `|s| = m/2`) so the wrap-around of the circular response does not reach the other end,
//! delayed by `m/2` to make it causal, and transformed once on a frame of `2m` samples. A drive
//! error of any length `n` is then corrected by overlap-save: per hop of `m` samples, one frame
//! of `2m` error samples per output is transformed, multiplied line by line by the kernel's
//! spectra (the [`PackedInverse`] product, the same kernels as the whole-cycle law), and
//! transformed back; the last `m` samples of the frame are the step's next `m` samples. Memory
//! and work per frame depend on `m` only: the planned transforms, the kernel and two frame
//! buffers, allocated once; nothing is allocated per frame.
//!
//! Outside the cycle the error is zero for a transient cycle (the step is the linear
//! convolution of the error with the windowed response: no wrap-around from the cycle's end to
//! its start) and the cycle repeated for a periodic one (the circular convolution over the
//! whole cycle). When the windowed response equals the unwindowed one (its taps beyond `m/4` are
//! zero) and `n` is a multiple of `m`, the periodic step equals the whole-cycle step with `H+`
//! sampled on the cycle's lines, to rounding (the tests compare them).

use crate::inverse::InverseFrf;
use crate::packed_inverse::PackedInverse;
use crate::spectrum::{CycleFft, FftPlanner};
use num_complex::Complex64;

const ZERO: Complex64 = Complex64::new(0.0, 0.0);

/// How the error continues outside the cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Extension {
    /// Zero before and after (a transient cycle starts from rest): linear convolution.
    Zero,
    /// The cycle repeated (a periodic cycle): circular convolution over the cycle.
    Periodic,
}

/// The Tukey window of the centred impulse response at lag `s` (`-m/2 <= s < m/2`): 1 for
/// `|s| <= m/4`, a raised cosine down to 0 at `|s| = m/2`.
pub fn lag_window(s: isize, m: usize) -> f64 {
    let a = s.unsigned_abs() as f64;
    let flat = m as f64 / 4.0;
    if a <= flat {
        1.0
    } else {
        let x = ((a - flat) / flat).min(1.0);
        0.5 * (1.0 + (std::f64::consts::PI * x).cos())
    }
}

/// `step = H+ e` frame by frame (see the module documentation).
pub struct FramedInverse {
    /// Identification period: impulse-response length and hop.
    m: usize,
    n_in: usize,
    n_out: usize,
    /// Transforms of one `2m`-sample frame.
    fft: CycleFft,
    /// The windowed, delayed impulse responses' spectra on the frame's `m + 1` lines.
    kernel: PackedInverse,
    /// One frame per channel, `max(n_in, n_out)` channels.
    time: Vec<f64>,
    /// One frame's lines per channel, `max(n_in, n_out)` channels.
    spec: Vec<Complex64>,
}

impl FramedInverse {
    /// The frame-wise correction with the pseudo-inverse `inverse`, known on the lines of an
    /// identification period of `m` samples (`m` even, `inverse.lines() == m/2 + 1`), its
    /// transforms planned by `planner`. Everything is allocated here, once.
    pub fn new(inverse: &InverseFrf, m: usize, planner: &mut FftPlanner) -> FramedInverse {
        let (n_in, n_out) = (inverse.n_in, inverse.n_out);
        let pairs = n_in * n_out;
        let id_lines = m / 2 + 1;
        debug_assert_eq!(inverse.lines(), id_lines);
        let mut id_fft = CycleFft::planned(m, planner);
        let mut fft = CycleFft::planned(2 * m, planner);
        let frame_lines = fft.lines();
        let mut hp = vec![ZERO; frame_lines * pairs];
        let mut line = vec![ZERO; id_lines];
        let mut ir = vec![0.0; m];
        let mut frame = vec![0.0; 2 * m];
        let mut frame_spec = vec![ZERO; frame_lines];
        let half = m / 2;
        for j in 0..n_in {
            for i in 0..n_out {
                let e = j * n_out + i;
                for (k, l) in line.iter_mut().enumerate() {
                    *l = inverse.hp[k * pairs + e];
                }
                if line.iter().all(|x| *x == ZERO) {
                    continue;
                }
                // circular impulse response, lag s at index s mod m
                id_fft.inverse_channel(&line, &mut ir, 1, 0, false);
                frame.iter_mut().for_each(|x| *x = 0.0);
                // frame index t = s + m/2 for s in -m/2..m/2: causal, delayed by m/2
                for (t, x) in frame.iter_mut().enumerate().take(m) {
                    let s = t as isize - half as isize;
                    *x = ir[s.rem_euclid(m as isize) as usize] * lag_window(s, m);
                }
                fft.forward_channel(&frame, 1, 0, &mut frame_spec);
                for (k, x) in frame_spec.iter().enumerate() {
                    hp[k * pairs + e] = *x;
                }
            }
        }
        let kernel = PackedInverse::new(InverseFrf { n_in, n_out, hp, condition: vec![f64::INFINITY; frame_lines] });
        let channels = n_in.max(n_out);
        FramedInverse {
            m,
            n_in,
            n_out,
            fft,
            kernel,
            time: vec![0.0; 2 * m * channels],
            spec: vec![ZERO; frame_lines * channels],
        }
    }

    /// The identification period (hop) in samples.
    pub fn period(&self) -> usize {
        self.m
    }

    /// Writes `H+ (target - response)` (or `H+ target` without a response) into `step`: the
    /// error is `target - response`, outputs interleaved, `n` samples; `step` receives `n`
    /// samples, inputs interleaved. `extension` says what the error is outside the cycle.
    /// Allocation-free.
    pub fn apply(&mut self, target: &[f64], response: Option<&[f64]>, extension: Extension, step: &mut [f64]) {
        let (m, n_in, n_out) = (self.m, self.n_in, self.n_out);
        let n = target.len() / n_out;
        let f = 2 * m;
        let lines = self.fft.lines();
        let scale = 1.0 / f as f64;
        let delay = m / 2;
        let mut start = 0usize;
        while start < n {
            // frame sample p holds error sample start + delay - m + p
            let base = start as isize + delay as isize - m as isize;
            for p in 0..f {
                let t = base + p as isize;
                let src = match extension {
                    Extension::Zero => (t >= 0 && (t as usize) < n).then_some(t as usize),
                    Extension::Periodic => Some(t.rem_euclid(n as isize) as usize),
                };
                for i in 0..n_out {
                    self.time[i * f + p] = match src {
                        None => 0.0,
                        Some(s) => {
                            let x = target[s * n_out + i];
                            match response {
                                Some(y) => x - y[s * n_out + i],
                                None => x,
                            }
                        }
                    };
                }
            }
            for (x, spec) in self.time.chunks_exact_mut(f).zip(self.spec.chunks_exact_mut(lines)).take(n_out) {
                self.fft.forward_in_place(x, spec);
            }
            self.kernel.apply_in_place(&mut self.spec);
            for (spec, x) in self.spec.chunks_exact_mut(lines).zip(self.time.chunks_exact_mut(f)).take(n_in) {
                self.fft.inverse_in_place(spec, x);
            }
            let valid = m.min(n - start);
            for q in 0..valid {
                for j in 0..n_in {
                    step[(start + q) * n_in + j] = self.time[j * f + m + q] * scale;
                }
            }
            start += m;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::law::{CorrectionLaw, FixedFrfLaw, PlayedCycle};

    /// Deterministic uniform values in [-0.5, 0.5) (xorshift64*).
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        }
    }

    /// A short two-sided FIR per (input, output) pair, taps at lags `-taps..=taps`, and its
    /// `H+` sampled on the lines of a period of `len` samples.
    fn fir_inverse(fir: &[Vec<f64>], taps: usize, n_in: usize, n_out: usize, len: usize) -> InverseFrf {
        let mut fft = CycleFft::new(len);
        let lines = len / 2 + 1;
        let mut hp = vec![ZERO; lines * n_in * n_out];
        let mut x = vec![0.0; len];
        let mut spec = vec![ZERO; lines];
        for (e, c) in fir.iter().enumerate() {
            x.iter_mut().for_each(|v| *v = 0.0);
            for (l, v) in c.iter().enumerate() {
                let s = l as isize - taps as isize;
                x[s.rem_euclid(len as isize) as usize] = *v;
            }
            fft.forward_channel(&x, 1, 0, &mut spec);
            for k in 0..lines {
                hp[k * n_in * n_out + e] = spec[k];
            }
        }
        InverseFrf { n_in, n_out, hp, condition: vec![1.0; lines] }
    }

    fn random_fir(rng: &mut Rng, pairs: usize, taps: usize) -> Vec<Vec<f64>> {
        (0..pairs).map(|_| (0..2 * taps + 1).map(|_| rng.next()).collect()).collect()
    }

    #[test]
    fn periodic_frames_equal_the_whole_cycle_step_when_both_are_exact() {
        // 2 inputs, 3 outputs; FIR taps within |s| <= m/8 (inside the window's flat part);
        // a drive of 8 identification periods.
        let (n_in, n_out, m, periods) = (2, 3, 64, 8);
        let n = m * periods;
        let taps = m / 8;
        let mut rng = Rng(0x1234_5678_9abc_def1);
        let fir = random_fir(&mut rng, n_in * n_out, taps);
        let target: Vec<f64> = (0..n * n_out).map(|_| rng.next()).collect();
        let response: Vec<f64> = (0..n * n_out).map(|_| 0.3 * rng.next()).collect();
        let mut planner = FftPlanner::new();
        let mut framed = FramedInverse::new(&fir_inverse(&fir, taps, n_in, n_out, m), m, &mut planner);
        let mut got = vec![f64::NAN; n * n_in];
        framed.apply(&target, Some(&response), Extension::Periodic, &mut got);
        let mut whole = FixedFrfLaw::with_inverse(fir_inverse(&fir, taps, n_in, n_out, n), n, &mut planner);
        let mut want = vec![0.0; n * n_in];
        whole.step(&PlayedCycle { target: &target, drive: &vec![0.0; n * n_in], response: Some(&response) }, &mut want);
        let peak = want.iter().fold(0.0_f64, |a, x| a.max(x.abs()));
        let worst = got.iter().zip(&want).fold(0.0_f64, |a, (g, w)| a.max((g - w).abs()));
        assert!(peak > 0.1, "the step is not trivial: {peak}");
        assert!(worst <= 1e-12 * peak, "frame-wise differs from whole-cycle by {worst} (peak {peak})");
    }

    #[test]
    fn zero_extension_is_the_linear_convolution_for_any_length() {
        let (n_in, n_out, m) = (1, 2, 32);
        let taps = m / 8;
        let mut rng = Rng(0x0bad_cafe_f00d_1234);
        let fir = random_fir(&mut rng, n_in * n_out, taps);
        let mut framed = FramedInverse::new(&fir_inverse(&fir, taps, n_in, n_out, m), m, &mut FftPlanner::new());
        // not a multiple of the period, shorter and longer than one
        for n in [m / 2 + 3, 5 * m + 7] {
            let target: Vec<f64> = (0..n * n_out).map(|_| rng.next()).collect();
            let mut got = vec![f64::NAN; n * n_in];
            framed.apply(&target, None, Extension::Zero, &mut got);
            for (t, g) in got.iter().enumerate() {
                let mut want = 0.0;
                for (i, c) in fir.iter().enumerate() {
                    for (l, v) in c.iter().enumerate() {
                        let src = t as isize - (l as isize - taps as isize);
                        if src >= 0 && (src as usize) < n {
                            want += v * target[src as usize * n_out + i];
                        }
                    }
                }
                assert!((g - want).abs() <= 1e-12, "n={n} t={t}: {g} != {want}");
            }
        }
    }

    #[test]
    fn the_window_tapers_long_responses_and_keeps_short_ones() {
        let m = 64;
        assert_eq!(lag_window(0, m), 1.0);
        assert_eq!(lag_window(16, m), 1.0);
        assert_eq!(lag_window(-16, m), 1.0);
        assert!((lag_window(24, m) - 0.5).abs() < 1e-12);
        assert!(lag_window(-32, m).abs() < 1e-12);
    }
}
