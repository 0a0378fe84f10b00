//! The non-smooth kernel: any validated model with non-smooth elements (`elements.rs`), of at
//! most `N` coordinates. Its smooth elements, inputs and outputs are evaluated exactly as the
//! general kernel's dense loops do (`general.rs`); the non-smooth forces are then taken off in
//! element order, a force of exactly zero (a bump stop inside its gap) leaving the sums untouched,
//! so a model whose non-smooth elements never act gives the smooth model's bits. The Bouc-Wen
//! states `z` are integrated by the same classic RK4 step as `(q, v)` (`rk4.rs`: inputs
//! interpolated linearly, stages 2 and 3 at the midpoint), stage by stage alongside them.
//! Fixed-size arrays and scratch built once keep the per-sample path free of allocation.

// Index loops over the fixed-size kernel arrays read like the equations.
#![allow(clippy::needless_range_loop)]

use crate::elements::Law;
use crate::model::{Model, MAX_HYSTERETIC};
use crate::rk4::{blown_up, Diverged, Rk4State};

/// Internal states of the Bouc-Wen elements (unused entries stay zero).
type Z = [f64; MAX_HYSTERETIC];

/// A non-smooth element compiled: its padded coupling, its law and, for Bouc-Wen, the index of
/// its internal state.
#[derive(Debug, Clone)]
struct NsEl<const N: usize> {
    a: [f64; N],
    law: Law,
    z: usize,
}

/// The integrator for non-smooth models of at most `N` coordinates (padding as in the general
/// kernel: unit mass, no coupling, the padded coordinates stay exactly zero).
#[derive(Debug, Clone)]
pub(crate) struct NsKernel<const N: usize> {
    n: usize,
    dt: f64,
    inv_mass: [f64; N],
    /// Smooth elements: `(k, k_cubic, c)` and the padded coupling.
    smooth: Vec<(f64, f64, f64)>,
    smooth_a: Vec<[f64; N]>,
    nonsmooth: Vec<NsEl<N>>,
    dense_b: Vec<[f64; N]>,
    dense_s: Vec<[f64; N]>,
    /// Where the integration of `(q, v)` stands.
    pub(crate) state: Rk4State<N>,
    /// The Bouc-Wen states.
    pub(crate) z: Z,
    /// How many of them the model has.
    pub(crate) nz: usize,
}

impl<const N: usize> NsKernel<N> {
    pub(crate) fn new(model: &Model, dt: f64) -> Self {
        let n = model.n_dofs();
        let mut inv_mass = [1.0; N];
        for (im, m) in inv_mass.iter_mut().zip(&model.mass) {
            *im = 1.0 / m;
        }
        let pad = |v: &[f64]| {
            let mut a = [0.0; N];
            a[..n].copy_from_slice(v);
            a
        };
        let mut next_z = 0;
        let nonsmooth = model
            .nonsmooth
            .iter()
            .map(|e| {
                let z = next_z;
                if e.law.has_state() {
                    next_z += 1;
                }
                NsEl { a: pad(&e.coupling), law: e.law.clone(), z }
            })
            .collect();
        assert!(next_z <= MAX_HYSTERETIC, "models are validated to at most {MAX_HYSTERETIC} Bouc-Wen elements");
        NsKernel {
            n,
            dt,
            inv_mass,
            smooth: model.elements.iter().map(|e| (e.k, e.k_cubic, e.c)).collect(),
            smooth_a: model.elements.iter().map(|e| pad(&e.coupling)).collect(),
            nonsmooth,
            dense_b: model.inputs.iter().map(|i| pad(&i.vector)).collect(),
            dense_s: model.outputs.iter().map(|o| pad(&o.vector)).collect(),
            state: Rk4State::rest(),
            z: [0.0; MAX_HYSTERETIC],
            nz: next_z,
        }
    }

    /// Generalised accelerations and Bouc-Wen state rates at `(q, v, z)` under input forces `g`.
    #[inline(always)]
    fn accel(&self, q: &[f64; N], v: &[f64; N], z: &Z, g: &[f64; N]) -> ([f64; N], Z) {
        let mut f = *g;
        // The smooth elements: the general kernel's dense sums, term for term.
        for ((k, k3, c), a) in self.smooth.iter().zip(&self.smooth_a) {
            let mut d = 0.0;
            let mut dv = 0.0;
            for i in 0..N {
                d += a[i] * q[i];
                dv += a[i] * v[i];
            }
            let fe = k * d + k3 * d * d * d + c * dv;
            for i in 0..N {
                f[i] -= a[i] * fe;
            }
        }
        let mut zr = [0.0; MAX_HYSTERETIC];
        for el in &self.nonsmooth {
            let mut d = 0.0;
            let mut dv = 0.0;
            for i in 0..N {
                d += el.a[i] * q[i];
                dv += el.a[i] * v[i];
            }
            let fe = el.law.force(d, dv, z[el.z]);
            if el.law.has_state() {
                zr[el.z] = el.law.z_rate(dv, z[el.z]);
            }
            if fe != 0.0 {
                for i in 0..N {
                    f[i] -= el.a[i] * fe;
                }
            }
        }
        for i in 0..N {
            f[i] *= self.inv_mass[i];
        }
        (f, zr)
    }

    /// One classic RK4 step of `(q, v, z)` from forces `g0` to `g1`: `rk4::rk4_step`'s
    /// expressions for `(q, v)`, the same stages for `z`.
    #[inline(always)]
    fn step(&mut self, g1: &[f64; N]) {
        let (q, v, z, g0, h) = (self.state.q, self.state.v, self.z, self.state.g0, self.dt);
        let gm: [f64; N] = std::array::from_fn(|i| 0.5 * (g0[i] + g1[i]));
        let (k1v, k1z) = self.accel(&q, &v, &z, &g0);
        let k1q = v;
        let q2: [f64; N] = std::array::from_fn(|i| q[i] + 0.5 * h * k1q[i]);
        let v2: [f64; N] = std::array::from_fn(|i| v[i] + 0.5 * h * k1v[i]);
        let z2: Z = std::array::from_fn(|i| z[i] + 0.5 * h * k1z[i]);
        let (k2v, k2z) = self.accel(&q2, &v2, &z2, &gm);
        let k2q = v2;
        let q3: [f64; N] = std::array::from_fn(|i| q[i] + 0.5 * h * k2q[i]);
        let v3: [f64; N] = std::array::from_fn(|i| v[i] + 0.5 * h * k2v[i]);
        let z3: Z = std::array::from_fn(|i| z[i] + 0.5 * h * k2z[i]);
        let (k3v, k3z) = self.accel(&q3, &v3, &z3, &gm);
        let k3q = v3;
        let q4: [f64; N] = std::array::from_fn(|i| q[i] + h * k3q[i]);
        let v4: [f64; N] = std::array::from_fn(|i| v[i] + h * k3v[i]);
        let z4: Z = std::array::from_fn(|i| z[i] + h * k3z[i]);
        let (k4v, k4z) = self.accel(&q4, &v4, &z4, g1);
        let k4q = v4;
        let h6 = h / 6.0;
        self.state.q = std::array::from_fn(|i| q[i] + h6 * (k1q[i] + 2.0 * k2q[i] + 2.0 * k3q[i] + k4q[i]));
        self.state.v = std::array::from_fn(|i| v[i] + h6 * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i]));
        self.z = std::array::from_fn(|i| z[i] + h6 * (k1z[i] + 2.0 * k2z[i] + 2.0 * k3z[i] + k4z[i]));
    }

    pub(crate) fn run_block(&mut self, drive: &[f64], response: &mut [f64]) -> Result<(), Diverged> {
        let (n_in, n_out) = (self.dense_b.len(), self.dense_s.len());
        for (u, y) in drive.chunks_exact(n_in).zip(response.chunks_exact_mut(n_out)) {
            let mut g1 = [0.0; N];
            for (bj, uj) in self.dense_b.iter().zip(u) {
                for i in 0..N {
                    g1[i] += bj[i] * uj;
                }
            }
            if self.state.has_prev {
                self.step(&g1);
            }
            self.state.took_sample(g1);
            for (si, yi) in self.dense_s.iter().zip(y.iter_mut()) {
                let mut acc = 0.0;
                for i in 0..N {
                    acc += si[i] * self.state.q[i];
                }
                *yi = acc;
            }
        }
        self.state.check()?;
        if blown_up(&self.z, &[]) {
            return Err(Diverged { sample: self.state.samples });
        }
        Ok(())
    }

    pub(crate) fn dofs(&self) -> usize {
        self.n
    }

    pub(crate) fn reset(&mut self) {
        self.state = Rk4State::rest();
        self.z = [0.0; MAX_HYSTERETIC];
    }
}
