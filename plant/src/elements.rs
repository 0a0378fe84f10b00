//! Non-smooth elements (`docs/scenario.md`, non-smooth elements): asymmetric and tabulated
//! dampers, bump stops, unilateral contacts and Bouc-Wen hysteresis. Each acts along a
//! deflection `d = a . q` like a spring-damper element: its force `f` (positive in tension,
//! resisting a positive `d`) enters the equation of motion as `-a f`. Negative `d` is
//! compression, positive `d` rebound (extension).
//!
//! The force laws are plain functions of `(d, d', z)` so that tests can check them against hand
//! computed values; the non-smooth kernel (`nonsmooth.rs`) calls the same functions.

/// The law of a non-smooth element.
#[derive(Debug, Clone, PartialEq)]
pub enum Law {
    /// An asymmetric linear damper: `f = c_rebound d'` for `d' > 0`, `f = c_compression d'`
    /// otherwise.
    Damper {
        /// Coefficient in compression (`d' < 0`).
        c_compression: f64,
        /// Coefficient in rebound (`d' > 0`).
        c_rebound: f64,
    },
    /// A piecewise-linear force-velocity table: `f` interpolated linearly between the points,
    /// extrapolated linearly along the first and last segments.
    DamperTable {
        /// Velocities, strictly increasing (at least two).
        velocity: Vec<f64>,
        /// Forces at those velocities.
        force: Vec<f64>,
    },
    /// A bump stop: `f = k (d + g_c)` for `d < -g_c`, `f = k (d - g_r)` for `d > g_r`, zero in
    /// between; a side without a gap has no stop.
    BumpStop {
        /// Stiffness beyond the gap.
        k: f64,
        /// Free travel in compression (`None`: no stop on that side).
        gap_compression: Option<f64>,
        /// Free travel in rebound (`None`: no stop on that side).
        gap_rebound: Option<f64>,
    },
    /// A unilateral contact (a tyre that can lift off) carrying `preload` at `d = 0`: the total
    /// compressive force `P = preload - (k d + c d')` is clamped at `P >= 0`, and is zero once
    /// `d >= preload / k` (the wheel has left the road). `f = preload - P`.
    Contact {
        /// Stiffness.
        k: f64,
        /// Damping.
        c: f64,
        /// The static compressive force at `d = 0`.
        preload: f64,
    },
    /// Bouc-Wen hysteresis: `f = alpha k d + (1 - alpha) k z`,
    /// `z' = A d' - beta |d'| |z|^(n-1) z - gamma d' |z|^n`.
    BoucWen {
        /// Stiffness.
        k: f64,
        /// Share of the elastic part.
        alpha: f64,
        /// `A`.
        a: f64,
        /// `beta`.
        beta: f64,
        /// `gamma`.
        gamma: f64,
        /// Exponent `n`.
        n: f64,
    },
}

/// Bouc-Wen defaults: `alpha`, `A`, `beta`, `gamma`, `n`.
pub const BOUC_WEN_DEFAULTS: (f64, f64, f64, f64, f64) = (0.5, 1.0, 50.0, 50.0, 1.0);

impl Law {
    /// Whether the law carries the internal state `z` (Bouc-Wen).
    pub fn has_state(&self) -> bool {
        matches!(self, Law::BoucWen { .. })
    }

    /// The element force at deflection `d`, rate `dv` and internal state `z` (used by Bouc-Wen
    /// only). Allocates nothing.
    #[inline]
    pub fn force(&self, d: f64, dv: f64, z: f64) -> f64 {
        match self {
            Law::Damper { c_compression, c_rebound } => {
                if dv > 0.0 {
                    c_rebound * dv
                } else {
                    c_compression * dv
                }
            }
            Law::DamperTable { velocity, force } => table(velocity, force, dv),
            Law::BumpStop { k, gap_compression, gap_rebound } => {
                let gc = gap_compression.unwrap_or(f64::INFINITY);
                let gr = gap_rebound.unwrap_or(f64::INFINITY);
                if d < -gc {
                    k * (d + gc)
                } else if d > gr {
                    k * (d - gr)
                } else {
                    0.0
                }
            }
            Law::Contact { k, c, preload } => {
                // Out of contact: the wheel has left the road, the element carries no force
                // (f = preload cancels the static load). In contact: P = preload - (k d + c d')
                // clamped at >= 0, so the damper cannot make the contact pull either.
                if k * d >= *preload {
                    *preload
                } else {
                    (k * d + c * dv).min(*preload)
                }
            }
            Law::BoucWen { k, alpha, .. } => alpha * k * d + (1.0 - alpha) * k * z,
        }
    }

    /// The rate of the internal state, `z'`, at rate `dv` and state `z` (zero for laws without
    /// one).
    #[inline]
    pub fn z_rate(&self, dv: f64, z: f64) -> f64 {
        match self {
            Law::BoucWen { a, beta, gamma, n, .. } => {
                let za = z.abs();
                // |z|^(n-1) z and |z|^n; n = 1 (the default) without powf.
                let (zn1z, zn) = if *n == 1.0 { (z, za) } else { (za.powf(n - 1.0) * z, za.powf(*n)) };
                a * dv - beta * dv.abs() * zn1z - gamma * dv * zn
            }
            _ => 0.0,
        }
    }

    /// The compressive force a contact carries in total (`preload - f`), for tests and reports.
    pub fn contact_force(&self, d: f64, dv: f64) -> Option<f64> {
        match self {
            Law::Contact { preload, .. } => Some(preload - self.force(d, dv, 0.0)),
            _ => None,
        }
    }

    /// The largest tangent stiffness and damping of the law (`(df/dd, df/dd')` at their
    /// largest): what the step check linearises with, so that the step is stable in the
    /// stiffest state the element can reach.
    pub fn stiffest(&self) -> (f64, f64) {
        match self {
            Law::Damper { c_compression, c_rebound } => (0.0, c_compression.max(*c_rebound)),
            Law::DamperTable { velocity, force } => {
                let slope = velocity
                    .windows(2)
                    .zip(force.windows(2))
                    .map(|(v, f)| (f[1] - f[0]) / (v[1] - v[0]))
                    .fold(0.0, f64::max);
                (0.0, slope)
            }
            Law::BumpStop { k, .. } => (*k, 0.0),
            Law::Contact { k, c, .. } => (*k, *c),
            // dz/dd = A - (beta sgn(d' z) + gamma) |z|^n: A on first loading, at most
            // A + (beta - gamma) |z|^n on unloading, with |z|^n at most A / (beta + gamma).
            Law::BoucWen { k, alpha, a, beta, gamma, .. } => {
                let dz = a * (2.0 * beta / (beta + gamma)).max(1.0);
                (alpha * k + (1.0 - alpha) * k * dz, 0.0)
            }
        }
    }
}

/// Piecewise-linear interpolation of `force` over strictly increasing `velocity` at `v`,
/// extrapolated along the end segments.
#[inline]
fn table(velocity: &[f64], force: &[f64], v: f64) -> f64 {
    let last = velocity.len() - 1;
    // The segment [i, i + 1] holding v (the first or the last one outside the table).
    let i = velocity.partition_point(|x| *x <= v).clamp(1, last) - 1;
    let (v0, v1, f0, f1) = (velocity[i], velocity[i + 1], force[i], force[i + 1]);
    f0 + (f1 - f0) * (v - v0) / (v1 - v0)
}

/// A non-smooth element: a name, its coupling vector and its law.
#[derive(Debug, Clone, PartialEq)]
pub struct NonSmooth {
    /// Name.
    pub name: String,
    /// Coupling vector `a_e` (deflection `d = a_e . q`).
    pub coupling: Vec<f64>,
    /// Its force law.
    pub law: Law,
}
