//! The zero-padded, linear-convolution correction for transient cycles.
//!
//! A transient cycle starts from rest, so within the cycle the rig acts as a *linear* (not
//! circular) convolution of the drive with the impulse response `h`: response sample `t` depends
//! on drive samples `0..=t` only. The whole-cycle FFT inverse of the fixed-FRF law assumes the
//! circular one, and the difference sits at the cycle's ends: the last drive samples barely move
//! the last response samples (for RK4 with a linearly interpolated force the lower-triangular
//! Toeplitz operator has a non-minimum-phase symbol, so its smallest singular value is
//! exponentially small and its singular vector lives in the last few samples). A circular step
//! keeps pushing there and the drive piles up into a spike.
//!
//! This solver computes the step `x` (one cycle, inputs interleaved) as the regularised
//! least-squares solution of
//!
//! ```text
//! min_x || e - L x ||^2 + x^T C x
//! ```
//!
//! `L` the linear convolution with `h` truncated to the cycle (evaluated with FFTs on a cycle
//! zero-padded to `2n`), `C` the per-line Tikhonov penalty `(r ||H_k||_F)^2` (a drive-energy
//! penalty relative to each line's gain, as the fixed-FRF law's). It is solved by preconditioned
//! conjugate gradients, the preconditioner being the per-line inverse `(H^H H + c_k)^-1` on the
//! padded lines (the circular law's inverse), so a step whose error stays away from the cycle
//! ends is found in one or two iterations and the ends take a few more. A fixed iteration cap and
//! tolerance keep it deterministic. `h` comes from the identified FRF only.

use crate::cmat;
use crate::frf::FrfMatrix;
use crate::spectrum::{CycleFft, FftPlanner};
use crate::MAX_CHANNELS;
use num_complex::Complex64;

const ZERO: Complex64 = Complex64::new(0.0, 0.0);

/// Drive samples at the end of the cycle whose step is penalised with the largest line gain:
/// their leverage on the measured response is of the order of the smallest, so a step there
/// would fit whatever error the last response samples carry.
pub const END_SAMPLES: usize = 1;

/// Most conjugate-gradient iterations per step.
pub const MAX_CG_ITERATIONS: usize = 80;
/// Relative residual at which the conjugate gradients stop.
pub const CG_TOLERANCE: f64 = 1e-9;

/// The linear-convolution least-squares step (see the module documentation).
pub struct LinearConvolution {
    n: usize,
    n_in: usize,
    n_out: usize,
    fft: CycleFft,
    /// `H` on the `n + 1` lines of the padded cycle, `(k * n_out + i) * n_in + j`.
    h: Vec<Complex64>,
    /// Penalty per padded line.
    c: Vec<f64>,
    /// `(H^H H + c)^-1` per padded line (n_in x n_in), zero outside the identified band.
    precond: Vec<Complex64>,
    // scratch
    big: Vec<f64>,
    spec_in: Vec<Vec<Complex64>>,
    spec_out: Vec<Vec<Complex64>>,
    out_time: Vec<f64>,
    x: Vec<f64>,
    r: Vec<f64>,
    z: Vec<f64>,
    p: Vec<f64>,
    ap: Vec<f64>,
    /// Drive samples at the cycle's end whose step is held (penalised).
    end_samples: usize,
    /// The penalty weight of those samples.
    end_weight: f64,
    /// Conjugate-gradient iterations of the last step (diagnostics).
    pub last_iterations: usize,
}

impl LinearConvolution {
    /// The solver for the identified `frf` (its lines give `h` by inverse FFT) with relative
    /// regularisation `r`. Allocates all buffers once.
    pub fn new(frf: &FrfMatrix, r: f64, planner: &mut FftPlanner) -> LinearConvolution {
        let (n, n_in, n_out) = (frf.n, frf.n_in, frf.n_out);
        let big_n = 2 * n;
        let mut small = CycleFft::planned(n, planner);
        let mut fft = CycleFft::planned(big_n, planner);
        let lines_big = fft.lines();
        let mut h = vec![ZERO; lines_big * n_out * n_in];
        // Impulse response of every pair; its last eighth is read as negative time (the
        // band-limited FRF rings a little before t = 0) and moved to the end of the padded cycle.
        let mut hn = vec![0.0; n];
        let mut padded = vec![0.0; big_n];
        let mut spec = vec![ZERO; lines_big];
        let mut line = vec![ZERO; frf.lines()];
        let neg = n / 8;
        for i in 0..n_out {
            for j in 0..n_in {
                for (k, l) in line.iter_mut().enumerate() {
                    *l = if frf.active[k] { frf.at(k)[i * n_in + j] } else { ZERO };
                }
                small.inverse_channel(&line, &mut hn, 1, 0, false);
                padded.iter_mut().for_each(|x| *x = 0.0);
                padded[..n - neg].copy_from_slice(&hn[..n - neg]);
                padded[big_n - neg..].copy_from_slice(&hn[n - neg..]);
                fft.forward_channel(&padded, 1, 0, &mut spec);
                for (k, s) in spec.iter().enumerate() {
                    h[(k * n_out + i) * n_in + j] = *s;
                }
            }
        }
        // A padded line k sits between the identified lines k/2 and (k+1)/2; it is inside the
        // band when both are active.
        let active = |k: usize| {
            let (a, b) = (k / 2, k.div_ceil(2));
            frf.active.get(a).copied().unwrap_or(false) && frf.active.get(b).copied().unwrap_or(false)
        };
        let mut c = vec![0.0; lines_big];
        let mut precond = vec![ZERO; lines_big * n_in * n_in];
        let mut a = vec![ZERO; n_in * n_in];
        let mut work = vec![ZERO; n_in * n_in];
        for k in 0..lines_big {
            let hk = &h[k * n_out * n_in..(k + 1) * n_out * n_in];
            let fro2: f64 = hk.iter().map(|x| x.norm_sqr()).sum();
            c[k] = r * r * fro2;
            if !active(k) || fro2 == 0.0 || !fro2.is_finite() {
                continue;
            }
            for p in 0..n_in {
                for q in 0..n_in {
                    let mut s = ZERO;
                    for i in 0..n_out {
                        s += hk[i * n_in + p].conj() * hk[i * n_in + q];
                    }
                    a[p * n_in + q] = s;
                }
                a[p * n_in + p] += Complex64::new(c[k].max(1e-300), 0.0);
            }
            if cmat::invert(&mut a, n_in, &mut work) {
                precond[k * n_in * n_in..(k + 1) * n_in * n_in].copy_from_slice(&a);
            }
        }
        let s_max2 = (0..lines_big)
            .map(|k| h[k * n_out * n_in..(k + 1) * n_out * n_in].iter().map(|x| x.norm_sqr()).sum::<f64>())
            .fold(0.0, f64::max);
        LinearConvolution {
            end_samples: END_SAMPLES.min(n),
            end_weight: s_max2,
            n,
            n_in,
            n_out,
            fft,
            h,
            c,
            precond,
            big: vec![0.0; big_n],
            spec_in: vec![vec![ZERO; lines_big]; n_in],
            spec_out: vec![vec![ZERO; lines_big]; n_out],
            out_time: vec![0.0; big_n * n_out],
            x: vec![0.0; n * n_in],
            r: vec![0.0; n * n_in],
            z: vec![0.0; n * n_in],
            p: vec![0.0; n * n_in],
            ap: vec![0.0; n * n_in],
            last_iterations: 0,
        }
    }

    fn forward_inputs(&mut self, x: &[f64]) {
        let (n, n_in) = (self.n, self.n_in);
        for j in 0..n_in {
            self.big.iter_mut().for_each(|v| *v = 0.0);
            for t in 0..n {
                self.big[t] = x[t * n_in + j];
            }
            self.fft.forward_channel(&self.big, 1, 0, &mut self.spec_in[j]);
        }
    }

    fn inverse_inputs(&mut self, out: &mut [f64]) {
        let (n, n_in) = (self.n, self.n_in);
        for j in 0..n_in {
            self.fft.inverse_channel(&self.spec_in[j], &mut self.big, 1, 0, false);
            for t in 0..n {
                out[t * n_in + j] = self.big[t];
            }
        }
    }

    /// `L^T` of an error cycle `e` (outputs interleaved) into `out` (inputs interleaved).
    fn adjoint(&mut self, e: &[f64], out: &mut [f64]) {
        let (n, n_in, n_out) = (self.n, self.n_in, self.n_out);
        for i in 0..n_out {
            self.big.iter_mut().for_each(|v| *v = 0.0);
            for t in 0..n {
                self.big[t] = e[t * n_out + i];
            }
            self.fft.forward_channel(&self.big, 1, 0, &mut self.spec_out[i]);
        }
        for k in 0..self.c.len() {
            let hk = &self.h[k * n_out * n_in..(k + 1) * n_out * n_in];
            for j in 0..n_in {
                let mut s = ZERO;
                for i in 0..n_out {
                    s += hk[i * n_in + j].conj() * self.spec_out[i][k];
                }
                self.spec_in[j][k] = s;
            }
        }
        self.inverse_inputs(out);
    }

    /// `H X` on the padded lines of the drive cycle `x` (inputs interleaved) into `spec_out`.
    fn forward_response(&mut self, x: &[f64]) {
        let (n_in, n_out) = (self.n_in, self.n_out);
        self.forward_inputs(x);
        for k in 0..self.c.len() {
            let hk = &self.h[k * n_out * n_in..(k + 1) * n_out * n_in];
            for i in 0..n_out {
                let mut s = ZERO;
                for j in 0..n_in {
                    s += hk[i * n_in + j] * self.spec_in[j][k];
                }
                self.spec_out[i][k] = s;
            }
        }
    }

    /// `L x`: the response of the drive cycle `x` (inputs interleaved) played from rest, as the
    /// identified FRF predicts it, into `out` (outputs interleaved, one cycle).
    pub fn response(&mut self, x: &[f64], out: &mut [f64]) {
        let (n, n_out) = (self.n, self.n_out);
        self.forward_response(x);
        for i in 0..n_out {
            self.fft.inverse_channel(&self.spec_out[i], &mut self.big, 1, 0, false);
            for t in 0..n {
                out[t * n_out + i] = self.big[t];
            }
        }
    }

    /// `(L^T L + C) x` into `out`.
    fn normal(&mut self, x: &[f64], out: &mut [f64]) {
        let (n, n_in, n_out) = (self.n, self.n_in, self.n_out);
        let big_n = 2 * n;
        self.forward_response(x);
        // Truncate the response to the cycle: the rig is only measured there.
        for i in 0..n_out {
            self.fft.inverse_channel(&self.spec_out[i], &mut self.out_time[i * big_n..(i + 1) * big_n], 1, 0, false);
            self.out_time[i * big_n + n..(i + 1) * big_n].iter_mut().for_each(|v| *v = 0.0);
        }
        for i in 0..n_out {
            self.fft.forward_channel(&self.out_time[i * big_n..(i + 1) * big_n], 1, 0, &mut self.spec_out[i]);
        }
        for k in 0..self.c.len() {
            let hk = &self.h[k * n_out * n_in..(k + 1) * n_out * n_in];
            for j in 0..n_in {
                let mut s = self.spec_in[j][k] * self.c[k];
                for i in 0..n_out {
                    s += hk[i * n_in + j].conj() * self.spec_out[i][k];
                }
                self.spec_in[j][k] = s;
            }
        }
        self.inverse_inputs(out);
        let m = self.end_samples * n_in;
        let len = out.len();
        for (o, v) in out[len - m..].iter_mut().zip(&x[len - m..]) {
            *o += self.end_weight * v;
        }
    }

    /// The preconditioner `(H^H H + c)^-1` per padded line, restricted to the cycle.
    #[allow(clippy::needless_range_loop)]
    fn precondition(&mut self, x: &[f64], out: &mut [f64]) {
        let n_in = self.n_in;
        self.forward_inputs(x);
        let mut v = [ZERO; MAX_CHANNELS];
        let mut w = [ZERO; MAX_CHANNELS];
        for k in 0..self.c.len() {
            for j in 0..n_in {
                v[j] = self.spec_in[j][k];
            }
            cmat::mat_vec(
                &self.precond[k * n_in * n_in..(k + 1) * n_in * n_in],
                n_in,
                n_in,
                &v[..n_in],
                &mut w[..n_in],
            );
            for j in 0..n_in {
                self.spec_in[j][k] = w[j];
            }
        }
        self.inverse_inputs(out);
    }

    /// The step for the error cycle `e` (outputs interleaved) into `step` (inputs interleaved).
    pub fn solve(&mut self, e: &[f64], step: &mut [f64]) {
        let mut x = std::mem::take(&mut self.x);
        let mut r = std::mem::take(&mut self.r);
        let mut z = std::mem::take(&mut self.z);
        let mut p = std::mem::take(&mut self.p);
        let mut ap = std::mem::take(&mut self.ap);
        x.iter_mut().for_each(|v| *v = 0.0);
        self.adjoint(e, &mut r);
        let b_norm = dot(&r, &r).sqrt();
        self.last_iterations = 0;
        if b_norm > 0.0 && b_norm.is_finite() {
            self.precondition(&r, &mut z);
            p.copy_from_slice(&z);
            let mut rz = dot(&r, &z);
            for it in 0..MAX_CG_ITERATIONS {
                self.normal(&p, &mut ap);
                let pap = dot(&p, &ap);
                if pap.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater)
                    || rz.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater)
                {
                    break;
                }
                let alpha = rz / pap;
                for ((xv, pv), (rv, av)) in x.iter_mut().zip(&p).zip(r.iter_mut().zip(&ap)) {
                    *xv += alpha * pv;
                    *rv -= alpha * av;
                }
                self.last_iterations = it + 1;
                if dot(&r, &r).sqrt() <= CG_TOLERANCE * b_norm {
                    break;
                }
                self.precondition(&r, &mut z);
                let rz_new = dot(&r, &z);
                let beta = rz_new / rz;
                rz = rz_new;
                for (pv, zv) in p.iter_mut().zip(&z) {
                    *pv = zv + beta * *pv;
                }
            }
        }
        step.copy_from_slice(&x);
        self.x = x;
        self.r = r;
        self.z = z;
        self.p = p;
        self.ap = ap;
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}
