//! The regularised pseudo-inverse per line, `H+ = (H^H H + (r s_max)^2 I)^-1 H^H`, computed once
//! per identification from faer's SVD as `V diag(s / (s^2 + (r s_max)^2)) U^H`. Inactive lines
//! get `H+ = 0`, so the correction never touches them.

use crate::cmat;
use crate::frf::FrfMatrix;
use faer::{c64, Mat};
use num_complex::Complex64;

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
}
