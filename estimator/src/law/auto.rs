//! rigloop's own laws beyond the thesis' fixed-FRF loop:
//!
//! - `padded`: the fixed FRF, but for transient cycles the step is the zero-padded
//!   linear-convolution least-squares correction of [`LinearConvolution`] (no end-of-cycle
//!   drive pile-up); periodic cycles keep the circular inverse, which is exact for them.
//! - `auto` (the product default): `padded`, plus noise awareness (the correction aims at a
//!   denoised target, see [`NoiseModel`]), a global line search with back-off on the error, and
//!   a multisecant step (type-II Anderson acceleration per frequency band): the drive and
//!   response changes of the last played cycles say how the rig really moves at the operating
//!   level, and the step uses them where the identified FRF (taken at a lower level) is off.
//!
//! Inputs: the identified FRF, the declared cycle kind (transient or periodic), the regularisation
//! and the tolerance from `[iteration]`, then per cycle the target, the played drive and its
//! measured response (the multisecant remembers the last few of those pairs). Nothing else of the rig reaches these laws.

use super::framed_frf::extension;
use super::linconv::LinearConvolution;
use super::noise::NoiseModel;
use super::{CorrectionLaw, FixedFrfLaw, LawStateError, PlayedCycle, StateReader, StateWriter};
use crate::dense::solve_in_place;
use crate::framed::{Extension, FramedInverse};
use crate::frf::FrfMatrix;
use crate::inverse::InverseFrf;
use crate::spectrum::{CycleFft, FftPlanner};
use num_complex::Complex64;
use rigloop_scenario::scenario::{CycleKind, LawKind};

/// Smallest line-search step before the law stops backing off.
const MIN_ALPHA: f64 = 1.0 / 64.0;

enum Corrector {
    Circular(FixedFrfLaw),
    Linear(LinearConvolution),
    /// A cycle longer than the identification period: the inverse frame by frame.
    Framed(FramedInverse, Extension),
}

/// The `padded` and `auto` laws (see the module documentation).
pub struct AutoLaw {
    kind: LawKind,
    corrector: Corrector,
    n_out: usize,
    tolerance_pct: f64,
    noise: Option<NoiseModel>,
    /// The identified FRF and the regularisation, kept by `auto` on transient cycles to fit the
    /// producible part of a noisy target (see `prepare`).
    fit: Option<(FrfMatrix, f64)>,
    /// The target the correction aims at (the denoised target when noise awareness is on).
    reference: Vec<f64>,
    error: Vec<f64>,
    dir: Vec<f64>,
    // line-search state (auto only): carried across cycles, see save_state
    best_err: f64,
    best_drive: Vec<f64>,
    best_dir: Vec<f64>,
    alpha: f64,
    // multisecant state (auto only): the drive and response changes between consecutive played
    // cycles, newest last, carried across cycles, see save_state
    secants: Secants,
    band_of_line: Vec<usize>,
    fft: CycleFft,
    n_in: usize,
    // scratch
    e_spec: Vec<Complex64>,
    dy_spec: Vec<Complex64>,
    comb: Vec<Complex64>,
}

/// The drive/response change pairs of the last played cycles (at most [`MEMORY`]).
#[derive(Clone)]
struct Secants {
    /// The last played drive and its response (valid when `have_prev`).
    prev_drive: Vec<f64>,
    prev_response: Vec<f64>,
    have_prev: bool,
    /// `MEMORY` slots of drive changes (inputs interleaved) and response changes (outputs
    /// interleaved); slot `i < len` holds the `i`-th oldest pair.
    dd: Vec<Vec<f64>>,
    dy: Vec<Vec<f64>>,
    len: usize,
}

impl Secants {
    fn new(n: usize, n_in: usize, n_out: usize) -> Secants {
        Secants {
            prev_drive: vec![0.0; n * n_in],
            prev_response: vec![0.0; n * n_out],
            have_prev: false,
            dd: vec![vec![0.0; n * n_in]; MEMORY],
            dy: vec![vec![0.0; n * n_out]; MEMORY],
            len: 0,
        }
    }

    /// Forgets the remembered pairs but keeps the last played cycle (the next pair starts there).
    fn forget_pairs(&mut self) {
        self.len = 0;
    }

    fn clear(&mut self) {
        self.have_prev = false;
        self.len = 0;
    }

    /// Records the played cycle `(drive, response)`: the pair of changes from the previous
    /// played cycle joins the history (the oldest leaves when it is full).
    fn push(&mut self, drive: &[f64], response: &[f64]) {
        if self.have_prev {
            if self.len == MEMORY {
                self.dd.rotate_left(1);
                self.dy.rotate_left(1);
                self.len -= 1;
            }
            let i = self.len;
            for ((o, a), b) in self.dd[i].iter_mut().zip(drive).zip(&self.prev_drive) {
                *o = a - b;
            }
            for ((o, a), b) in self.dy[i].iter_mut().zip(response).zip(&self.prev_response) {
                *o = a - b;
            }
            self.len += 1;
        }
        self.prev_drive.copy_from_slice(drive);
        self.prev_response.copy_from_slice(response);
        self.have_prev = true;
    }
}

/// A cycle counts as contracting when its score is below this fraction of the best earlier one
/// (the first cycle always does); otherwise the multisecant forgets its pairs.
const CONTRACTING: f64 = 0.9;
/// Played pairs the multisecant step remembers.
const MEMORY: usize = 3;
/// Upper edges (Hz) of the multisecant's frequency bands; the last band runs to Nyquist.
const BAND_EDGES: [f64; BANDS - 1] = [1.0, 2.0, 4.0, 8.0, 16.0];
/// Number of multisecant bands.
const BANDS: usize = 6;
/// Largest coefficient of a remembered pair; a band asking for more keeps the plain step.
const MAX_COEFFICIENT: f64 = 4.0;
/// Relative Tikhonov term of the multisecant's least-squares problem (per band, times the
/// Gram matrix's largest diagonal entry), so that nearly parallel pairs stay bounded.
const SECANT_REGULARISATION: f64 = 1e-4;

impl AutoLaw {
    /// The law `kind` (`padded` or `auto`) around the identified `frf`, for cycles of the
    /// declared kind `cycle`, with relative regularisation `r`; `tolerance_pct` decides whether
    /// the estimated noise floor matters (auto only).
    pub fn new(
        kind: LawKind,
        frf: &FrfMatrix,
        cycle: CycleKind,
        r: f64,
        tolerance_pct: f64,
        planner: &mut FftPlanner,
    ) -> AutoLaw {
        AutoLaw::with_cycle(kind, frf, frf.n, cycle, r, tolerance_pct, planner)
    }

    /// The law for cycles of `n` samples around `frf` identified on `frf.n` samples: for a
    /// longer cycle the correction is frame-wise ([`FramedInverse`]) and the noise awareness is
    /// off (it needs the target's spectrum at the FRF's resolution); the line search and the
    /// multisecant run on the cycle's own spectra as they do on a short cycle.
    pub fn with_cycle(
        kind: LawKind,
        frf: &FrfMatrix,
        n: usize,
        cycle: CycleKind,
        r: f64,
        tolerance_pct: f64,
        planner: &mut FftPlanner,
    ) -> AutoLaw {
        let framed = n != frf.n;
        let corrector = match cycle {
            _ if framed => {
                Corrector::Framed(FramedInverse::new(&InverseFrf::new(frf, r), frf.n, planner), extension(cycle))
            }
            CycleKind::Transient => Corrector::Linear(LinearConvolution::new(frf, r, planner)),
            CycleKind::Periodic => Corrector::Circular(FixedFrfLaw::new(frf, r, planner)),
        };
        let (n_in, n_out) = (frf.n_in, frf.n_out);
        let noise = (kind == LawKind::Auto && !framed).then(|| NoiseModel::new(frf, r, planner));
        let fit = (kind == LawKind::Auto && cycle == CycleKind::Transient && !framed).then(|| (frf.clone(), r));
        let lines = n / 2 + 1;
        AutoLaw {
            kind,
            corrector,
            n_out,
            tolerance_pct,
            noise,
            fit,
            reference: Vec::new(),
            error: vec![0.0; n * n_out],
            dir: vec![0.0; n * n_in],
            best_err: f64::INFINITY,
            best_drive: vec![0.0; n * n_in],
            best_dir: vec![0.0; n * n_in],
            alpha: 1.0,
            secants: Secants::new(n, n_in, n_out),
            band_of_line: (0..lines)
                .map(|k| {
                    let f = k as f64 / (n as f64 * frf.dt);
                    BAND_EDGES.iter().position(|e| f < *e).unwrap_or(BANDS - 1)
                })
                .collect(),
            fft: CycleFft::planned(n, planner),
            n_in,
            e_spec: vec![ZERO; lines * n_out],
            dy_spec: vec![ZERO; MEMORY * lines * n_out],
            comb: vec![ZERO; lines],
        }
    }

    /// The multisecant step from the error `self.error` (type-II Anderson acceleration of the
    /// drive iteration, per frequency band): the response changes of the remembered played
    /// pairs are combined, per band, into the least-squares fit of the error (each channel
    /// relative to its target energy, as the score); that combination of their drive changes
    /// is taken, and the part of the error they do not explain gets the FRF's step. Writes the
    /// whole step into `out` and leaves the FRF step of the unexplained part in `self.dir`. With
    /// no pair remembered it is the plain FRF step.
    #[allow(clippy::needless_range_loop)]
    fn multisecant(&mut self, drive: &[f64], out: &mut [f64]) {
        let (n_in, n_out) = (self.n_in, self.n_out);
        let m = self.secants.len;
        let lines = self.fft.lines();
        if m == 0 {
            self.direction(drive);
            out.copy_from_slice(&self.dir);
            return;
        }
        let n = self.fft.len();
        // Per-channel weights (relative error, as the score) and Parseval weights per line.
        let mut w2 = [0.0; crate::MAX_CHANNELS];
        for (c, w) in w2.iter_mut().enumerate().take(n_out) {
            let t2: f64 = self.reference.iter().skip(c).step_by(n_out).map(|t| t * t).sum();
            *w = if t2 > 0.0 { 1.0 / t2 } else { 0.0 };
        }
        let parseval = |k: usize| if k == 0 || (n.is_multiple_of(2) && k == lines - 1) { 1.0 } else { 2.0 };
        for c in 0..n_out {
            self.fft.forward_channel(&self.error, n_out, c, &mut self.e_spec[c * lines..(c + 1) * lines]);
            for i in 0..m {
                let at = (i * n_out + c) * lines;
                self.fft.forward_channel(&self.secants.dy[i], n_out, c, &mut self.dy_spec[at..at + lines]);
            }
        }
        let mut gram = [[0.0; MEMORY]; BANDS * MEMORY];
        let mut rhs = [[0.0; MEMORY]; BANDS];
        for c in 0..n_out {
            for k in 0..lines {
                let wk = w2[c] * parseval(k);
                let b = self.band_of_line[k];
                let e = self.e_spec[c * lines + k];
                for i in 0..m {
                    let yi = self.dy_spec[(i * n_out + c) * lines + k];
                    rhs[b][i] += wk * (yi.conj() * e).re;
                    for j in 0..=i {
                        let yj = self.dy_spec[(j * n_out + c) * lines + k];
                        gram[b * MEMORY + i][j] += wk * (yi.conj() * yj).re;
                    }
                }
            }
        }
        let mut gamma = [[0.0; MEMORY]; BANDS];
        for b in 0..BANDS {
            let mut a = [[0.0; MEMORY]; MEMORY];
            let mut diag_max: f64 = 0.0;
            for i in 0..m {
                for j in 0..=i {
                    a[i][j] = gram[b * MEMORY + i][j];
                    a[j][i] = a[i][j];
                }
                diag_max = diag_max.max(a[i][i]);
            }
            if !(diag_max > 0.0 && diag_max.is_finite()) {
                continue;
            }
            for (i, row) in a.iter_mut().enumerate().take(m) {
                row[i] += SECANT_REGULARISATION * diag_max;
            }
            let mut g = rhs[b];
            if solve_in_place(&mut a, &mut g, m, 0.0)
                && g[..m].iter().all(|x| x.is_finite() && x.abs() <= MAX_COEFFICIENT)
            {
                gamma[b] = g;
            }
        }
        // The unexplained error, back in time; its FRF step.
        for c in 0..n_out {
            for k in 0..lines {
                let b = self.band_of_line[k];
                let mut v = self.e_spec[c * lines + k];
                for (i, g) in gamma[b].iter().enumerate().take(m) {
                    v -= *g * self.dy_spec[(i * n_out + c) * lines + k];
                }
                self.comb[k] = v;
            }
            self.fft.inverse_channel(&self.comb, &mut self.error, n_out, c, false);
        }
        self.direction(drive);
        out.copy_from_slice(&self.dir);
        // Plus the remembered drive changes, combined per band.
        for j in 0..n_in {
            self.comb.iter_mut().for_each(|v| *v = ZERO);
            for i in 0..m {
                self.fft.forward_channel(&self.secants.dd[i], n_in, j, &mut self.e_spec[..lines]);
                for k in 0..lines {
                    self.comb[k] += gamma[self.band_of_line[k]][i] * self.e_spec[k];
                }
            }
            self.fft.inverse_channel(&self.comb, out, n_in, j, true);
        }
    }

    fn direction(&mut self, drive: &[f64]) {
        match &mut self.corrector {
            Corrector::Linear(l) => l.solve(&self.error, &mut self.dir),
            Corrector::Framed(f, extension) => f.apply(&self.error, None, *extension, &mut self.dir),
            Corrector::Circular(c) => {
                // The fixed-FRF step of `error` (a target with a zero response).
                let cycle = PlayedCycle { target: &self.error, drive, response: None };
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

const ZERO: Complex64 = Complex64::new(0.0, 0.0);

impl CorrectionLaw for AutoLaw {
    fn kind(&self) -> LawKind {
        self.kind
    }

    fn prepare(&mut self, target: &[f64]) {
        self.reference = target.to_vec();
        if let Some(noise) = &mut self.noise {
            noise.estimate(target);
            if noise.matters(self.tolerance_pct) {
                match (&mut self.corrector, &self.fit) {
                    // A transient cycle starts from rest: its producible part is the response of
                    // the drive that best fits the line-weighted target by linear convolution
                    // (a per-line projection would treat the start from rest as out of range),
                    // every channel weighted by the inverse of its noise power (the same SNR on
                    // every channel: the inverse of its energy), as the best linear unbiased fit.
                    (Corrector::Linear(l), Some((frf, r))) => {
                        let n_out = frf.n_out;
                        let scale: Vec<f64> = (0..n_out)
                            .map(|c| {
                                let e2: f64 = target.iter().skip(c).step_by(n_out).map(|x| x * x).sum();
                                if e2 > 0.0 {
                                    e2.sqrt().recip()
                                } else {
                                    1.0
                                }
                            })
                            .collect();
                        let mut weighted = frf.clone();
                        for (idx, h) in weighted.h.iter_mut().enumerate() {
                            *h *= scale[(idx / frf.n_in) % n_out];
                        }
                        let mut fit = LinearConvolution::new(&weighted, *r, &mut FftPlanner::new());
                        let scaled: Vec<f64> =
                            noise.filtered().iter().enumerate().map(|(i, x)| x * scale[i % n_out]).collect();
                        fit.solve(&scaled, &mut self.dir);
                        l.response(&self.dir, &mut self.reference);
                    }
                    _ => self.reference.copy_from_slice(noise.denoised()),
                }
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
                self.secants.clear();
            }
            Some(y) => {
                for ((e, t), y) in self.error.iter_mut().zip(&self.reference).zip(y) {
                    *e = t - y;
                }
                let err = self.score(y);
                let search = self.kind == LawKind::Auto;
                if search {
                    self.secants.push(cycle.drive, y);
                }
                if !search || err < self.best_err || self.alpha <= MIN_ALPHA {
                    // A better drive (or no line search): a fresh step from it. The remembered
                    // pairs are only trusted while the iteration contracts clearly; a stalling
                    // one (a rig far from its FRF's linear picture) takes the plain step.
                    let contracting = err < CONTRACTING * self.best_err;
                    if !contracting {
                        self.secants.forget_pairs();
                    }
                    if err < self.best_err {
                        self.best_err = err;
                        self.best_drive.copy_from_slice(cycle.drive);
                    }
                    let mut full = std::mem::take(&mut self.best_dir);
                    if search {
                        self.multisecant(cycle.drive, &mut full);
                    } else {
                        self.direction(cycle.drive);
                        full.copy_from_slice(&self.dir);
                    }
                    self.best_dir = full;
                    self.alpha = (2.0 * self.alpha).min(1.0);
                    for (s, d) in step.iter_mut().zip(&self.best_dir) {
                        *s = self.alpha * d;
                    }
                } else {
                    // Worse than the best drive: back off along the best drive's direction. The
                    // remembered pairs led here, so they are forgotten (a rig this far from its
                    // FRF's linear picture is not helped by extrapolating them).
                    self.secants.clear();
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

    fn aimed_target(&self) -> Option<&[f64]> {
        self.noise_floor_pct().is_some().then_some(&self.reference[..])
    }

    fn save_state(&self) -> Vec<u8> {
        let mut w = StateWriter::default();
        w.f64(self.best_err);
        w.f64(self.alpha);
        w.slice(&self.best_drive);
        w.slice(&self.best_dir);
        let sec = &self.secants;
        w.f64(if sec.have_prev { 1.0 } else { 0.0 });
        w.f64(sec.len as f64);
        w.slice(&sec.prev_drive);
        w.slice(&sec.prev_response);
        for i in 0..sec.len {
            w.slice(&sec.dd[i]);
            w.slice(&sec.dy[i]);
        }
        w.into_bytes()
    }

    /// All or nothing: the state is read into temporaries and taken over only when every part
    /// of it was read, so a rejected state leaves the law as it was.
    fn restore_state(&mut self, bytes: &[u8]) -> Result<(), LawStateError> {
        let bad = |reason: &str| LawStateError { len: bytes.len(), reason: reason.to_string() };
        let mut r = StateReader::new(bytes);
        let (Some(best_err), Some(alpha)) = (r.f64(), r.f64()) else {
            return Err(bad("too short for the auto law's best error and step fraction"));
        };
        let mut best_drive = vec![0.0; self.best_drive.len()];
        let mut best_dir = vec![0.0; self.best_dir.len()];
        if !(r.slice(&mut best_drive) && r.slice(&mut best_dir)) {
            return Err(bad("the best drive or direction does not match this cycle's length"));
        }
        let (Some(have_prev), Some(len)) = (r.f64(), r.f64()) else {
            return Err(bad("too short for the auto law's multisecant state"));
        };
        if !(len >= 0.0 && len <= MEMORY as f64 && len.fract() == 0.0) {
            return Err(bad("the multisecant memory length is out of range"));
        }
        let len = len as usize;
        let mut sec = self.secants.clone();
        if !(r.slice(&mut sec.prev_drive) && r.slice(&mut sec.prev_response)) {
            return Err(bad("the last played cycle does not match this cycle's length"));
        }
        for i in 0..len {
            if !(r.slice(&mut sec.dd[i]) && r.slice(&mut sec.dy[i])) {
                return Err(bad("a remembered drive/response change does not match this cycle's length"));
            }
        }
        sec.have_prev = have_prev != 0.0;
        sec.len = len;
        self.secants = sec;
        self.best_drive = best_drive;
        self.best_dir = best_dir;
        self.best_err = best_err;
        self.alpha = alpha;
        Ok(())
    }
}
