//! rigloop's own laws beyond the thesis' fixed-FRF loop:
//!
//! - `padded`: the fixed FRF, but for transient cycles the step is the zero-padded
//!   linear-convolution least-squares correction of [`LinearConvolution`] (no end-of-cycle
//!   drive pile-up); periodic cycles keep the circular inverse, which is exact for them.
//! - `auto` (the product default): `padded`, plus noise awareness (the correction aims at a
//!   denoised target, see [`NoiseModel`]) and a global line search with back-off on the error.
//!
//! Inputs: the identified FRF, the declared cycle kind (transient or periodic), the regularisation
//! and the tolerance from `[iteration]`, then per cycle the target, the played drive and its
//! measured response. Nothing else of the rig reaches these laws.

use super::linconv::LinearConvolution;
use super::noise::NoiseModel;
use super::{CorrectionLaw, FixedFrfLaw, LawStateError, PlayedCycle, StateReader, StateWriter};
use crate::frf::FrfMatrix;
use crate::spectrum::CycleFft;
use num_complex::Complex64;
use rigloop_scenario::scenario::{CycleKind, LawKind};

/// Smallest line-search step before the law stops backing off.
const MIN_ALPHA: f64 = 1.0 / 64.0;

enum Corrector {
    Circular(FixedFrfLaw),
    Linear(LinearConvolution),
}

/// The `padded` and `auto` laws (see the module documentation).
pub struct AutoLaw {
    kind: LawKind,
    corrector: Corrector,
    n_out: usize,
    tolerance_pct: f64,
    noise: Option<NoiseModel>,
    /// The target the correction aims at (the denoised target when noise awareness is on).
    reference: Vec<f64>,
    error: Vec<f64>,
    dir: Vec<f64>,
    // line-search state (auto only): carried across cycles, see save_state
    best_err: f64,
    best_drive: Vec<f64>,
    best_dir: Vec<f64>,
    alpha: f64,
    // secant step scale (auto only): how far the last fresh step moved the response against
    // what the FRF predicted, carried across cycles, see save_state
    scales: [f64; BANDS],
    band_of_line: Vec<usize>,
    fft: CycleFft,
    spec_a: Vec<Complex64>,
    spec_b: Vec<Complex64>,
    tmp: Vec<f64>,
    n_in: usize,
    /// The error and response of the cycle a fresh step was taken from, and that step's
    /// direction and drive (empty until the first fresh step after a measured cycle).
    last_error: Vec<f64>,
    last_response: Vec<f64>,
    last_dir: Vec<f64>,
    last_drive: Vec<f64>,
    have_last: bool,
}

/// Upper edges (Hz) of the secant scale's frequency bands; the last band runs to Nyquist.
const BAND_EDGES: [f64; BANDS - 1] = [1.0, 2.0, 4.0, 8.0, 16.0];
/// Number of secant bands.
const BANDS: usize = 6;

/// Bounds of the secant step scale.
const MIN_SCALE: f64 = 1.0;
const MAX_SCALE: f64 = 2.0;

impl AutoLaw {
    /// The law `kind` (`padded` or `auto`) around the identified `frf`, for cycles of the
    /// declared kind `cycle`, with relative regularisation `r`; `tolerance_pct` decides whether
    /// the estimated noise floor matters (auto only).
    pub fn new(kind: LawKind, frf: &FrfMatrix, cycle: CycleKind, r: f64, tolerance_pct: f64) -> AutoLaw {
        let corrector = match cycle {
            CycleKind::Transient => Corrector::Linear(LinearConvolution::new(frf, r)),
            CycleKind::Periodic => Corrector::Circular(FixedFrfLaw::new(frf, r)),
        };
        let (n, n_in, n_out) = (frf.n, frf.n_in, frf.n_out);
        let noise = (kind == LawKind::Auto).then(|| NoiseModel::new(frf, r));
        AutoLaw {
            kind,
            corrector,
            n_out,
            tolerance_pct,
            noise,
            reference: Vec::new(),
            error: vec![0.0; n * n_out],
            dir: vec![0.0; n * n_in],
            best_err: f64::INFINITY,
            best_drive: vec![0.0; n * n_in],
            best_dir: vec![0.0; n * n_in],
            alpha: 1.0,
            scales: [1.0; BANDS],
            band_of_line: (0..n / 2 + 1)
                .map(|k| {
                    let f = k as f64 / (n as f64 * frf.dt);
                    BAND_EDGES.iter().position(|e| f < *e).unwrap_or(BANDS - 1)
                })
                .collect(),
            fft: CycleFft::new(n),
            spec_a: vec![Complex64::new(0.0, 0.0); n / 2 + 1],
            spec_b: vec![Complex64::new(0.0, 0.0); n / 2 + 1],
            tmp: vec![0.0; n],
            n_in,
            last_error: vec![0.0; n * n_out],
            last_response: vec![0.0; n * n_out],
            last_dir: vec![0.0; n * n_in],
            last_drive: vec![0.0; n * n_in],
            have_last: false,
        }
    }

    /// The secant estimate of the step scale per frequency band: the fraction of the predicted
    /// response change (`last_error`, which the last fresh step aimed to remove) that the played
    /// cycle `y` achieved in that band, per unit of the drive change actually played along
    /// `last_dir` there. A band where the rig moves less than the FRF says (a hardening spring at
    /// the operating level) gets a longer step, bounded to [1, 2]; a band without a clear
    /// estimate keeps 1.
    fn secant_scales(&mut self, drive: &[f64], y: &[f64]) {
        let (n_in, n_out) = (self.n_in, self.n_out);
        let mut num = [0.0; BANDS];
        let mut den = [0.0; BANDS];
        let mut sd = [0.0; BANDS];
        let mut ss = [0.0; BANDS];
        for c in 0..n_out {
            let t2: f64 = self.reference.iter().skip(c).step_by(n_out).map(|t| t * t).sum();
            if t2 <= 0.0 {
                continue;
            }
            for ((d, yn), yo) in self
                .tmp
                .iter_mut()
                .zip(y.iter().skip(c).step_by(n_out))
                .zip(self.last_response.iter().skip(c).step_by(n_out))
            {
                *d = yn - yo;
            }
            self.fft.forward_channel(&self.tmp, 1, 0, &mut self.spec_a);
            self.fft.forward_channel(&self.last_error, n_out, c, &mut self.spec_b);
            for (k, (dy, e)) in self.spec_a.iter().zip(&self.spec_b).enumerate() {
                let band = self.band_of_line[k];
                num[band] += (e.conj() * dy).re / t2;
                den[band] += e.norm_sqr() / t2;
            }
        }
        for j in 0..n_in {
            for ((d, dn), dold) in self
                .tmp
                .iter_mut()
                .zip(drive.iter().skip(j).step_by(n_in))
                .zip(self.last_drive.iter().skip(j).step_by(n_in))
            {
                *d = dn - dold;
            }
            self.fft.forward_channel(&self.tmp, 1, 0, &mut self.spec_a);
            self.fft.forward_channel(&self.last_dir, n_in, j, &mut self.spec_b);
            for (k, (dd, sv)) in self.spec_a.iter().zip(&self.spec_b).enumerate() {
                let band = self.band_of_line[k];
                sd[band] += (sv.conj() * dd).re;
                ss[band] += sv.norm_sqr();
            }
        }
        for b in 0..BANDS {
            let played = sd[b] / ss[b];
            let rho = num[b] / (den[b] * played);
            self.scales[b] = if rho.is_finite() && rho > 0.0 && played > 0.0 {
                (1.0 / rho).clamp(MIN_SCALE, MAX_SCALE)
            } else {
                1.0
            };
        }
    }

    /// `self.dir` with every band scaled by its secant scale, times `f`, into `step`.
    fn scaled_step(&mut self, f: f64, step: &mut [f64]) {
        let n_in = self.n_in;
        if self.scales.iter().all(|s| *s == 1.0) {
            for (s, d) in step.iter_mut().zip(&self.dir) {
                *s = f * d;
            }
            return;
        }
        for j in 0..n_in {
            self.fft.forward_channel(&self.dir, n_in, j, &mut self.spec_a);
            for (k, v) in self.spec_a.iter_mut().enumerate() {
                *v *= f * self.scales[self.band_of_line[k]];
            }
            self.fft.inverse_channel(&self.spec_a, step, n_in, j, false);
        }
    }

    fn direction(&mut self, drive: &[f64]) {
        match &mut self.corrector {
            Corrector::Linear(l) => l.solve(&self.error, &mut self.dir),
            Corrector::Circular(c) => {
                // The fixed-FRF step of `error` (a target with a zero response).
                let cycle = PlayedCycle { iteration: 0, target: &self.error, drive, response: None };
                c.step(&cycle, &mut self.dir);
            }
        }
    }

    /// Mean squared relative error per channel of `response` against the reference.
    fn score(&self, response: &[f64]) -> f64 {
        let n_out = self.n_out;
        let mut total = 0.0;
        for c in 0..n_out {
            let (mut e2, mut t2) = (0.0, 0.0);
            for (t, y) in self.reference.iter().skip(c).step_by(n_out).zip(response.iter().skip(c).step_by(n_out)) {
                e2 += (t - y) * (t - y);
                t2 += t * t;
            }
            total += if t2 > 0.0 { e2 / t2 } else { 0.0 };
        }
        total / n_out as f64
    }
}

impl CorrectionLaw for AutoLaw {
    fn kind(&self) -> LawKind {
        self.kind
    }

    fn prepare(&mut self, target: &[f64]) {
        self.reference = target.to_vec();
        if let Some(noise) = &mut self.noise {
            noise.estimate(target);
            if noise.matters(self.tolerance_pct) {
                self.reference.copy_from_slice(noise.denoised());
            }
        }
    }

    fn step(&mut self, cycle: &PlayedCycle<'_>, step: &mut [f64]) {
        if self.reference.is_empty() {
            self.prepare(cycle.target);
        }
        match cycle.response {
            None => {
                self.error.copy_from_slice(&self.reference);
                self.direction(cycle.drive);
                step.copy_from_slice(&self.dir);
                self.best_err = f64::INFINITY;
                self.best_drive.copy_from_slice(cycle.drive);
                self.best_dir.copy_from_slice(&self.dir);
                self.alpha = 1.0;
                self.scales = [1.0; BANDS];
                self.have_last = false;
            }
            Some(y) => {
                for ((e, t), y) in self.error.iter_mut().zip(&self.reference).zip(y) {
                    *e = t - y;
                }
                let err = self.score(y);
                let search = self.kind == LawKind::Auto;
                if !search || err < self.best_err || self.alpha <= MIN_ALPHA {
                    // A better drive (or no line search): a fresh step from it.
                    let improved = err < self.best_err;
                    if improved {
                        self.best_err = err;
                        self.best_drive.copy_from_slice(cycle.drive);
                    }
                    if search && self.have_last && improved {
                        self.secant_scales(cycle.drive, y);
                    } else {
                        self.scales = [1.0; BANDS];
                    }
                    self.direction(cycle.drive);
                    self.best_dir.copy_from_slice(&self.dir);
                    self.alpha = (2.0 * self.alpha).min(1.0);
                    self.scaled_step(self.alpha, step);
                    if search {
                        self.last_error.copy_from_slice(&self.error);
                        self.last_response.copy_from_slice(y);
                        self.last_dir.copy_from_slice(&self.dir);
                        self.last_drive.copy_from_slice(cycle.drive);
                        self.have_last = true;
                    }
                } else {
                    self.have_last = false;
                    // Worse than the best drive: back off along the best drive's direction.
                    self.alpha *= 0.5;
                    for (((s, b), d), x) in step.iter_mut().zip(&self.best_drive).zip(&self.best_dir).zip(cycle.drive) {
                        *s = b + self.alpha * d - x;
                    }
                }
            }
        }
    }

    fn noise_floor_pct(&self) -> Option<&[f64]> {
        let noise = self.noise.as_ref()?;
        noise.matters(self.tolerance_pct).then(|| noise.floor_pct())
    }

    fn reference(&self) -> Option<&[f64]> {
        let noise = self.noise.as_ref()?;
        noise.matters(self.tolerance_pct).then_some(self.reference.as_slice())
    }

    fn save_state(&self) -> Vec<u8> {
        let mut w = StateWriter::default();
        w.f64(self.best_err);
        w.f64(self.alpha);
        w.slice(&self.best_drive);
        w.slice(&self.best_dir);
        self.scales.iter().for_each(|x| w.f64(*x));
        w.f64(if self.have_last { 1.0 } else { 0.0 });
        w.slice(&self.last_error);
        w.slice(&self.last_response);
        w.slice(&self.last_dir);
        w.slice(&self.last_drive);
        w.into_bytes()
    }

    fn restore_state(&mut self, bytes: &[u8]) -> Result<(), LawStateError> {
        let bad = |reason: &str| LawStateError { len: bytes.len(), reason: reason.to_string() };
        let mut r = StateReader::new(bytes);
        let (Some(best_err), Some(alpha)) = (r.f64(), r.f64()) else {
            return Err(bad("too short for the auto law's best error and step fraction"));
        };
        if !(r.slice(&mut self.best_drive) && r.slice(&mut self.best_dir)) {
            return Err(bad("the best drive or direction does not match this cycle's length"));
        }
        let mut scales = [1.0; BANDS];
        for x in scales.iter_mut() {
            *x = r.f64().ok_or_else(|| bad("too short for the auto law's secant scales"))?;
        }
        let Some(have_last) = r.f64() else {
            return Err(bad("too short for the auto law's secant state"));
        };
        if !(r.slice(&mut self.last_error)
            && r.slice(&mut self.last_response)
            && r.slice(&mut self.last_dir)
            && r.slice(&mut self.last_drive))
        {
            return Err(bad("the secant state does not match this cycle's length"));
        }
        self.best_err = best_err;
        self.alpha = alpha;
        self.scales = scales;
        self.have_last = have_last != 0.0;
        Ok(())
    }
}
