//! The thesis' law: the FRF identified once, `step = H+ (T - Y)` line by line in the frequency
//! domain, `H+` the regularised pseudo-inverse.
//!
//! One step is five passes over the cycle, with no intermediate copies: the error `T - Y` read
//! from the interleaved target and response and written straight into one contiguous buffer per
//! output channel; the forward FFT of each; `H+ E` in place on the spectra, on the lines where
//! `H+` is not zero, `H+` streamed once in memory order ([`PackedInverse`]); the inverse FFT of
//! each input channel, back into the time buffers; and the `1/N` scaling fused with the write
//! into the interleaved step. The time and the spectrum buffers each serve both directions, so
//! the step touches as little memory as it can. The result is bit-identical to transforming,
//! multiplying and transforming back channel by channel (the tests compare the bits).

use super::{CorrectionLaw, PlayedCycle};
use crate::frf::FrfMatrix;
use crate::inverse::InverseFrf;
use crate::packed_inverse::PackedInverse;
use crate::spectrum::{CycleFft, FftPlanner};
use num_complex::Complex64;
use rigloop_scenario::scenario::LawKind;

/// `step = H+ (T - Y)` with a fixed `H+`.
pub struct FixedFrfLaw {
    inverse: PackedInverse,
    fft: CycleFft,
    n_in: usize,
    n_out: usize,
    /// One contiguous cycle per channel, `max(n_in, n_out)` channels: the error before the
    /// forward FFTs (their work space), the unscaled step after the inverse ones.
    time: Vec<f64>,
    /// One contiguous block of lines per channel, `max(n_in, n_out)` channels: the error's
    /// spectra, then in place the step's (the inverse FFTs' work space).
    spec: Vec<Complex64>,
}

impl FixedFrfLaw {
    /// The law around the pseudo-inverse of `frf` with relative regularisation `r`, its FFTs
    /// from `fft`; buffers are allocated here, once.
    pub fn new(frf: &FrfMatrix, r: f64, fft: &mut FftPlanner) -> FixedFrfLaw {
        FixedFrfLaw::with_inverse(InverseFrf::new(frf, r), frf.n, fft)
    }

    /// The law around an already computed inverse, for cycles of `n` samples.
    pub fn with_inverse(inverse: InverseFrf, n: usize, fft: &mut FftPlanner) -> FixedFrfLaw {
        FixedFrfLaw::with_packed(PackedInverse::new(inverse), n, fft)
    }

    /// The law around an already packed inverse, for cycles of `n` samples.
    pub fn with_packed(inverse: PackedInverse, n: usize, planner: &mut FftPlanner) -> FixedFrfLaw {
        let fft = CycleFft::planned(n, planner);
        let lines = fft.lines();
        let (n_in, n_out) = (inverse.n_in, inverse.n_out);
        let channels = n_in.max(n_out);
        FixedFrfLaw {
            inverse,
            fft,
            n_in,
            n_out,
            time: vec![0.0; n * channels],
            spec: vec![Complex64::new(0.0, 0.0); lines * channels],
        }
    }

    /// The packed inverse in use.
    pub fn inverse(&self) -> &PackedInverse {
        &self.inverse
    }
}

impl CorrectionLaw for FixedFrfLaw {
    fn kind(&self) -> LawKind {
        LawKind::FixedFrf
    }

    fn step(&mut self, cycle: &PlayedCycle<'_>, step: &mut [f64]) {
        let n = self.fft.len();
        let lines = self.fft.lines();
        let (n_in, n_out) = (self.n_in, self.n_out);
        deinterleave_error(cycle.target, cycle.response, n_out, &mut self.time[..n * n_out]);
        for (x, spec) in self.time.chunks_exact_mut(n).zip(self.spec.chunks_exact_mut(lines)).take(n_out) {
            self.fft.forward_in_place(x, spec);
        }
        self.inverse.apply_in_place(&mut self.spec);
        for (spec, x) in self.spec.chunks_exact_mut(lines).zip(self.time.chunks_exact_mut(n)).take(n_in) {
            self.fft.inverse_in_place(spec, x);
        }
        interleave_scaled(&self.time[..n * n_in], n_in, 1.0 / n as f64, step);
    }
}

/// Writes `target - response` (or the target alone without a response), interleaved with
/// `channels` per sample, into `out` as one contiguous cycle per channel.
fn deinterleave_error(target: &[f64], response: Option<&[f64]>, channels: usize, out: &mut [f64]) {
    match channels {
        1 => deinterleave_fixed::<1>(target, response, out),
        2 => deinterleave_fixed::<2>(target, response, out),
        4 => deinterleave_fixed::<4>(target, response, out),
        8 => deinterleave_fixed::<8>(target, response, out),
        c => {
            let n = out.len() / c;
            for (i, ch) in out.chunks_exact_mut(n).enumerate() {
                match response {
                    Some(y) => {
                        let pairs = target.iter().skip(i).step_by(c).zip(y.iter().skip(i).step_by(c));
                        for (e, (t, y)) in ch.iter_mut().zip(pairs) {
                            *e = t - y;
                        }
                    }
                    None => {
                        for (e, t) in ch.iter_mut().zip(target.iter().skip(i).step_by(c)) {
                            *e = *t;
                        }
                    }
                }
            }
        }
    }
}

/// [`deinterleave_error`] for `C` channels known at compile time: one pass over the cycle.
fn deinterleave_fixed<const C: usize>(target: &[f64], response: Option<&[f64]>, out: &mut [f64]) {
    let n = out.len() / C;
    let mut chans = out.chunks_exact_mut(n);
    let chans: [&mut [f64]; C] = std::array::from_fn(|_| chans.next().unwrap_or(&mut []));
    match response {
        Some(y) => {
            for (s, (t, y)) in target.chunks_exact(C).zip(y.chunks_exact(C)).take(n).enumerate() {
                for i in 0..C {
                    chans[i][s] = t[i] - y[i];
                }
            }
        }
        None => {
            for (s, t) in target.chunks_exact(C).take(n).enumerate() {
                for i in 0..C {
                    chans[i][s] = t[i];
                }
            }
        }
    }
}

/// Writes `scale * src` (one contiguous cycle per channel) into `out`, interleaved with
/// `channels` per sample.
fn interleave_scaled(src: &[f64], channels: usize, scale: f64, out: &mut [f64]) {
    match channels {
        1 => interleave_fixed::<1>(src, scale, out),
        2 => interleave_fixed::<2>(src, scale, out),
        4 => interleave_fixed::<4>(src, scale, out),
        c => {
            let n = src.len() / c;
            for (j, ch) in src.chunks_exact(n).enumerate() {
                for (x, t) in out.iter_mut().skip(j).step_by(c).zip(ch) {
                    *x = t * scale;
                }
            }
        }
    }
}

/// [`interleave_scaled`] for `C` channels known at compile time: one pass over the cycle.
fn interleave_fixed<const C: usize>(src: &[f64], scale: f64, out: &mut [f64]) {
    let n = src.len() / C;
    let mut chans = src.chunks_exact(n);
    let chans: [&[f64]; C] = std::array::from_fn(|_| chans.next().unwrap_or(&[]));
    for (s, x) in out.chunks_exact_mut(C).take(n).enumerate() {
        for j in 0..C {
            x[j] = chans[j][s] * scale;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::ops::Range;

    /// A small deterministic generator of uniform values (xorshift64*).
    struct Rng(u64);
    impl Rng {
        fn random_range(&mut self, r: Range<f64>) -> f64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            let u = (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64;
            r.start + u * (r.end - r.start)
        }
    }

    /// The step as the law computed it before its passes were fused: strided FFTs of each
    /// channel, `H+ E` on every line, strided scaled inverse FFTs.
    fn reference_step(inv: &InverseFrf, n: usize, cycle: &PlayedCycle<'_>, step: &mut [f64]) {
        let (n_in, n_out) = (inv.n_in, inv.n_out);
        let mut fft = CycleFft::new(n);
        let lines = fft.lines();
        let error: Vec<f64> = match cycle.response {
            Some(y) => cycle.target.iter().zip(y).map(|(t, y)| t - y).collect(),
            None => cycle.target.to_vec(),
        };
        let mut e = vec![vec![Complex64::new(0.0, 0.0); lines]; n_out];
        let mut d = vec![vec![Complex64::new(0.0, 0.0); lines]; n_in];
        for (i, ei) in e.iter_mut().enumerate() {
            fft.forward_channel(&error, n_out, i, ei);
        }
        inv.apply(&e, &mut d);
        for (j, dj) in d.iter().enumerate() {
            fft.inverse_channel(dj, step, n_in, j, false);
        }
    }

    /// A random `H+` on `n/2 + 1` lines, with the lines in `zero` exactly zero.
    fn random_inverse(rng: &mut Rng, n: usize, n_in: usize, n_out: usize, zero: &[Range<usize>]) -> InverseFrf {
        let lines = n / 2 + 1;
        let mut hp: Vec<Complex64> = (0..lines * n_in * n_out)
            .map(|_| Complex64::new(rng.random_range(-2.0..2.0), rng.random_range(-2.0..2.0)))
            .collect();
        for r in zero {
            hp[r.start * n_in * n_out..r.end * n_in * n_out].fill(Complex64::new(0.0, 0.0));
        }
        InverseFrf { n_in, n_out, hp, condition: vec![1.0; lines] }
    }

    #[test]
    fn fused_step_is_bit_identical_to_the_channel_by_channel_step() {
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        // Fixed-size shapes and generic ones (more inputs than outputs too), even and odd lengths, with and without zero lines.
        let shapes = [(1, 1), (1, 2), (2, 2), (2, 4), (4, 4), (4, 8), (3, 5), (2, 3), (4, 2), (3, 1)];
        for (s, &(n_in, n_out)) in shapes.iter().enumerate() {
            for n in [64usize, 75] {
                let lines = n / 2 + 1;
                let zero: Vec<Range<usize>> = if s % 2 == 0 { vec![0..3, 10..12, lines - 5..lines] } else { vec![] };
                let inv = random_inverse(&mut rng, n, n_in, n_out, &zero);
                let target: Vec<f64> = (0..n * n_out).map(|_| rng.random_range(-1e4..1e4)).collect();
                let response: Vec<f64> = (0..n * n_out).map(|_| rng.random_range(-1e4..1e4)).collect();
                let drive = vec![0.0; n * n_in];
                for (avx2, response) in [(true, Some(&response[..])), (true, None), (false, Some(&response[..]))] {
                    let mut law = FixedFrfLaw::with_packed(
                        PackedInverse::with_kernel(inv.clone(), avx2),
                        n,
                        &mut FftPlanner::new(),
                    );
                    let cycle = PlayedCycle { target: &target, drive: &drive, response };
                    let mut want = vec![f64::NAN; n * n_in];
                    let mut got = vec![f64::NAN; n * n_in];
                    reference_step(&inv, n, &cycle, &mut want);
                    // Twice: buffers left by a previous step must not matter.
                    law.step(&cycle, &mut got);
                    law.step(&cycle, &mut got);
                    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                    assert_eq!(
                        bits(&got),
                        bits(&want),
                        "{n_in}x{n_out} n={n} avx2={avx2} response={}",
                        response.is_some()
                    );
                }
            }
        }
    }

    #[test]
    fn an_all_zero_inverse_gives_a_zero_step() {
        let mut rng = Rng(0x2545_f491_4f6c_dd1d);
        let inv = random_inverse(&mut rng, 32, 2, 4, &[0..9, 9..17]);
        let mut law = FixedFrfLaw::with_inverse(inv, 32, &mut FftPlanner::new());
        assert_eq!(law.inverse().stored_lines(), 0);
        let target: Vec<f64> = (0..32 * 4).map(|i| i as f64).collect();
        let mut step = vec![f64::NAN; 32 * 2];
        law.step(&PlayedCycle { target: &target, drive: &[0.0; 64], response: None }, &mut step);
        assert!(step.iter().all(|x| *x == 0.0), "{step:?}");
    }
}
