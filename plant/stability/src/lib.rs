//! The step check: refuse a sample interval for which some eigenvalue `lambda` of the model's
//! linearised state matrix puts `lambda * dt` outside RK4's region of absolute stability.

use faer::Mat;
use num_complex::Complex64;
use rigloop_plant::Model;

/// Why a step was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StepError {
    /// `lambda * dt` is outside RK4's stability region.
    #[error(
        "dt: {dt} s is too large for this model: its mode at {freq_hz:.1} Hz (eigenvalue {re:.4e}{im:+.4e}i) puts lambda*dt outside RK4's stability region; use dt <= {max_dt:.3e} s"
    )]
    TooLarge {
        /// The refused step.
        dt: f64,
        /// Frequency of the offending mode.
        freq_hz: f64,
        /// Real part of its eigenvalue.
        re: f64,
        /// Imaginary part of its eigenvalue.
        im: f64,
        /// The largest stable step for every mode.
        max_dt: f64,
    },
    /// The linearised model is itself unstable.
    #[error("model: the linearised model is unstable (eigenvalue {re:.4e}{im:+.4e}i has a positive real part); check stiffness signs")]
    Unstable {
        /// Real part.
        re: f64,
        /// Imaginary part.
        im: f64,
    },
    /// The stiffness matrix is singular: the model can move without deforming any spring.
    #[error("model: the stiffness matrix is singular, so the model has a rigid-body mode (it can move along {mode} without deforming any spring); add an element that grounds it, e.g. one whose coupling selects a single coordinate")]
    RigidBody {
        /// The free motion, as coordinate weights.
        mode: String,
    },
    /// The eigenvalue decomposition failed.
    #[error("model: the eigenvalues of the linearised model could not be computed")]
    Eigen,
}

/// RK4's amplification factor `R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24`.
pub fn rk4_amplification(z: Complex64) -> Complex64 {
    let one = Complex64::new(1.0, 0.0);
    one + z * (one + z * (0.5 + z * (1.0 / 6.0 + z / 24.0)))
}

/// True when `z` is inside RK4's stability region (`|R(z)| <= 1`, with rounding slack).
pub fn rk4_stable(z: Complex64) -> bool {
    rk4_amplification(z).norm() <= 1.0 + 1e-12
}

/// Eigenvalues of the linearised state matrix `[[0, I], [-M^-1 K, -M^-1 C]]`.
pub fn eigenvalues(model: &Model) -> Result<Vec<Complex64>, StepError> {
    let n = model.n_dofs();
    let k = model.stiffness_matrix();
    let c = model.damping_matrix();
    let a = Mat::<f64>::from_fn(2 * n, 2 * n, |r, col| {
        if r < n {
            if col == r + n {
                1.0
            } else {
                0.0
            }
        } else {
            let i = r - n;
            let m = model.mass[i];
            if col < n {
                -k[i * n + col] / m
            } else {
                -c[i * n + (col - n)] / m
            }
        }
    });
    a.eigenvalues().map_err(|_| StepError::Eigen)
}

/// Checks that RK4 with step `dt` is stable on every mode of the linearised model. An FMU
/// plant has no lumped model to linearise: its step is not checked here (Model Exchange at a
/// step too large for it diverges, and the divergence check reports it).
pub fn check_step(model: &Model, dt: f64) -> Result<(), StepError> {
    if model.fmu.is_some() {
        return Ok(());
    }
    if let Some(mode) = rigid_body_mode(&model.stiffness_matrix(), model.n_dofs()) {
        let parts: Vec<String> =
            model.dofs.iter().zip(&mode).filter(|(_, w)| w.abs() > 1e-9).map(|(d, w)| format!("{w:.3} {d}")).collect();
        return Err(StepError::RigidBody { mode: parts.join(" + ") });
    }
    let eig = eigenvalues(model)?;
    let scale = eig.iter().map(|l| l.norm()).fold(0.0, f64::max).max(1.0);
    for l in &eig {
        if l.re > 1e-9 * scale {
            return Err(StepError::Unstable { re: l.re, im: l.im });
        }
    }
    let mut worst: Option<(Complex64, f64)> = None;
    for l in &eig {
        let max_dt = max_stable_dt(*l);
        if worst.is_none_or(|(_, w)| max_dt < w) {
            worst = Some((*l, max_dt));
        }
    }
    if let Some((l, max_dt)) = worst {
        if !rk4_stable(l * dt) {
            return Err(StepError::TooLarge {
                dt,
                freq_hz: l.norm() / (2.0 * std::f64::consts::PI),
                re: l.re,
                im: l.im,
                max_dt,
            });
        }
    }
    Ok(())
}

/// A null vector of the `n` x `n` symmetric stiffness matrix `k` (row-major), scaled so that its
/// largest weight is `1`, when the matrix is singular to within rounding; `None` when it is
/// regular. The eigenvector of the eigenvalue nearest zero, from faer's self-adjoint
/// eigendecomposition (the one dense solver of the step check).
pub fn rigid_body_mode(k: &[f64], n: usize) -> Option<Vec<f64>> {
    if n == 0 {
        return None;
    }
    let scale = k.iter().map(|x| x.abs()).fold(0.0, f64::max);
    if scale == 0.0 {
        let mut v = vec![0.0; n];
        v[0] = 1.0;
        return Some(v);
    }
    let evd = Mat::<f64>::from_fn(n, n, |r, c| k[r * n + c]).self_adjoint_eigen(faer::Side::Lower).ok()?;
    let s = evd.S().column_vector();
    let nearest = (0..n).min_by(|a, b| s[*a].abs().total_cmp(&s[*b].abs()))?;
    if s[nearest].abs() > 1e-10 * scale * n as f64 {
        return None;
    }
    let u = evd.U().col(nearest);
    let largest = (0..n).map(|i| u[i]).max_by(|a, b| a.abs().total_cmp(&b.abs()))?;
    Some((0..n).map(|i| u[i] / largest).collect())
}

/// The largest step `h` with `lambda * h` inside the stability region (bisection along the ray).
fn max_stable_dt(l: Complex64) -> f64 {
    let r = l.norm();
    if r == 0.0 {
        return f64::INFINITY;
    }
    let (mut lo, mut hi) = (0.0, 3.0 / r);
    if rk4_stable(l * hi) {
        return f64::INFINITY;
    }
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if rk4_stable(l * mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}
