//! The deterministic fixed-step integrator: classic RK4 with the step equal to the sample
//! interval, inputs interpolated linearly between samples (stages 2 and 3 at the midpoint).
//! Sample `n` of the drive acts at `t = n dt`; response sample `n` is the state at `t = n dt`.
//! The per-sample path allocates nothing, and a block split never changes a result.

use crate::model::Model;

/// The state grew without bound (or became non-finite) while integrating.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("the plant state became non-finite or unbounded at sample {sample} of the play")]
pub struct Diverged {
    /// Sample index (since the last reset) where it was detected.
    pub sample: u64,
}

/// A state magnitude past which the plant is taken to have diverged.
const BLOW_UP: f64 = 1.0e100;

/// A compiled model ready to integrate: sparse couplings, preallocated stage buffers.
#[derive(Debug, Clone)]
pub struct Simulator {
    n: usize,
    n_in: usize,
    n_out: usize,
    dt: f64,
    inv_mass: Vec<f64>,
    // Elements in compressed form: entries el_start[e]..el_start[e+1] of (el_idx, el_coef).
    el_start: Vec<usize>,
    el_idx: Vec<usize>,
    el_coef: Vec<f64>,
    k: Vec<f64>,
    k3: Vec<f64>,
    c: Vec<f64>,
    // Dense input matrix, row per input (n_in x n), and output matrix (n_out x n).
    b: Vec<f64>,
    s: Vec<f64>,
    // State and scratch.
    q: Vec<f64>,
    v: Vec<f64>,
    g0: Vec<f64>,
    g1: Vec<f64>,
    gm: Vec<f64>,
    qs: Vec<f64>,
    vs: Vec<f64>,
    kv: Vec<f64>,
    aq: Vec<f64>,
    av: Vec<f64>,
    has_prev: bool,
    samples: u64,
}

impl Simulator {
    /// Compiles `model` for step `dt` (the step check is [`crate::stability::check_step`]).
    pub fn new(model: &Model, dt: f64) -> Simulator {
        let n = model.n_dofs();
        let mut el_start = vec![0];
        let mut el_idx = Vec::new();
        let mut el_coef = Vec::new();
        for e in &model.elements {
            for (i, a) in e.coupling.iter().enumerate() {
                if *a != 0.0 {
                    el_idx.push(i);
                    el_coef.push(*a);
                }
            }
            el_start.push(el_idx.len());
        }
        let b = model.inputs.iter().flat_map(|i| i.vector.iter().copied()).collect();
        let s = model.outputs.iter().flat_map(|o| o.vector.iter().copied()).collect();
        Simulator {
            n,
            n_in: model.n_inputs(),
            n_out: model.n_outputs(),
            dt,
            inv_mass: model.mass.iter().map(|m| 1.0 / m).collect(),
            el_start,
            el_idx,
            el_coef,
            k: model.elements.iter().map(|e| e.k).collect(),
            k3: model.elements.iter().map(|e| e.k_cubic).collect(),
            c: model.elements.iter().map(|e| e.c).collect(),
            b,
            s,
            q: vec![0.0; n],
            v: vec![0.0; n],
            g0: vec![0.0; n],
            g1: vec![0.0; n],
            gm: vec![0.0; n],
            qs: vec![0.0; n],
            vs: vec![0.0; n],
            kv: vec![0.0; n],
            aq: vec![0.0; n],
            av: vec![0.0; n],
            has_prev: false,
            samples: 0,
        }
    }

    /// Number of drive channels per sample.
    pub fn n_inputs(&self) -> usize {
        self.n_in
    }

    /// Number of response channels per sample.
    pub fn n_outputs(&self) -> usize {
        self.n_out
    }

    /// The step (= sample interval).
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Back to rest: zero state, no previous input sample.
    pub fn reset(&mut self) {
        self.q.iter_mut().for_each(|x| *x = 0.0);
        self.v.iter_mut().for_each(|x| *x = 0.0);
        self.has_prev = false;
        self.samples = 0;
    }

    /// Generalised positions (for tests and diagnostics).
    pub fn positions(&self) -> &[f64] {
        &self.q
    }

    /// Generalised velocities.
    pub fn velocities(&self) -> &[f64] {
        &self.v
    }

    /// Sets the state (free-response tests start from a displaced state).
    pub fn set_state(&mut self, q: &[f64], v: &[f64]) {
        self.q.copy_from_slice(q);
        self.v.copy_from_slice(v);
    }

    /// Integrates one block: `drive` holds samples with `n_inputs` channels interleaved,
    /// `response` receives as many samples with `n_outputs` channels interleaved. Blocks of a play
    /// are fed back to back; the first sample after [`reset`](Self::reset) is the rest state.
    pub fn run_block(&mut self, drive: &[f64], response: &mut [f64]) -> Result<(), Diverged> {
        let n_in = self.n_in;
        let n_out = self.n_out;
        debug_assert_eq!(drive.len() / n_in, response.len() / n_out);
        for (u, y) in drive.chunks_exact(n_in).zip(response.chunks_exact_mut(n_out)) {
            self.input_forces(u);
            if self.has_prev {
                self.step();
            }
            std::mem::swap(&mut self.g0, &mut self.g1);
            self.has_prev = true;
            self.samples += 1;
            for (i, yi) in y.iter_mut().enumerate() {
                let s = &self.s[i * self.n..(i + 1) * self.n];
                *yi = s.iter().zip(&self.q).map(|(a, b)| a * b).sum();
            }
        }
        let bad = self.q.iter().chain(&self.v).any(|x| !x.is_finite() || x.abs() >= BLOW_UP);
        if bad {
            return Err(Diverged { sample: self.samples });
        }
        Ok(())
    }

    /// Writes `B u` into `g1` (the forces at the end of the coming step).
    #[inline]
    fn input_forces(&mut self, u: &[f64]) {
        let n = self.n;
        self.g1.iter_mut().for_each(|x| *x = 0.0);
        for (j, uj) in u.iter().enumerate() {
            let b = &self.b[j * n..(j + 1) * n];
            for (g, bj) in self.g1.iter_mut().zip(b) {
                *g += bj * uj;
            }
        }
    }

    /// One RK4 step from the previous sample (forces `g0`) to the current one (forces `g1`).
    #[inline]
    fn step(&mut self) {
        let h = self.dt;
        for i in 0..self.n {
            self.gm[i] = 0.5 * (self.g0[i] + self.g1[i]);
        }
        // Stage 1 at (q, v) with g0.
        accel(self, Stage::Start);
        for i in 0..self.n {
            self.aq[i] = self.v[i];
            self.av[i] = self.kv[i];
            self.qs[i] = self.q[i] + 0.5 * h * self.v[i];
            self.vs[i] = self.v[i] + 0.5 * h * self.kv[i];
        }
        // Stage 2 at the midpoint with gm.
        accel(self, Stage::Mid);
        for i in 0..self.n {
            let k2q = self.vs[i];
            self.aq[i] += 2.0 * k2q;
            self.av[i] += 2.0 * self.kv[i];
            self.qs[i] = self.q[i] + 0.5 * h * k2q;
            self.vs[i] = self.v[i] + 0.5 * h * self.kv[i];
        }
        // Stage 3 at the midpoint with gm.
        accel(self, Stage::Mid);
        for i in 0..self.n {
            let k3q = self.vs[i];
            self.aq[i] += 2.0 * k3q;
            self.av[i] += 2.0 * self.kv[i];
            self.qs[i] = self.q[i] + h * k3q;
            self.vs[i] = self.v[i] + h * self.kv[i];
        }
        // Stage 4 at the end with g1.
        accel(self, Stage::End);
        let h6 = h / 6.0;
        for i in 0..self.n {
            self.aq[i] += self.vs[i];
            self.av[i] += self.kv[i];
            self.q[i] += h6 * self.aq[i];
            self.v[i] += h6 * self.av[i];
        }
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Stage {
    Start,
    Mid,
    End,
}

/// Accelerations into `kv`: at (q, v) for `Start`, at (qs, vs) otherwise.
#[inline(always)]
fn accel(s: &mut Simulator, stage: Stage) {
    let (q, v, g) = match stage {
        Stage::Start => (&s.q, &s.v, &s.g0),
        Stage::Mid => (&s.qs, &s.vs, &s.gm),
        Stage::End => (&s.qs, &s.vs, &s.g1),
    };
    s.kv.copy_from_slice(g);
    for e in 0..s.k.len() {
        let (a, b) = (s.el_start[e], s.el_start[e + 1]);
        let idx = &s.el_idx[a..b];
        let coef = &s.el_coef[a..b];
        let mut d = 0.0;
        let mut dv = 0.0;
        for (&i, &c) in idx.iter().zip(coef) {
            d += c * q[i];
            dv += c * v[i];
        }
        let f = s.k[e] * d + s.k3[e] * d * d * d + s.c[e] * dv;
        for (&i, &c) in idx.iter().zip(coef) {
            s.kv[i] -= c * f;
        }
    }
    for (a, im) in s.kv.iter_mut().zip(&s.inv_mass) {
        *a *= im;
    }
}
