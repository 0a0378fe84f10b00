//! Noise awareness: how much of the target no drive can (or should) reproduce.
//!
//! With more outputs than inputs, the part of the target outside the range of `H` on a line,
//! `(I - H H+) T`, cannot be produced by any drive: for a linear rig it is measurement noise.
//! The noise is assumed white with the same SNR on every channel (noise energy `rho E_c`, `E_c`
//! the channel's energy over the cycle); the median over the identified lines of the
//! out-of-range power divided by its expected share `sum_c (I - H H+)_cc E_c` estimates `rho`
//! (the median, bias-corrected, so that the nonlinear distortion of a few strong lines does not
//! count as noise; the target's ends are tapered for this estimate so the jump between a
//! transient cycle's end and start does not leak over every line). The target the correction
//! aims at is then the producible part `H H+ T` on the lines where it stands [`LINE_SNR`] times
//! above its noise share `N = sum_c (H H+)_cc rho E_c`, summed over the identified lines within
//! [`SMOOTH_LINES`] of the line (so an isolated strong noise line does not pass), weighted by
//! `w = 1 - N / S` over the same neighbours (the Wiener weight, smoothed), and nothing on the
//! others: lines at the noise floor get no correction. For a transient cycle the `auto` law fits
//! the producible part of the weighted target ([`NoiseModel::filtered`]) by linear convolution
//! instead of taking the per-line projection, which would drop the start from rest.
//! The floor, `100 sqrt(rho)` percent on every channel, is reported. With as many outputs as
//! inputs nothing is out of range and the estimate is zero: noise awareness needs more outputs
//! than inputs.

use crate::frf::FrfMatrix;
use crate::inverse::InverseFrf;
use crate::spectrum::{CycleFft, FftPlanner};
use num_complex::Complex64;

const ZERO: Complex64 = Complex64::new(0.0, 0.0);

/// How far above its noise share a line's producible target power, summed over its neighbours,
/// must stand to be corrected. Over the 21 lines of the neighbourhood (one input: the producible
/// noise power of a line is exponential, their sum Gamma(21)), pure noise passes with probability
/// about 3e-7, a neighbourhood whose clean power is 0.45 of the noise's (the thesis' 12 dB rows
/// above 20 Hz) about 2e-3, and one whose clean power is twice the noise's 3 times in 4.
pub const LINE_SNR: f64 = 2.5;

/// How many lines on either side of a line its noise test also looks at.
pub const SMOOTH_LINES: usize = 10;

/// The noise estimate and the denoised target (see the module documentation).
pub struct NoiseModel {
    frf: FrfMatrix,
    inverse: InverseFrf,
    denoised: Vec<f64>,
    filtered: Vec<f64>,
    floor_pct: Vec<f64>,
    nu: Vec<f64>,
    fft: CycleFft,
}

impl NoiseModel {
    /// The model around the identified `frf`, its pseudo-inverse regularised by `r`.
    pub fn new(frf: &FrfMatrix, r: f64, planner: &mut FftPlanner) -> NoiseModel {
        NoiseModel {
            frf: frf.clone(),
            inverse: InverseFrf::new(frf, r),
            denoised: Vec::new(),
            filtered: Vec::new(),
            floor_pct: vec![0.0; frf.n_out],
            nu: vec![0.0; frf.n_out],
            fft: CycleFft::planned(frf.n, planner),
        }
    }

    /// Estimates the noise from `target` (outputs interleaved) and forms the denoised target.
    #[allow(clippy::needless_range_loop)]
    pub fn estimate(&mut self, target: &[f64]) {
        let (n, n_in, n_out) = (self.frf.n, self.frf.n_in, self.frf.n_out);
        let fft = &mut self.fft;
        let lines = fft.lines();
        let mut t = vec![vec![ZERO; lines]; n_out];
        for (c, spec) in t.iter_mut().enumerate() {
            fft.forward_channel(target, n_out, c, spec);
        }
        // The noise is estimated on the target with its ends tapered (5 % raised-cosine ends): a
        // transient cycle's end does not join its start, and that jump leaks over every line,
        // where it would read as noise.
        let taper = (n / 20).max(1);
        let window: Vec<f64> = (0..n)
            .map(|i| {
                let d = i.min(n - 1 - i);
                if d >= taper {
                    1.0
                } else {
                    0.5 - 0.5 * (std::f64::consts::PI * (d as f64 + 0.5) / taper as f64).cos()
                }
            })
            .collect();
        let w2 = window.iter().map(|w| w * w).sum::<f64>() / n as f64;
        let tapered: Vec<f64> = target.iter().enumerate().map(|(i, x)| x * window[i / n_out]).collect();
        let mut tw = vec![vec![ZERO; lines]; n_out];
        for (c, spec) in tw.iter_mut().enumerate() {
            fft.forward_channel(&tapered, n_out, c, spec);
        }
        // Per line: P = H H+ (n_out x n_out), producible part P T, residual T - P T.
        let mut proj = vec![vec![ZERO; lines]; n_out];
        let mut pdiag = vec![vec![0.0; lines]; n_out];
        // Channel energies: the noise is assumed to have the same SNR on every channel (white,
        // sigma_c proportional to the channel's RMS), so one ratio rho describes it.
        let energy: Vec<f64> = (0..n_out).map(|c| target.iter().skip(c).step_by(n_out).map(|x| x * x).sum()).collect();
        let mut samples: Vec<f64> = Vec::new();
        for k in 1..lines {
            if !self.frf.active[k] {
                continue;
            }
            let h = self.frf.at(k);
            let hp = self.inverse.at(k);
            let mut resid = 0.0;
            let mut share = 0.0;
            for a in 0..n_out {
                let (mut s, mut sw) = (ZERO, ZERO);
                for b in 0..n_out {
                    let mut p = ZERO;
                    for j in 0..n_in {
                        p += h[a * n_in + j] * hp[j * n_out + b];
                    }
                    if a == b {
                        pdiag[a][k] = p.re.clamp(0.0, 1.0);
                    }
                    s += p * t[b][k];
                    sw += p * tw[b][k];
                }
                proj[a][k] = s;
                resid += (tw[a][k] - sw).norm_sqr() / w2;
            }
            for a in 0..n_out {
                share += (1.0 - pdiag[a][k]) * energy[a];
            }
            if share > 1e-9 * energy.iter().sum::<f64>() {
                samples.push(resid / share);
            }
        }
        let rho = if samples.is_empty() {
            0.0
        } else {
            samples.sort_by(f64::total_cmp);
            // The residual of a line is Gamma(d)-distributed (d = n_out - n_in complex
            // dimensions): its median is about d (1 - 1/(9d))^3 times its mean.
            let d = (n_out - n_in.min(n_out)).max(1) as f64;
            samples[samples.len() / 2] / (1.0 - 1.0 / (9.0 * d)).powi(3)
        };
        for c in 0..n_out {
            self.nu[c] = rho * energy[c];
        }
        let mut out = t.clone();
        let signal: Vec<f64> = (0..lines).map(|k| (0..n_out).map(|c| proj[c][k].norm_sqr()).sum()).collect();
        let noise: Vec<f64> = (0..lines).map(|k| (0..n_out).map(|c| pdiag[c][k] * self.nu[c]).sum()).collect();
        for k in 0..lines {
            if !self.frf.active[k] {
                continue;
            }
            // Only lines where the target stands clearly above the noise share are corrected,
            // judged on the identified lines within SMOOTH_LINES of it: a target's spectrum is
            // smooth at that scale and noise is not, so a pure-noise line that happens to be
            // strong does not pass (a single line would with probability e^-LINE_SNR, many a
            // cycle, and each one passed drives the rig with amplified noise where `H` is
            // small).
            let near = k.saturating_sub(SMOOTH_LINES)..(k + SMOOTH_LINES + 1).min(lines);
            let (mut s_near, mut n_near) = (0.0, 0.0);
            for m in near.filter(|m| self.frf.active[*m]) {
                s_near += signal[m];
                n_near += noise[m];
            }
            // The weight is the smoothed one, `1 - N/S` over the same neighbours: a single
            // line's power is one exponential draw, so its own ratio would pass a random
            // fraction of the noise on lines near the floor (on a linear quarter car at 30 dB
            // that left the wheel channel's aimed target further from the clean one than the
            // noisy target itself).
            let w = if s_near > LINE_SNR * n_near { 1.0 - n_near / s_near } else { 0.0 };
            for c in 0..n_out {
                out[c][k] = proj[c][k] * w;
                t[c][k] *= w;
            }
        }
        for k in (0..lines).filter(|k| !self.frf.active[*k]) {
            for spec in t.iter_mut() {
                spec[k] = ZERO;
            }
        }
        self.denoised = vec![0.0; n * n_out];
        for (c, spec) in out.iter().enumerate() {
            fft.inverse_channel(spec, &mut self.denoised, n_out, c, false);
        }
        self.filtered = vec![0.0; n * n_out];
        for (c, spec) in t.iter().enumerate() {
            fft.inverse_channel(spec, &mut self.filtered, n_out, c, false);
        }
        // E|N_k|^2 = n sigma^2 per line, so the noise energy of a channel over the cycle is nu.
        for c in 0..n_out {
            let t2: f64 = target.iter().skip(c).step_by(n_out).map(|x| x * x).sum();
            self.floor_pct[c] = 100.0 * (self.nu[c] / t2).sqrt();
        }
    }

    /// The denoised target (after [`NoiseModel::estimate`]).
    pub fn denoised(&self) -> &[f64] {
        &self.denoised
    }

    /// The target with every line weighted as in the denoised target (`w`, zero on the lines at
    /// the floor and outside the band) but not projected onto the range of `H` (after
    /// [`NoiseModel::estimate`]): a transient cycle's producible part is found from it by the
    /// linear-convolution fit, since a per-line projection would also drop the start from rest.
    pub fn filtered(&self) -> &[f64] {
        &self.filtered
    }

    /// The estimated noise RMS over the target's RMS per channel, percent: the noise floor.
    pub fn floor_pct(&self) -> &[f64] {
        &self.floor_pct
    }

    /// The estimated noise power per line and channel.
    pub fn noise_power(&self) -> &[f64] {
        &self.nu
    }

    /// True when the floor reaches half the tolerance on some channel: only then is noise
    /// worth acting on (a noise-free target aims at itself).
    pub fn matters(&self, tolerance_pct: f64) -> bool {
        self.floor_pct.iter().any(|f| *f >= 0.5 * tolerance_pct)
    }
}
