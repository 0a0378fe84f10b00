//! The `restoring-force` law: for a one-input, one-output rig whose lumped structure the user
//! declares (`iteration.structure`, for example a mass, a damper, a linear and a cubic spring),
//! fit that model `f = sum_j theta_j phi_j(y, v, a)` by least squares to the drives played and
//! the responses measured, and invert it on the target: the next drive is the fitted model's
//! force for the target,
//!
//! ```text
//! D_next = F(T)      F(x) = S^-1 (theta_a D2 x) + sum_{j != a} theta_j phi_j(x, x')
//! ```
//!
//! (the step the campaign plays is `F(T) - D`). With an exact model one step lands on the
//! target however strong the nonlinearity; each cycle played adds operating-level data to the
//! fit, so the model (and with it the drive) improves from cycle to cycle. A residual correction
//! `D + F(T) - F(Y)` was measured too and did worse on the cubic 1-DOF cases: the fit's residual
//! on one cycle is mostly the one-sided estimates at the cycle's ends, and adding it every
//! cycle piles it up there.
//!
//! Velocities and accelerations are derived from the measured channel numerically, as a lab
//! would (central differences, [`central_differences`], fitted in the hat-weighted form of
//! `Differentiator`). Every play counts with the weight of its
//! drive's energy (a relative least-squares fit), so the small identification plays pin the
//! linear terms and the cycles played at the operating level the nonlinear ones. The normal
//! equations are accumulated (a few numbers), which is also the law's checkpointed state.
//!
//! The first drive uses the terms linear in the response only, fitted to the identification
//! plays: those are too small to say anything about a cubic term at the target's amplitude.
//! When the fit is singular the law falls back to the FRF-based step of the `padded` law.
//!
//! Inputs: the identified FRF, the declared structure, the cycle kind and the regularisation,
//! then the identification plays and per cycle the target, the played drive and its measured
//! response. Nothing of the rig's true parameters reaches it.

use super::{AutoLaw, CorrectionLaw, LawStateError, PlayedCycle, StateReader, StateWriter};
use crate::dense::solve_in_place;
use crate::frf::FrfMatrix;
use crate::spectrum::{CycleFft, FftPlanner};
use num_complex::Complex64;
use rigloop_scenario::scenario::{CycleKind, LawKind, Structure, Term};

/// Most terms a structure can declare.
const MAX_TERMS: usize = Term::ALL.len();

/// Relative ridge of the normalised normal equations (keeps a collinear pair solvable).
const RIDGE: f64 = 1e-10;

/// The hat weights `S x[t] = (x[t-1] + 4 x[t] + x[t+1]) / 6` and their inverse, with the
/// derivatives of [`central_differences`].
///
/// The rig's actuator follows its drive samples linearly between them (first-order hold), and
/// for such a force the central second difference of the response is exactly the hat-weighted
/// mean of its acceleration: `m D2 y = S f - S R(y, v)` holds sample by sample for a mass `m`
/// and restoring terms `R`, to second order in `dt` for `R` and exactly for the mass and the
/// force. Fitting and inverting in that form keeps the model right up to the Nyquist frequency,
/// where `a = D2 y` alone is three times off.
///
/// Differences never wrap around the cycle: a measured cycle need not be periodic (a lightly
/// damped or chaotic rig has not settled after its lead-in), so its first and last samples
/// carry one-sided estimates and the fit leaves them out.
struct Differentiator {
    periodic: bool,
    dt: f64,
    fft: CycleFft,
    spec: Vec<Complex64>,
    /// Thomas-algorithm scratch for the transient inverse.
    c_prime: Vec<f64>,
}

impl Differentiator {
    fn new(n: usize, dt: f64, periodic: bool, planner: &mut FftPlanner) -> Differentiator {
        let fft = CycleFft::planned(n, planner);
        let lines = fft.lines();
        Differentiator { periodic, dt, fft, spec: vec![Complex64::new(0.0, 0.0); lines], c_prime: vec![0.0; n] }
    }

    /// Solves `S x = r` for `x` in place: circularly on periodic cycles (the drive repeats),
    /// with the end rows `(2 x0 + x1) / 3` and `(x[n-2] + 2 x[n-1]) / 3` on transient ones
    /// (the cycle starts from rest and ends with its last sample).
    fn unsmooth(&mut self, x: &mut [f64]) {
        let n = x.len();
        if n < 3 {
            return;
        }
        if self.periodic {
            self.fft.forward_channel(x, 1, 0, &mut self.spec);
            for (k, s) in self.spec.iter_mut().enumerate() {
                let w = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
                *s /= (4.0 + 2.0 * w.cos()) / 6.0;
            }
            self.fft.inverse_channel(&self.spec, x, 1, 0, false);
        } else {
            // Tridiagonal: sub l_t, diagonal d_t, super u_t.
            let row = |t: usize| -> (f64, f64, f64) {
                if t == 0 {
                    (0.0, 2.0 / 3.0, 1.0 / 3.0)
                } else if t == n - 1 {
                    (1.0 / 3.0, 2.0 / 3.0, 0.0)
                } else {
                    (1.0 / 6.0, 4.0 / 6.0, 1.0 / 6.0)
                }
            };
            let (_, d0, u0) = row(0);
            self.c_prime[0] = u0 / d0;
            x[0] /= d0;
            for t in 1..n {
                let (l, d, u) = row(t);
                let m = d - l * self.c_prime[t - 1];
                self.c_prime[t] = u / m;
                x[t] = (x[t] - l * x[t - 1]) / m;
            }
            for t in (0..n - 1).rev() {
                x[t] -= self.c_prime[t] * x[t + 1];
            }
        }
    }
}

/// `v = y'` (central differences) and `a = D2 y` (the central second difference) of one
/// cycle `y` sampled at `dt`; one-sided at the cycle's ends, never wrapping around it.
pub fn central_differences(y: &[f64], dt: f64, v: &mut [f64], a: &mut [f64]) {
    let n = y.len();
    if n < 3 {
        v.iter_mut().for_each(|x| *x = 0.0);
        a.iter_mut().for_each(|x| *x = 0.0);
        return;
    }
    for t in 1..n - 1 {
        v[t] = (y[t + 1] - y[t - 1]) / (2.0 * dt);
        a[t] = (y[t + 1] - 2.0 * y[t] + y[t - 1]) / (dt * dt);
    }
    // One-sided second-order differences at the ends.
    v[0] = (-3.0 * y[0] + 4.0 * y[1] - y[2]) / (2.0 * dt);
    v[n - 1] = (3.0 * y[n - 1] - 4.0 * y[n - 2] + y[n - 3]) / (2.0 * dt);
    a[0] = a[1];
    a[n - 1] = a[n - 2];
}

fn hat(x: &[f64], t: usize) -> f64 {
    (x[t - 1] + 4.0 * x[t] + x[t + 1]) / 6.0
}

/// The value of the restoring-force term `term` at response `y`, velocity `v`, acceleration `a`:
/// one column of the fit's regression, one basis function of the model's drive.
fn basis(term: Term, y: f64, v: f64, a: f64) -> f64 {
    match term {
        Term::Acceleration => a,
        Term::Velocity => v,
        Term::Displacement => y,
        Term::CubicDisplacement => y * y * y,
        Term::QuadraticDisplacement => y * y.abs(),
        Term::CubicVelocity => v * v * v,
        Term::QuadraticVelocity => v * v.abs(),
        Term::Constant => 1.0,
    }
}

/// The fitted model: accumulated normal equations and the parameters solved from them.
#[derive(Debug, Clone, PartialEq)]
pub struct RestoringFit {
    terms: Vec<Term>,
    /// `sum_plays w phi phi^T`, p x p row-major.
    gram: Vec<f64>,
    /// `sum_plays w phi f`.
    rhs: Vec<f64>,
    /// Plays added.
    plays: u32,
}

impl RestoringFit {
    /// An empty fit of `structure`.
    pub fn new(structure: Structure) -> RestoringFit {
        let terms: Vec<Term> = structure.terms().collect();
        let p = terms.len();
        RestoringFit { terms, gram: vec![0.0; p * p], rhs: vec![0.0; p], plays: 0 }
    }

    /// The declared terms, in order.
    pub fn terms(&self) -> &[Term] {
        &self.terms
    }

    /// Adds one cycle: drive `f`, response `y` with its velocity `v` and second difference
    /// `a`, in the hat-weighted form `S f = theta_a a + sum_j theta_j S phi_j` on the interior
    /// samples, weighted by the inverse of the drive's energy. A zero or non-finite cycle is
    /// skipped.
    #[allow(clippy::needless_range_loop)]
    pub fn add(&mut self, f: &[f64], y: &[f64], v: &[f64], a: &[f64]) {
        let energy: f64 = f.iter().map(|x| x * x).sum();
        if !(energy > 0.0 && energy.is_finite() && y.iter().chain(v).chain(a).all(|x| x.is_finite())) {
            return;
        }
        let w = 1.0 / energy;
        let p = self.terms.len();
        let n = f.len();
        let mut phi = [0.0; MAX_TERMS];
        let eval = |term: Term, t: usize| basis(term, y[t], v[t], a[t]);
        for t in 1..n.saturating_sub(1) {
            for (ph, term) in phi.iter_mut().zip(&self.terms) {
                *ph = match term {
                    Term::Acceleration => a[t],
                    _ => (eval(*term, t - 1) + 4.0 * eval(*term, t) + eval(*term, t + 1)) / 6.0,
                };
            }
            let sf = hat(f, t);
            for r in 0..p {
                self.rhs[r] += w * phi[r] * sf;
                for c in 0..p {
                    self.gram[r * p + c] += w * phi[r] * phi[c];
                }
            }
        }
        self.plays += 1;
    }

    /// The least-squares parameters, one per term, or `None` when the normal equations are
    /// singular (or no play was added).
    pub fn solve(&self, theta: &mut [f64]) -> Option<()> {
        self.solve_subset(|_| true, theta)
    }

    /// The least-squares parameters of the terms `keep` selects, the others held at zero.
    #[allow(clippy::needless_range_loop)]
    pub fn solve_subset(&self, keep: impl Fn(Term) -> bool, theta: &mut [f64]) -> Option<()> {
        let full = self.terms.len();
        if self.plays == 0 {
            return None;
        }
        // the selected terms' indices
        let mut idx = [0usize; MAX_TERMS];
        let mut p = 0;
        for (i, t) in self.terms.iter().enumerate() {
            if keep(*t) {
                idx[p] = i;
                p += 1;
            }
        }
        if p == 0 {
            return None;
        }
        // Normalise the columns so the pivots compare terms of very different units.
        let mut scale = [0.0; MAX_TERMS];
        for (i, s) in scale.iter_mut().enumerate().take(p) {
            let d = self.gram[idx[i] * full + idx[i]];
            if !(d > 0.0 && d.is_finite()) {
                return None;
            }
            *s = 1.0 / d.sqrt();
        }
        let mut m = [[0.0; MAX_TERMS]; MAX_TERMS];
        let mut x = [0.0; MAX_TERMS];
        for r in 0..p {
            for c in 0..p {
                m[r][c] = self.gram[idx[r] * full + idx[c]] * scale[r] * scale[c];
            }
            m[r][r] += RIDGE;
            x[r] = self.rhs[idx[r]] * scale[r];
        }
        // The scaled system is symmetric positive: a pivot this small means a term the plays
        // do not excite.
        if !solve_in_place(&mut m, &mut x, p, 1e-14) {
            return None;
        }
        theta[..full].iter_mut().for_each(|t| *t = 0.0);
        for r in 0..p {
            theta[idx[r]] = x[r] * scale[r];
        }
        theta[..full].iter().all(|t| t.is_finite()).then_some(())
    }

    fn save(&self, w: &mut StateWriter) {
        w.f64(self.plays as f64);
        w.slice(&self.gram);
        w.slice(&self.rhs);
    }

    fn restore(&mut self, r: &mut StateReader<'_>) -> bool {
        let Some(plays) = r.f64() else { return false };
        if !(plays >= 0.0 && plays <= u32::MAX as f64 && plays.fract() == 0.0) {
            return false;
        }
        self.plays = plays as u32;
        r.slice(&mut self.gram) && r.slice(&mut self.rhs)
    }
}

/// The `restoring-force` law (see the module documentation).
pub struct RestoringForceLaw {
    fit: RestoringFit,
    /// The FRF-based law of the first drive and the fallback.
    frf_step: AutoLaw,
    diff: Differentiator,
    theta: [f64; MAX_TERMS],
    /// The target's term values, `t * p + j`.
    target_phi: Vec<f64>,
    v: Vec<f64>,
    a: Vec<f64>,
}

impl RestoringForceLaw {
    /// The law for a one-input, one-output rig of the declared `structure` (the only thing it
    /// knows of the rig beyond the identified `frf`), for cycles of the declared kind `cycle`,
    /// with relative regularisation `r` for its FRF-based first step, its FFTs from `fft`.
    pub fn new(
        frf: &FrfMatrix,
        structure: Structure,
        cycle: CycleKind,
        r: f64,
        fft: &mut FftPlanner,
    ) -> RestoringForceLaw {
        let n = frf.n;
        let fit = RestoringFit::new(structure);
        let p = fit.terms().len();
        RestoringForceLaw {
            fit,
            frf_step: AutoLaw::new(LawKind::Padded, frf, cycle, r, f64::INFINITY, fft),
            diff: Differentiator::new(n, frf.dt, cycle == CycleKind::Periodic, fft),
            theta: [0.0; MAX_TERMS],
            target_phi: vec![0.0; n * p],
            v: vec![0.0; n],
            a: vec![0.0; n],
        }
    }

    /// The parameters of the last fit, one per declared term (diagnostics and tests).
    pub fn parameters(&self) -> &[f64] {
        &self.theta[..self.fit.terms().len()]
    }

    /// The fit so far.
    pub fn fit(&self) -> &RestoringFit {
        &self.fit
    }
}

impl CorrectionLaw for RestoringForceLaw {
    fn kind(&self) -> LawKind {
        LawKind::RestoringForce
    }

    #[allow(clippy::needless_range_loop)]
    fn prepare(&mut self, target: &[f64]) {
        self.frf_step.prepare(target);
        central_differences(target, self.diff.dt, &mut self.v, &mut self.a);
        let p = self.fit.terms().len();
        for t in 0..target.len() {
            for (j, term) in self.fit.terms().iter().enumerate() {
                self.target_phi[t * p + j] = basis(*term, target[t], self.v[t], self.a[t]);
            }
        }
    }

    fn observe_identification(&mut self, drive: &[f64], response: &[f64]) {
        let n = drive.len();
        for y in response.chunks_exact(n) {
            central_differences(y, self.diff.dt, &mut self.v, &mut self.a);
            self.fit.add(drive, y, &self.v, &self.a);
        }
    }

    fn step(&mut self, cycle: &PlayedCycle<'_>, step: &mut [f64]) {
        let p = self.fit.terms().len();
        let solved = match cycle.response {
            // First drive: nothing measured at the operating level yet. The identification
            // plays are small by design: they pin the linear terms, never a nonlinear one.
            None => self.fit.solve_subset(Term::is_linear, &mut self.theta),
            Some(y) => {
                central_differences(y, self.diff.dt, &mut self.v, &mut self.a);
                self.fit.add(cycle.drive, y, &self.v, &self.a);
                self.fit.solve(&mut self.theta)
            }
        };
        if solved.is_none() {
            self.frf_step.step(cycle, step);
            return;
        }
        // The model's drive for the target, F(T) = S^-1 (m D2 T) + sum_j theta_j phi_j(T), less
        // the drive just played.
        let mass = self.fit.terms().iter().position(|t| *t == Term::Acceleration);
        for (t, s) in step.iter_mut().enumerate() {
            *s = mass.map_or(0.0, |j| self.theta[j] * self.target_phi[t * p + j]);
        }
        if mass.is_some() {
            self.diff.unsmooth(step);
        }
        for (t, s) in step.iter_mut().enumerate() {
            for j in (0..p).filter(|j| Some(*j) != mass) {
                *s += self.theta[j] * self.target_phi[t * p + j];
            }
            *s -= cycle.drive[t];
        }
    }

    fn save_state(&self) -> Vec<u8> {
        let mut w = StateWriter::default();
        self.fit.save(&mut w);
        let inner = self.frf_step.save_state();
        let mut bytes = w.into_bytes();
        bytes.extend_from_slice(&inner);
        bytes
    }

    fn restore_state(&mut self, bytes: &[u8]) -> Result<(), LawStateError> {
        let p = self.fit.terms().len();
        let own = 8 + (8 + 8 * p * p) + (8 + 8 * p);
        let bad = |reason: &str| LawStateError { len: bytes.len(), reason: reason.to_string() };
        let (head, inner) = bytes.split_at_checked(own).ok_or_else(|| bad("too short for the restoring-force fit"))?;
        // All or nothing: the fit is taken over only when the FRF step's state was read too
        // (which is all or nothing itself).
        let mut fit = self.fit.clone();
        if !fit.restore(&mut StateReader::new(head)) {
            return Err(bad("the restoring-force fit does not match the declared structure"));
        }
        self.frf_step.restore_state(inner)?;
        self.fit = fit;
        Ok(())
    }
}
