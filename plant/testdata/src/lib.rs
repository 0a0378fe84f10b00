//! A hand-written RK4 of the (cubic) half car: the same equations and the same integration scheme
//! as the generic [`Simulator`](rigloop_plant::Simulator) on the `half-car` preset, written out with a
//! `[f64; 8]` state and no model machinery. It is the baseline of the `rk4` criterion bench (how
//! much the generic kernel costs over code written for one model) and a cross-check of the generic
//! kernel's equations (`plant/tests/reference_rk4.rs`). Not used by rigloop's runs.

use std::collections::BTreeMap;

/// thesis-4dof-nl's cubic stiffness overrides of the `half-car` preset: the cubic half car the
/// benches time and the tests cross-check.
pub fn thesis_cubic_half_car() -> BTreeMap<String, f64> {
    [
        ("k1", 4600.0),
        ("k2", 5000.0),
        ("k3", 55000.0),
        ("k4", 55000.0),
        ("k1_3", 27600.0),
        ("k2_3", 30000.0),
        ("k3_3", 330000.0),
        ("k4_3", 330000.0),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect()
}

/// A deterministic force sequence of `n` samples with `channels` interleaved, amplitude `a`:
/// the drive of the RK4 benches and timings.
pub fn bench_forces(n: usize, channels: usize, a: f64) -> Vec<f64> {
    (0..n * channels).map(|i| a * (((i * 7919) % 201) as f64 / 100.0 - 1.0)).collect()
}

/// Parameters of the half car (the `half-car` preset's names, `docs/thesis-cases.md`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HalfCarParams {
    /// Body mass `Ma`.
    pub ma: f64,
    /// Pitch inertia `I`.
    pub i: f64,
    /// Front and rear lever arms `l1`, `l2`.
    pub l: [f64; 2],
    /// Wheel masses `m1`, `m2`.
    pub m: [f64; 2],
    /// Linear stiffness `k1..k4` (two suspensions, two tyres).
    pub k: [f64; 4],
    /// Cubic stiffness `k1_3..k4_3`.
    pub k3: [f64; 4],
    /// Damping `c1..c4`.
    pub c: [f64; 4],
}

impl HalfCarParams {
    /// The `half-car` preset's defaults with `overrides` applied (unknown names are ignored:
    /// this is a bench and test helper, the preset builder validates names).
    pub fn preset(overrides: &BTreeMap<String, f64>) -> HalfCarParams {
        let defaults = rigloop_plant::presets::default_params("half-car").unwrap_or_default();
        let g = |name: &str| {
            overrides
                .get(name)
                .copied()
                .or_else(|| defaults.iter().find(|(n, _)| *n == name).map(|(_, v)| *v))
                .unwrap_or(0.0)
        };
        HalfCarParams {
            ma: g("Ma"),
            i: g("I"),
            l: [g("l1"), g("l2")],
            m: [g("m1"), g("m2")],
            k: [g("k1"), g("k2"), g("k3"), g("k4")],
            k3: [g("k1_3"), g("k2_3"), g("k3_3"), g("k4_3")],
            c: [g("c1"), g("c2"), g("c3"), g("c4")],
        }
    }
}

/// The hand-written integrator: state `[z1, z2, z3, z4, z1', z2', z3', z4']`, inputs the two
/// wheel forces `fa`, `fb`, outputs the four coordinates. Sample `n` of the drive acts at
/// `t = n dt`, the first sample after [`reset`](Self::reset) is the rest state, stages 2 and 3 see
/// the midpoint force: exactly the generic simulator's scheme.
#[derive(Debug, Clone)]
pub struct HalfCarRk4 {
    p: HalfCarParams,
    /// `1 / [Ma, I, m1, m2]`: a multiply per stage instead of a division.
    inv_m: [f64; 4],
    dt: f64,
    x: [f64; 8],
    u0: [f64; 2],
    has_prev: bool,
}

impl HalfCarRk4 {
    /// At rest, for step `dt`.
    pub fn new(p: HalfCarParams, dt: f64) -> HalfCarRk4 {
        let inv_m = [1.0 / p.ma, 1.0 / p.i, 1.0 / p.m[0], 1.0 / p.m[1]];
        HalfCarRk4 { p, inv_m, dt, x: [0.0; 8], u0: [0.0; 2], has_prev: false }
    }

    /// Back to rest with no previous input sample.
    pub fn reset(&mut self) {
        self.x = [0.0; 8];
        self.u0 = [0.0; 2];
        self.has_prev = false;
    }

    /// The state derivative under wheel forces `u`.
    #[inline(always)]
    fn deriv(&self, x: &[f64; 8], u: &[f64; 2]) -> [f64; 8] {
        let p = &self.p;
        let [z1, z2, z3, z4, v1, v2, v3, v4] = *x;
        // Deflections and rates of the front and rear suspensions and the two tyres.
        let d = [z1 - p.l[0] * z2 - z3, z1 + p.l[1] * z2 - z4, z3, z4];
        let dv = [v1 - p.l[0] * v2 - v3, v1 + p.l[1] * v2 - v4, v3, v4];
        let mut f = [0.0; 4];
        for e in 0..4 {
            f[e] = p.k[e] * d[e] + p.k3[e] * d[e] * d[e] * d[e] + p.c[e] * dv[e];
        }
        [
            v1,
            v2,
            v3,
            v4,
            (-f[0] - f[1]) * self.inv_m[0],
            (p.l[0] * f[0] - p.l[1] * f[1]) * self.inv_m[1],
            (f[0] - f[2] - u[0]) * self.inv_m[2],
            (f[1] - f[3] - u[1]) * self.inv_m[3],
        ]
    }

    #[inline(always)]
    fn step(&mut self, u1: &[f64; 2]) {
        let h = self.dt;
        let x = self.x;
        let um = [0.5 * (self.u0[0] + u1[0]), 0.5 * (self.u0[1] + u1[1])];
        let axpy = |a: f64, k: &[f64; 8]| -> [f64; 8] { std::array::from_fn(|i| x[i] + a * k[i]) };
        let k1 = self.deriv(&x, &self.u0);
        let k2 = self.deriv(&axpy(0.5 * h, &k1), &um);
        let k3 = self.deriv(&axpy(0.5 * h, &k2), &um);
        let k4 = self.deriv(&axpy(h, &k3), u1);
        let h6 = h / 6.0;
        self.x = std::array::from_fn(|i| x[i] + h6 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
    }

    /// Integrates one block: `drive` holds `[fa, fb]` pairs, `response` receives
    /// `[z1, z2, z3, z4]` per sample (lengths must match; extra values are ignored).
    pub fn run_block(&mut self, drive: &[f64], response: &mut [f64]) {
        for (u, y) in drive.chunks_exact(2).zip(response.chunks_exact_mut(4)) {
            let u1 = [u[0], u[1]];
            if self.has_prev {
                self.step(&u1);
            }
            self.u0 = u1;
            self.has_prev = true;
            y.copy_from_slice(&self.x[..4]);
        }
    }
}
