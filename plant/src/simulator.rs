//! The deterministic fixed-step integrator: classic RK4 with the step equal to the sample
//! interval, inputs interpolated linearly between samples (stages 2 and 3 at the midpoint).
//! Sample `n` of the drive acts at `t = n dt`; response sample `n` is the state at `t = n dt`.
//! The per-sample path allocates nothing, and a block split never changes a result.

// Index loops over the fixed-size kernel arrays read like the equations and vectorise well.
#![allow(clippy::needless_range_loop)]

use crate::model::Model;
use crate::pattern::{FullCar, HalfCar, Pattern, PatternKernel, QuarterCar, Sdof};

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

/// Kernels for more coordinates than this visit only the non-zero couplings (sparse rows);
/// smaller ones run dense fixed-size loops, which measured faster there (`BENCHMARKS.md`).
const SPARSE_FROM: usize = 4;

/// A non-zero entry of a coupling, input or selection vector: its index and value.
#[derive(Debug, Clone, Copy)]
struct Entry {
    i: usize,
    a: f64,
}

/// Rows of non-zero entries, each in increasing index order: row `r` is
/// `entries[start[r]..start[r + 1]]`. Built once with the kernel, so the per-sample path visits
/// only the couplings that exist.
#[derive(Debug, Clone, Default)]
struct SparseRows {
    entries: Vec<Entry>,
    start: Vec<usize>,
}

impl SparseRows {
    /// The non-zero entries of `rows` (each row indexed by position).
    fn from_rows<'a>(rows: impl IntoIterator<Item = &'a [f64]>) -> SparseRows {
        let mut r = SparseRows { entries: Vec::new(), start: vec![0] };
        for row in rows {
            r.entries.extend(row.iter().enumerate().filter(|(_, a)| **a != 0.0).map(|(i, &a)| Entry { i, a }));
            r.start.push(r.entries.len());
        }
        r
    }

    /// The transpose: row `c` lists, in increasing row order, the rows with a non-zero entry in
    /// column `c` (for `cols` columns).
    fn transpose(&self, cols: usize) -> SparseRows {
        let mut t = SparseRows { entries: Vec::new(), start: vec![0] };
        for c in 0..cols {
            for r in 0..self.start.len() - 1 {
                if let Some(e) = self.row(r).iter().find(|e| e.i == c) {
                    t.entries.push(Entry { i: r, a: e.a });
                }
            }
            t.start.push(t.entries.len());
        }
        t
    }

    #[inline(always)]
    fn row(&self, r: usize) -> &[Entry] {
        &self.entries[self.start[r]..self.start[r + 1]]
    }

    fn len(&self) -> usize {
        self.start.len() - 1
    }
}

/// The stiffness and damping of one spring-damper element.
#[derive(Debug, Clone)]
struct El {
    k: f64,
    k3: f64,
    c: f64,
}

/// The integrator for models of at most `N` coordinates; unused coordinates are padded with unit
/// mass and no coupling, so they stay exactly zero. Fixed-size state arrays keep the per-sample
/// path free of allocation.
///
/// Couplings, input and selection vectors are kept sparse (non-zero entries only, in index
/// order): every sum visits its non-zero terms in the same order as the dense sum over all
/// coordinates would, and skips only products with an exact zero factor. For a finite state such
/// a product is `+-0`, and adding it never changes a sum that started at `+0` (no partial sum is
/// ever `-0`), so the results are bit-identical to the dense kernel's.
#[derive(Debug, Clone)]
struct Kernel<const N: usize> {
    n: usize,
    dt: f64,
    inv_mass: [f64; N],
    elements: Vec<El>,
    /// Per element: its coupling's non-zero entries over the coordinates.
    couplings: SparseRows,
    /// Per coordinate: the elements acting on it, in element order, with the coupling entry.
    acting: SparseRows,
    /// Per input: its vector's non-zero entries.
    b: SparseRows,
    /// Per output: its selection vector's non-zero entries.
    s: SparseRows,
    /// Element forces of the stage being evaluated (scratch, one per element).
    fe: Vec<f64>,
    /// Dense form of the same vectors (padded to `N`): couplings per element, inputs, outputs.
    dense_a: Vec<[f64; N]>,
    dense_b: Vec<[f64; N]>,
    dense_s: Vec<[f64; N]>,
    /// Whether the sparse rows are used (larger models) or the dense arrays (small ones, where
    /// fully unrolled fixed-size loops beat index lists); both give the same bits.
    sparse: bool,
    q: [f64; N],
    v: [f64; N],
    g0: [f64; N],
    has_prev: bool,
    samples: u64,
}

impl<const N: usize> Kernel<N> {
    fn new(model: &Model, dt: f64) -> Self {
        let n = model.n_dofs();
        let mut inv_mass = [1.0; N];
        for (im, m) in inv_mass.iter_mut().zip(&model.mass) {
            *im = 1.0 / m;
        }
        let couplings = SparseRows::from_rows(model.elements.iter().map(|e| e.coupling.as_slice()));
        let pad = |v: &[f64]| {
            let mut a = [0.0; N];
            a[..n].copy_from_slice(v);
            a
        };
        Kernel {
            dense_a: model.elements.iter().map(|e| pad(&e.coupling)).collect(),
            dense_b: model.inputs.iter().map(|i| pad(&i.vector)).collect(),
            dense_s: model.outputs.iter().map(|o| pad(&o.vector)).collect(),
            sparse: N > SPARSE_FROM,
            n,
            dt,
            inv_mass,
            elements: model.elements.iter().map(|e| El { k: e.k, k3: e.k_cubic, c: e.c }).collect(),
            acting: couplings.transpose(n),
            couplings,
            b: SparseRows::from_rows(model.inputs.iter().map(|i| i.vector.as_slice())),
            s: SparseRows::from_rows(model.outputs.iter().map(|o| o.vector.as_slice())),
            fe: vec![0.0; model.elements.len()],
            q: [0.0; N],
            v: [0.0; N],
            g0: [0.0; N],
            has_prev: false,
            samples: 0,
        }
    }

    /// Generalised accelerations at (q, v) under input forces g; `fe` is scratch for the
    /// element forces. The forces are applied per coordinate in element order, exactly the
    /// order of the dense `for e { for i { f[i] -= a_e[i] * fe } }`.
    #[inline(always)]
    fn accel<const SPARSE: bool>(&self, q: &[f64; N], v: &[f64; N], g: &[f64; N], fe: &mut [f64]) -> [f64; N] {
        if !SPARSE {
            return self.accel_dense(q, v, g);
        }
        for (e, (el, f_e)) in self.elements.iter().zip(fe.iter_mut()).enumerate() {
            let mut d = 0.0;
            let mut dv = 0.0;
            for c in self.couplings.row(e) {
                d += c.a * q[c.i];
                dv += c.a * v[c.i];
            }
            *f_e = el.k * d + el.k3 * d * d * d + el.c * dv;
        }
        let mut f = *g;
        for i in 0..self.n {
            let mut fi = f[i];
            for c in self.acting.row(i) {
                fi -= c.a * fe[c.i];
            }
            f[i] = fi;
        }
        for i in 0..N {
            f[i] *= self.inv_mass[i];
        }
        f
    }

    /// [`accel`](Self::accel) over the dense padded couplings (the same sums with the zero
    /// terms included).
    #[inline(always)]
    fn accel_dense(&self, q: &[f64; N], v: &[f64; N], g: &[f64; N]) -> [f64; N] {
        let mut f = *g;
        for (el, a) in self.elements.iter().zip(&self.dense_a) {
            let mut d = 0.0;
            let mut dv = 0.0;
            for i in 0..N {
                d += a[i] * q[i];
                dv += a[i] * v[i];
            }
            let fe = el.k * d + el.k3 * d * d * d + el.c * dv;
            for i in 0..N {
                f[i] -= a[i] * fe;
            }
        }
        for i in 0..N {
            f[i] *= self.inv_mass[i];
        }
        f
    }

    /// One RK4 step from forces g0 (previous sample) to g1 (this sample), midpoint in between.
    #[inline(always)]
    fn step<const SPARSE: bool>(&mut self, g1: &[f64; N], fe: &mut [f64]) {
        let g0 = self.g0;
        let (q, v) = rk4_step(
            &self.q,
            &self.v,
            &g0,
            g1,
            self.dt,
            #[inline(always)]
            |q, v, g| self.accel::<SPARSE>(q, v, g, fe),
        );
        (self.q, self.v) = (q, v);
    }

    fn run_block(&mut self, drive: &[f64], response: &mut [f64]) -> Result<(), Diverged> {
        if self.sparse {
            self.run_samples::<true>(drive, response);
        } else {
            self.run_samples::<false>(drive, response);
        }
        if blown_up(&self.q, &self.v) {
            return Err(Diverged { sample: self.samples });
        }
        Ok(())
    }

    #[inline(always)]
    fn run_samples<const SPARSE: bool>(&mut self, drive: &[f64], response: &mut [f64]) {
        let (n_in, n_out) = (self.b.len(), self.s.len());
        // The scratch leaves `self` for the block so that `step` may borrow both (a move, no
        // allocation).
        let mut fe = std::mem::take(&mut self.fe);
        for (u, y) in drive.chunks_exact(n_in).zip(response.chunks_exact_mut(n_out)) {
            let mut g1 = [0.0; N];
            if SPARSE {
                for (j, uj) in u.iter().enumerate() {
                    for b in self.b.row(j) {
                        g1[b.i] += b.a * uj;
                    }
                }
            } else {
                for (bj, uj) in self.dense_b.iter().zip(u) {
                    for i in 0..N {
                        g1[i] += bj[i] * uj;
                    }
                }
            }
            if self.has_prev {
                self.step::<SPARSE>(&g1, &mut fe);
            }
            self.g0 = g1;
            self.has_prev = true;
            self.samples += 1;
            for (o, yi) in y.iter_mut().enumerate() {
                let mut acc = 0.0;
                if SPARSE {
                    for s in self.s.row(o) {
                        acc += s.a * self.q[s.i];
                    }
                } else {
                    let si = &self.dense_s[o];
                    for i in 0..N {
                        acc += si[i] * self.q[i];
                    }
                }
                *yi = acc;
            }
        }
        self.fe = fe;
    }

    fn dofs(&self) -> usize {
        self.n
    }

    fn reset(&mut self) {
        self.q = [0.0; N];
        self.v = [0.0; N];
        self.g0 = [0.0; N];
        self.has_prev = false;
        self.samples = 0;
    }
}

macro_rules! engines {
    (
        general: $($variant:ident = $n:literal),*;
        patterns: $($pvariant:ident = $pat:ident<$pn:literal, $pe:literal, $pi:literal, $po:literal>),* $(,)?
    ) => {
        /// The kernel compiled for the model: a pattern kernel when the model's structure fits
        /// one, otherwise the general kernel sized for it (smallest supported size that holds its
        /// coordinates).
        #[derive(Debug, Clone)]
        enum Engine {
            $($variant(Box<Kernel<$n>>),)*
            $($pvariant(Box<PatternKernel<$pat, $pn, $pe, $pi, $po>>),)*
        }

        impl Engine {
            fn new(model: &Model, dt: f64) -> Engine {
                $(if let Some(k) = PatternKernel::<$pat, $pn, $pe, $pi, $po>::try_new(model, dt) {
                    return Engine::$pvariant(Box::new(k));
                })*
                Engine::general(model, dt)
            }

            fn general(model: &Model, dt: f64) -> Engine {
                let n = model.n_dofs();
                $(if n <= $n { return Engine::$variant(Box::new(Kernel::<$n>::new(model, dt))); })*
                panic!("models are validated to at most 64 coordinates, this one has {n}")
            }

            fn name(&self) -> &'static str {
                match self {
                    $(Engine::$variant(_) => "general",)*
                    $(Engine::$pvariant(_) => <$pat as Pattern<$pn, $pe, $pi, $po>>::NAME,)*
                }
            }
        }

        macro_rules! with_kernel {
            ($e:expr, $k:ident => $body:expr) => {
                match $e { $(Engine::$variant($k) => $body,)* $(Engine::$pvariant($k) => $body,)* }
            };
        }
    };
}

engines!(
    general: D1 = 1, D2 = 2, D3 = 3, D4 = 4, D5 = 5, D6 = 6, D7 = 7, D8 = 8, D16 = 16, D32 = 32, D64 = 64;
    patterns: PSdof = Sdof<1, 1, 1, 1>, PQuarter = QuarterCar<2, 2, 1, 2>, PHalf = HalfCar<4, 4, 2, 4>,
        PFull = FullCar<7, 8, 4, 8>,
);

/// A compiled model ready to integrate: a kernel generated for the model's coupling pattern
/// when it has the structure of a built-in preset (`pattern.rs`), otherwise the general
/// fixed-size kernel chosen by the model's size. Both give the same bits.
#[derive(Debug, Clone)]
pub struct Simulator {
    engine: Engine,
    n_in: usize,
    n_out: usize,
    dt: f64,
}

impl Simulator {
    /// Compiles `model` (validated, at most 64 coordinates) for step `dt`; the step check is
    /// [`crate::stability::check_step`].
    pub fn new(model: &Model, dt: f64) -> Simulator {
        Simulator { engine: Engine::new(model, dt), n_in: model.n_inputs(), n_out: model.n_outputs(), dt }
    }

    /// Compiles `model` for the general kernel only, whatever its structure: the fallback every
    /// model can use, for benches and cross-checks of the pattern kernels (same bits).
    pub fn general(model: &Model, dt: f64) -> Simulator {
        Simulator { engine: Engine::general(model, dt), n_in: model.n_inputs(), n_out: model.n_outputs(), dt }
    }

    /// Which kernel runs the model: the name of its coupling pattern (one of
    /// [`crate::pattern::PATTERNS`]) or `"general"`.
    pub fn kernel(&self) -> &'static str {
        self.engine.name()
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
        with_kernel!(&mut self.engine, k => k.reset())
    }

    /// Generalised positions (for tests and diagnostics).
    pub fn positions(&self) -> &[f64] {
        with_kernel!(&self.engine, k => &k.q[..k.dofs()])
    }

    /// Generalised velocities.
    pub fn velocities(&self) -> &[f64] {
        with_kernel!(&self.engine, k => &k.v[..k.dofs()])
    }

    /// Sets the state (free-response tests start from a displaced state).
    pub fn set_state(&mut self, q: &[f64], v: &[f64]) {
        with_kernel!(&mut self.engine, k => {
            let n = k.dofs();
            k.q[..n].copy_from_slice(q);
            k.v[..n].copy_from_slice(v);
        })
    }

    /// Integrates one block: `drive` holds samples with `n_inputs` channels interleaved,
    /// `response` receives as many samples with `n_outputs` channels interleaved. Blocks of a play
    /// are fed back to back; the first sample after [`reset`](Self::reset) is the rest state.
    pub fn run_block(&mut self, drive: &[f64], response: &mut [f64]) -> Result<(), Diverged> {
        debug_assert_eq!(drive.len() / self.n_in, response.len() / self.n_out);
        with_kernel!(&mut self.engine, k => k.run_block(drive, response))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::presets;
    use std::collections::BTreeMap;

    /// Runs `model` in a general kernel of `N` coordinates with the sparse rows forced on or off;
    /// the response, then the padded state.
    fn run<const N: usize>(model: &Model, sparse: bool, drive: &[f64]) -> Vec<f64> {
        let mut k = Kernel::<N>::new(model, 0.001);
        k.sparse = sparse;
        let mut out = vec![0.0; drive.len() / model.n_inputs() * model.n_outputs()];
        k.run_block(drive, &mut out).unwrap();
        out.extend_from_slice(&k.q);
        out.extend_from_slice(&k.v);
        out
    }

    /// Runs `sim` from rest over `drive` in blocks of 37 samples; the response, then the state.
    fn run_sim(sim: &mut Simulator, drive: &[f64]) -> Vec<f64> {
        let (n_in, n_out) = (sim.n_inputs(), sim.n_outputs());
        let mut out = vec![0.0; drive.len() / n_in * n_out];
        sim.reset();
        for (d, y) in drive.chunks(37 * n_in).zip(out.chunks_mut(37 * n_out)) {
            sim.run_block(d, y).unwrap();
        }
        out.extend_from_slice(sim.positions());
        out.extend_from_slice(sim.velocities());
        out
    }

    fn same_bits(a: &[f64], b: &[f64]) -> bool {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
    }

    /// A deterministic broadband drive of `samples` samples, zero at first (the rest state and
    /// its signed zeros are part of what is compared).
    fn drive(samples: usize, n_in: usize) -> Vec<f64> {
        (0..samples * n_in)
            .map(|i| if i < 20 * n_in { 0.0 } else { 800.0 * ((i as f64) * 0.013).sin() * ((i % 5) as f64 - 2.0) })
            .collect()
    }

    /// Every preset linear and with every cubic term on (30 times the linear stiffness).
    fn preset_models() -> Vec<(String, Model)> {
        let mut models = Vec::new();
        for preset in presets::PRESETS {
            let defaults = presets::default_params(preset).unwrap();
            let cubic: BTreeMap<String, f64> = defaults
                .iter()
                .filter_map(|(name, _)| name.strip_suffix("_3").map(|base| (name, base)))
                .map(|(name, base)| (name.to_string(), 30.0 * defaults.iter().find(|(n, _)| *n == base).unwrap().1))
                .collect();
            assert!(!cubic.is_empty(), "{preset} has no cubic term");
            models.push((preset.to_string(), presets::build(preset, &BTreeMap::new()).unwrap()));
            models.push((format!("{preset} cubic"), presets::build(preset, &cubic).unwrap()));
        }
        models
    }

    #[test]
    fn every_kernel_gives_the_same_bits_on_every_preset() {
        for (label, model) in preset_models() {
            let n_out = model.n_outputs();
            let d = drive(3000, model.n_inputs());
            let dense = run::<8>(&model, false, &d);
            let sparse = run::<8>(&model, true, &d);
            let response = dense.len() - 16;
            assert!(dense[..response].iter().any(|x| *x != 0.0), "{label}: nothing moved");
            assert!(same_bits(&dense, &sparse), "{label}: sparse rows changed a result");
            // The padded size does not matter either.
            assert!(same_bits(&run::<16>(&model, true, &d)[..response], &dense[..response]), "{label}");

            // The kernel generated for the preset's pattern, and the general one behind
            // `Simulator`, blocks of 37 samples: the same bits, state included.
            let mut fast = Simulator::new(&model, 0.001);
            let preset = label.split(' ').next().unwrap();
            assert_eq!(fast.kernel(), preset, "{label}: no pattern kernel");
            let mut general = Simulator::general(&model, 0.001);
            assert_eq!(general.kernel(), "general");
            let fast = run_sim(&mut fast, &d);
            let general = run_sim(&mut general, &d);
            let n = model.n_dofs();
            let dense_state: Vec<f64> =
                dense[response..response + n].iter().chain(&dense[response + 8..][..n]).copied().collect();
            assert!(same_bits(&fast[..response], &dense[..response]), "{label}: pattern kernel response differs");
            assert!(same_bits(&fast[response..], &dense_state), "{label}: pattern kernel state differs");
            assert!(same_bits(&fast, &general), "{label}: pattern and general simulators differ");
            assert_eq!(fast.len(), 3000 * n_out + 2 * n);
        }
    }

    #[test]
    fn the_kernel_follows_the_structure_not_the_preset_name() {
        // The half car spelled out as a custom model with other values (a lever arm of exactly
        // one included: a run-time value may be anything) runs on the half-car pattern.
        let mut model = presets::build("half-car", &BTreeMap::new()).unwrap();
        model.dofs = ["a", "b", "c", "d"].iter().map(|s| s.to_string()).collect();
        model.elements[0].coupling[1] = -1.0;
        model.elements[1].coupling[1] = 0.7;
        model.elements[2].k_cubic = 5.0e6;
        model.mass = vec![900.0, 1100.0, 55.0, 35.0];
        for e in &mut model.elements {
            e.name = format!("my_{}", e.name);
        }
        model.validate().unwrap();
        let d = drive(2000, 2);
        let mut fast = Simulator::new(&model, 0.001);
        assert_eq!(fast.kernel(), "half-car");
        let mut general = Simulator::general(&model, 0.001);
        assert!(same_bits(&run_sim(&mut fast, &d), &run_sim(&mut general, &d)));

        // One more coupling entry where the pattern has an exact zero, or a unit entry that is
        // not one: the general kernel.
        for (e, i, x) in [(2, 0, 0.01), (0, 0, 1.5), (3, 3, -1.0)] {
            let mut other = model.clone();
            other.elements[e].coupling[i] = x;
            other.validate().unwrap();
            assert_eq!(Simulator::new(&other, 0.001).kernel(), "general", "element {e} entry {i} = {x}");
        }
        let mut other = model.clone();
        other.outputs.pop();
        assert_eq!(Simulator::new(&other, 0.001).kernel(), "general", "three outputs");
    }

    #[test]
    fn a_scenario_that_spells_out_a_preset_runs_on_its_pattern_kernel() {
        // docs/scenario.md's quarter car written as a custom model.
        let text = r#"
            [model]
            dofs = ["z", "zu"]
            mass = [240.0, 36.0]
            [[model.element]]
            name = "ks"
            coupling = [1.0, -1.0]
            k = 42000.0
            c = 980.0
            [[model.element]]
            name = "kt"
            coupling = [0.0, 1.0]
            k = 320000.0
            [[model.input]]
            name = "f"
            vector = [0.0, -1.0]
            [[model.output]]
            name = "z"
            vector = [1.0, 0.0]
            [[model.output]]
            name = "zu"
            vector = [0.0, 1.0]
        "#;
        let scenario = rigloop_scenario::scenario::Scenario::from_toml_str(text, "custom.toml", &[]).unwrap();
        let custom = Model::from_spec(&scenario.model).unwrap();
        let preset = presets::build("quarter-car", &BTreeMap::new()).unwrap();
        let d = drive(2000, 1);
        let mut sim = Simulator::new(&custom, 0.001);
        assert_eq!(sim.kernel(), "quarter-car");
        let custom_run = run_sim(&mut sim, &d);
        assert!(same_bits(&custom_run, &run_sim(&mut Simulator::new(&preset, 0.001), &d)));
        assert!(same_bits(&custom_run, &run_sim(&mut Simulator::general(&custom, 0.001), &d)));
    }
}
