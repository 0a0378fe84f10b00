//! The integration scheme every kernel shares: classic RK4 with the step equal to the sample
//! interval, inputs interpolated linearly between samples (stages 2 and 3 at the midpoint), and
//! the divergence check run after every block. The kernels (`general.rs`, `pattern.rs`) supply
//! the accelerations; `simulator.rs` picks one for a model.

/// The state grew without bound (or became non-finite) while integrating.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("the plant state became non-finite or unbounded at sample {sample} of the play")]
pub struct Diverged {
    /// Sample index (since the last reset) where it was detected.
    pub sample: u64,
}

/// A state magnitude past which the plant is taken to have diverged.
const BLOW_UP: f64 = 1.0e100;

/// Whether a state has diverged: a non-finite entry or one of magnitude [`BLOW_UP`] or more.
pub(crate) fn blown_up(q: &[f64], v: &[f64]) -> bool {
    q.iter().chain(v).any(|x| !x.is_finite() || x.abs() >= BLOW_UP)
}

/// What every kernel carries from sample to sample: the state `(q, v)`, the previous sample's
/// input forces and the samples taken since the last reset.
#[derive(Debug, Clone)]
pub(crate) struct Rk4State<const N: usize> {
    /// Generalised positions.
    pub(crate) q: [f64; N],
    /// Generalised velocities.
    pub(crate) v: [f64; N],
    /// The previous sample's input forces (the start of the next step).
    pub(crate) g0: [f64; N],
    /// Whether there is a previous sample (not right after a reset).
    pub(crate) has_prev: bool,
    /// Samples taken since the last reset.
    pub(crate) samples: u64,
}

impl<const N: usize> Rk4State<N> {
    /// At rest: zero state, no previous input sample.
    pub(crate) fn rest() -> Self {
        Rk4State { q: [0.0; N], v: [0.0; N], g0: [0.0; N], has_prev: false, samples: 0 }
    }

    /// Books the sample whose input forces were `g1` (after the step to it, if any): they start
    /// the next step.
    #[inline(always)]
    pub(crate) fn took_sample(&mut self, g1: [f64; N]) {
        self.g0 = g1;
        self.has_prev = true;
        self.samples += 1;
    }

    /// The divergence check run after every block.
    pub(crate) fn check(&self) -> Result<(), Diverged> {
        if blown_up(&self.q, &self.v) {
            return Err(Diverged { sample: self.samples });
        }
        Ok(())
    }
}

/// One classic RK4 step of `q'' = accel(q, q', g)` over `h` from state `(q, v)`, the input forces
/// going linearly from `g0` (previous sample) to `g1` (this sample), so stages 2 and 3 see their
/// midpoint. The one integration scheme of every kernel; each supplies its own `accel`.
/// Callers mark their `accel` closure `#[inline(always)]`: without it the full car's closure
/// stayed a call and its pattern kernel ran 1.8x slower (`plant/examples/rk4_timing.rs`).
#[inline(always)]
pub(crate) fn rk4_step<const N: usize>(
    q: &[f64; N],
    v: &[f64; N],
    g0: &[f64; N],
    g1: &[f64; N],
    h: f64,
    mut accel: impl FnMut(&[f64; N], &[f64; N], &[f64; N]) -> [f64; N],
) -> ([f64; N], [f64; N]) {
    let gm: [f64; N] = std::array::from_fn(|i| 0.5 * (g0[i] + g1[i]));
    let k1v = accel(q, v, g0);
    let k1q = *v;
    let q2: [f64; N] = std::array::from_fn(|i| q[i] + 0.5 * h * k1q[i]);
    let v2: [f64; N] = std::array::from_fn(|i| v[i] + 0.5 * h * k1v[i]);
    let k2v = accel(&q2, &v2, &gm);
    let k2q = v2;
    let q3: [f64; N] = std::array::from_fn(|i| q[i] + 0.5 * h * k2q[i]);
    let v3: [f64; N] = std::array::from_fn(|i| v[i] + 0.5 * h * k2v[i]);
    let k3v = accel(&q3, &v3, &gm);
    let k3q = v3;
    let q4: [f64; N] = std::array::from_fn(|i| q[i] + h * k3q[i]);
    let v4: [f64; N] = std::array::from_fn(|i| v[i] + h * k3v[i]);
    let k4v = accel(&q4, &v4, g1);
    let k4q = v4;
    let h6 = h / 6.0;
    (
        std::array::from_fn(|i| q[i] + h6 * (k1q[i] + 2.0 * k2q[i] + 2.0 * k3q[i] + k4q[i])),
        std::array::from_fn(|i| v[i] + h6 * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i])),
    )
}
