//! The regularised pseudo-inverse per line, `H+ = (H^H H + (r s_max)^2 I)^-1 H^H`, computed once
//! per identification from faer's SVD as `V diag(s / (s^2 + (r s_max)^2)) U^H`. Inactive lines
//! get `H+ = 0`, so the correction never touches them.

use crate::cmat;
use crate::frf::FrfMatrix;
use faer::{c64, Mat};
use num_complex::Complex64;
use std::ops::Range;

const ZERO: Complex64 = Complex64::new(0.0, 0.0);

/// `H+` on every line, row-major (input, output) per line.
#[derive(Debug, Clone, PartialEq)]
pub struct InverseFrf {
    /// Input channels (rows of `H+`).
    pub n_in: usize,
    /// Output channels (columns of `H+`).
    pub n_out: usize,
    /// `H+` per line: index `(k * n_in + j) * n_out + i`.
    pub hp: Vec<Complex64>,
    /// Condition number `s_max / s_min` of `H` per line (infinite where inactive).
    pub condition: Vec<f64>,
}

impl InverseFrf {
    /// Inverts every active line of `frf` with relative regularisation `r`.
    pub fn new(frf: &FrfMatrix, r: f64) -> InverseFrf {
        let (n_out, n_in) = (frf.n_out, frf.n_in);
        let lines = frf.lines();
        let mut hp = vec![ZERO; lines * n_in * n_out];
        let mut condition = vec![f64::INFINITY; lines];
        for k in 0..lines {
            if !frf.active[k] {
                continue;
            }
            let h = frf.at(k);
            let m = Mat::<c64>::from_fn(n_out, n_in, |i, j| h[i * n_in + j]);
            let Ok(svd) = m.thin_svd() else { continue };
            let (u, s, v) = (svd.U(), svd.S().column_vector(), svd.V());
            let smax = (0..s.nrows()).map(|i| s[i].re).fold(0.0, f64::max);
            if smax <= 0.0 || !smax.is_finite() {
                continue;
            }
            let smin = (0..s.nrows()).map(|i| s[i].re).fold(f64::INFINITY, f64::min);
            condition[k] = smax / smin;
            let lam2 = (r * smax) * (r * smax);
            let out = &mut hp[k * n_in * n_out..(k + 1) * n_in * n_out];
            for q in 0..s.nrows() {
                let sq = s[q].re;
                // Without regularisation, directions at rounding level are dropped rather than
                // amplified.
                let w = if lam2 == 0.0 && sq <= 1e-13 * smax { 0.0 } else { sq / (sq * sq + lam2) };
                if w == 0.0 {
                    continue;
                }
                for j in 0..n_in {
                    let vj = v[(j, q)] * w;
                    for i in 0..n_out {
                        out[j * n_out + i] += vj * u[(i, q)].conj();
                    }
                }
            }
        }
        InverseFrf { n_in, n_out, hp, condition }
    }

    /// Number of lines.
    pub fn lines(&self) -> usize {
        self.hp.len() / (self.n_in * self.n_out)
    }

    /// `H+` at line `k` (row-major n_in x n_out).
    pub fn at(&self, k: usize) -> &[Complex64] {
        let m = self.n_in * self.n_out;
        &self.hp[k * m..(k + 1) * m]
    }

    /// `D = H+ E` on every line: `e[i]` is output channel `i`'s spectrum, `d[j]` receives input
    /// channel `j`'s. Allocation-free.
    pub fn apply(&self, e: &[Vec<Complex64>], d: &mut [Vec<Complex64>]) {
        let (n_in, n_out) = (self.n_in, self.n_out);
        let mut ev = [ZERO; crate::MAX_CHANNELS];
        let mut dv = [ZERO; crate::MAX_CHANNELS];
        for k in 0..self.lines() {
            for i in 0..n_out {
                ev[i] = e[i][k];
            }
            cmat::mat_vec(self.at(k), n_in, n_out, &ev[..n_out], &mut dv[..n_in]);
            for j in 0..n_in {
                d[j][k] = dv[j];
            }
        }
    }

    /// The runs of consecutive lines whose `H+` has a non-zero entry, in line order. Every other
    /// line's `H+` is exactly zero (inactive lines, lines whose inversion failed), so its
    /// correction is zero whatever the error: [`apply_runs`](Self::apply_runs) need not read it.
    pub fn nonzero_runs(&self) -> Vec<Range<usize>> {
        let m = self.n_in * self.n_out;
        let mut runs: Vec<Range<usize>> = Vec::new();
        for (k, h) in self.hp.chunks_exact(m).enumerate() {
            if h.iter().all(|x| x.re == 0.0 && x.im == 0.0) {
                continue;
            }
            match runs.last_mut() {
                Some(r) if r.end == k => r.end = k + 1,
                _ => runs.push(k..k + 1),
            }
        }
        runs
    }

    /// `D = H+ E` on contiguous channel-major spectra: `e[i * lines + k]` is output channel
    /// `i`'s line `k`, `d[j * lines + k]` receives input channel `j`'s. Only the lines of `runs`
    /// (from [`nonzero_runs`](Self::nonzero_runs)) are computed, `H+` streamed in memory order;
    /// the others get exactly zero. Each line is summed as [`apply`](Self::apply) sums it
    /// (`0 + h_0 e_0 + h_1 e_1 + ...`), so for a finite `E` the result is bit-identical to it
    /// (a zero line gives `+0` either way); the common channel counts run through fixed-size
    /// code. Allocation-free.
    pub fn apply_runs(&self, runs: &[Range<usize>], e: &[Complex64], d: &mut [Complex64]) {
        let lines = self.lines();
        // Zero the lines between the runs.
        let mut from = 0;
        for r in runs.iter().chain(std::iter::once(&(lines..lines))) {
            for dj in d.chunks_exact_mut(lines) {
                dj[from..r.start].fill(ZERO);
            }
            from = r.end;
        }
        let hp = &self.hp[..];
        match (self.n_in, self.n_out) {
            (1, 1) => apply_fixed::<1, 1>(hp, lines, runs, e, d),
            (1, 2) => apply_fixed::<1, 2>(hp, lines, runs, e, d),
            (2, 2) => apply_fixed::<2, 2>(hp, lines, runs, e, d),
            (2, 4) => apply_fixed::<2, 4>(hp, lines, runs, e, d),
            (4, 4) => apply_fixed::<4, 4>(hp, lines, runs, e, d),
            (4, 8) => apply_fixed::<4, 8>(hp, lines, runs, e, d),
            (n_in, n_out) => apply_any(hp, n_in, n_out, lines, runs, e, d),
        }
    }
}

/// [`InverseFrf::apply_runs`] for `NI` inputs and `NO` outputs known at compile time: the
/// per-line product unrolled, the channels as fixed arrays of slices.
fn apply_fixed<const NI: usize, const NO: usize>(
    hp: &[Complex64],
    lines: usize,
    runs: &[Range<usize>],
    e: &[Complex64],
    d: &mut [Complex64],
) {
    let mut e_ch = e.chunks_exact(lines);
    let e_ch: [&[Complex64]; NO] = std::array::from_fn(|_| e_ch.next().unwrap_or(&[]));
    let mut d_ch = d.chunks_exact_mut(lines);
    let mut d_ch: [&mut [Complex64]; NI] = std::array::from_fn(|_| d_ch.next().unwrap_or(&mut []));
    for r in runs {
        let h = &hp[r.start * NI * NO..r.end * NI * NO];
        for (k, hk) in r.clone().zip(h.chunks_exact(NI * NO)) {
            let ev: [Complex64; NO] = std::array::from_fn(|i| e_ch[i][k]);
            for (j, dj) in d_ch.iter_mut().enumerate() {
                let row = &hk[j * NO..(j + 1) * NO];
                let mut acc = ZERO;
                for i in 0..NO {
                    acc += row[i] * ev[i];
                }
                dj[k] = acc;
            }
        }
    }
}

/// [`InverseFrf::apply_runs`] for any channel counts (up to [`crate::MAX_CHANNELS`]).
fn apply_any(
    hp: &[Complex64],
    n_in: usize,
    n_out: usize,
    lines: usize,
    runs: &[Range<usize>],
    e: &[Complex64],
    d: &mut [Complex64],
) {
    let m = n_in * n_out;
    let mut ev = [ZERO; crate::MAX_CHANNELS];
    let mut dv = [ZERO; crate::MAX_CHANNELS];
    for r in runs {
        for k in r.clone() {
            for (i, x) in ev.iter_mut().enumerate().take(n_out) {
                *x = e[i * lines + k];
            }
            cmat::mat_vec(&hp[k * m..(k + 1) * m], n_in, n_out, &ev[..n_out], &mut dv[..n_in]);
            for (j, x) in dv.iter().enumerate().take(n_in) {
                d[j * lines + k] = *x;
            }
        }
    }
}
