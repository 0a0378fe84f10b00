//! The general kernel: any validated model of at most `N` coordinates, its couplings, inputs and
//! outputs as run-time vectors (dense fixed-size loops for small models, sparse rows for larger
//! ones), integrated with the shared RK4 scheme (`rk4.rs`). Models whose structure fits a
//! built-in pattern run on that pattern's kernel instead (`pattern.rs`); both give the same bits.

// Index loops over the fixed-size kernel arrays read like the equations and vectorise well.
#![allow(clippy::needless_range_loop)]

use crate::model::Model;
use crate::rk4::{rk4_step, Diverged, Rk4State};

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
pub(crate) struct Kernel<const N: usize> {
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
    pub(crate) sparse: bool,
    /// Where the integration stands.
    pub(crate) state: Rk4State<N>,
}

impl<const N: usize> Kernel<N> {
    pub(crate) fn new(model: &Model, dt: f64) -> Self {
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
            state: Rk4State::rest(),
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
        let g0 = self.state.g0;
        let (q, v) = rk4_step(
            &self.state.q,
            &self.state.v,
            &g0,
            g1,
            self.dt,
            #[inline(always)]
            |q, v, g| self.accel::<SPARSE>(q, v, g, fe),
        );
        (self.state.q, self.state.v) = (q, v);
    }

    pub(crate) fn run_block(&mut self, drive: &[f64], response: &mut [f64]) -> Result<(), Diverged> {
        if self.sparse {
            self.run_samples::<true>(drive, response);
        } else {
            self.run_samples::<false>(drive, response);
        }
        self.state.check()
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
            if self.state.has_prev {
                self.step::<SPARSE>(&g1, &mut fe);
            }
            self.state.took_sample(g1);
            for (o, yi) in y.iter_mut().enumerate() {
                let mut acc = 0.0;
                if SPARSE {
                    for s in self.s.row(o) {
                        acc += s.a * self.state.q[s.i];
                    }
                } else {
                    let si = &self.dense_s[o];
                    for i in 0..N {
                        acc += si[i] * self.state.q[i];
                    }
                }
                *yi = acc;
            }
        }
        self.fe = fe;
    }

    pub(crate) fn dofs(&self) -> usize {
        self.n
    }

    pub(crate) fn reset(&mut self) {
        self.state = Rk4State::rest();
    }
}
