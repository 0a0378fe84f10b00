//! Kernels compiled for a coupling pattern: which coordinates each element, input and output
//! touches, and which of those entries are exactly `1` or `-1`. A pattern is a set of constant
//! tables; the kernel reads them after inlining, so every index is a constant, every loop over
//! elements and coordinates unrolls into independent expressions and every entry of `0`, `1` or
//! `-1` costs nothing. Parameter values (stiffness, damping, masses, lever arms, the step) stay
//! run-time data read from the model.
//!
//! A model runs on a pattern kernel when its structure fits one of [`PATTERNS`] (the shapes of
//! the built-in presets); the choice looks at the model's vectors only, never at a preset's
//! name, so a scenario that spells out the same elements gets the same kernel. Any other model
//! runs on the general kernel (`general.rs`).
//!
//! Results are bit-identical to the general kernel's: every sum starts at `+0` like the dense one
//! and adds the same terms in the same order, a product with an entry `1` is the coordinate itself
//! and one with `-1` its negation (both exact), and only products with an exact-zero entry are left
//! out (for a finite state they are `+-0` and never change a sum that started at `+0`).

// Index loops over the pattern tables read like the equations and unroll fully.
#![allow(clippy::needless_range_loop)]

use crate::model::Model;
use crate::rk4::{rk4_step, Diverged, Rk4State};

/// What one entry of a coupling, input or selection vector is, as far as the code goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Coef {
    /// Exactly zero: the term is left out.
    Zero,
    /// Exactly one: the term is the coordinate itself.
    One,
    /// Exactly minus one: the term is the coordinate negated.
    MinusOne,
    /// Any value, read from the model at run time (zero, one and minus one included).
    Value,
}

impl Coef {
    /// Whether an entry of value `x` may run under this class (bit for bit as the dense sum).
    fn admits(self, x: f64) -> bool {
        match self {
            Coef::Zero => x == 0.0,
            Coef::One => x == 1.0,
            Coef::MinusOne => x == -1.0,
            Coef::Value => true,
        }
    }

    /// `acc + a x` as the dense sum forms it, with the product folded for `1` and `-1`
    /// (`acc + 1 x = acc + x`, `acc + (-1) x = acc - x` exactly) and left out for `0`.
    #[inline(always)]
    fn add(self, acc: f64, a: f64, x: f64) -> f64 {
        match self {
            Coef::Zero => acc,
            Coef::One => acc + x,
            Coef::MinusOne => acc - x,
            Coef::Value => acc + a * x,
        }
    }

    /// `acc - a x` as the dense force spread forms it (`f[i] -= a[i] * fe`).
    #[inline(always)]
    fn sub(self, acc: f64, a: f64, x: f64) -> f64 {
        match self {
            Coef::Zero => acc,
            Coef::One => acc - x,
            Coef::MinusOne => acc + x,
            Coef::Value => acc - a * x,
        }
    }
}

use Coef::{MinusOne as M, One as P, Value as V, Zero as Z};

/// A coupling pattern for models of `N` coordinates, `E` elements, `I` inputs and `O` outputs:
/// per element, input and output, the class of every entry of its vector.
pub(crate) trait Pattern<const N: usize, const E: usize, const I: usize, const O: usize> {
    /// A short name for diagnostics and benches (the preset whose shape it is).
    const NAME: &'static str;
    /// Element coupling vectors.
    const A: [[Coef; N]; E];
    /// Input vectors.
    const B: [[Coef; N]; I];
    /// Output selection vectors.
    const S: [[Coef; N]; O];

    /// Whether `model` has exactly this structure (sizes, and every entry admitted by its class).
    fn fits(model: &Model) -> bool {
        fn rows<const N: usize>(pat: &[[Coef; N]], vectors: &mut dyn ExactSizeIterator<Item = &[f64]>) -> bool {
            vectors.len() == pat.len()
                && vectors.zip(pat).all(|(v, p)| v.len() == N && v.iter().zip(p).all(|(x, c)| c.admits(*x)))
        }
        model.n_dofs() == N
            && rows(&Self::A, &mut model.elements.iter().map(|e| e.coupling.as_slice()))
            && rows(&Self::B, &mut model.inputs.iter().map(|i| i.vector.as_slice()))
            && rows(&Self::S, &mut model.outputs.iter().map(|o| o.vector.as_slice()))
    }
}

/// The `sdof` shape: one spring-damper on one coordinate, force on it, output it.
#[derive(Debug, Clone)]
pub(crate) struct Sdof;
impl Pattern<1, 1, 1, 1> for Sdof {
    const NAME: &'static str = "sdof";
    const A: [[Coef; 1]; 1] = [[P]];
    const B: [[Coef; 1]; 1] = [[P]];
    const S: [[Coef; 1]; 1] = [[P]];
}

/// The `quarter-car` shape: suspension between body and wheel, tyre under the wheel, force
/// on the wheel, both coordinates out.
#[derive(Debug, Clone)]
pub(crate) struct QuarterCar;
impl Pattern<2, 2, 1, 2> for QuarterCar {
    const NAME: &'static str = "quarter-car";
    const A: [[Coef; 2]; 2] = [[P, M], [Z, P]];
    const B: [[Coef; 2]; 1] = [[Z, M]];
    const S: [[Coef; 2]; 2] = [[P, Z], [Z, P]];
}

/// The `half-car` shape: bounce and pitch, two suspensions at lever arms, two tyres, forces on
/// the wheels, the four coordinates out.
#[derive(Debug, Clone)]
pub(crate) struct HalfCar;
impl Pattern<4, 4, 2, 4> for HalfCar {
    const NAME: &'static str = "half-car";
    const A: [[Coef; 4]; 4] = [[P, V, M, Z], [P, V, Z, M], [Z, Z, P, Z], [Z, Z, Z, P]];
    const B: [[Coef; 4]; 2] = [[Z, Z, M, Z], [Z, Z, Z, M]];
    const S: [[Coef; 4]; 4] = [[P, Z, Z, Z], [Z, P, Z, Z], [Z, Z, P, Z], [Z, Z, Z, P]];
}

/// The `full-car` shape: bounce, pitch, roll and four wheels; per corner a suspension from the
/// body corner to the wheel and a tyre; forces on the wheels; body corners and wheels out.
#[derive(Debug, Clone)]
pub(crate) struct FullCar;
impl Pattern<7, 8, 4, 8> for FullCar {
    const NAME: &'static str = "full-car";
    const A: [[Coef; 7]; 8] = [
        [P, V, V, M, Z, Z, Z],
        [Z, Z, Z, P, Z, Z, Z],
        [P, V, V, Z, M, Z, Z],
        [Z, Z, Z, Z, P, Z, Z],
        [P, V, V, Z, Z, M, Z],
        [Z, Z, Z, Z, Z, P, Z],
        [P, V, V, Z, Z, Z, M],
        [Z, Z, Z, Z, Z, Z, P],
    ];
    const B: [[Coef; 7]; 4] =
        [[Z, Z, Z, M, Z, Z, Z], [Z, Z, Z, Z, M, Z, Z], [Z, Z, Z, Z, Z, M, Z], [Z, Z, Z, Z, Z, Z, M]];
    const S: [[Coef; 7]; 8] = [
        [P, V, V, Z, Z, Z, Z],
        [P, V, V, Z, Z, Z, Z],
        [P, V, V, Z, Z, Z, Z],
        [P, V, V, Z, Z, Z, Z],
        [Z, Z, Z, P, Z, Z, Z],
        [Z, Z, Z, Z, P, Z, Z],
        [Z, Z, Z, Z, Z, P, Z],
        [Z, Z, Z, Z, Z, Z, P],
    ];
}

/// Names of the patterns a model is matched against, in the order they are tried.
pub const PATTERNS: &[&str] = &[Sdof::NAME, QuarterCar::NAME, HalfCar::NAME, FullCar::NAME];

/// The integrator for one pattern `T`: the general kernel's equations and scheme with the
/// pattern's tables as constants and the model's values in fixed arrays (struct of arrays: one
/// array per parameter, indexed by element).
#[derive(Debug, Clone)]
pub(crate) struct PatternKernel<T, const N: usize, const E: usize, const I: usize, const O: usize> {
    dt: f64,
    inv_mass: [f64; N],
    /// Coupling values per element (only the `Value` entries are read).
    a: [[f64; N]; E],
    b: [[f64; N]; I],
    s: [[f64; N]; O],
    k: [f64; E],
    k3: [f64; E],
    c: [f64; E],
    /// Where the integration stands.
    pub(crate) state: Rk4State<N>,
    pattern: std::marker::PhantomData<T>,
}

impl<T: Pattern<N, E, I, O>, const N: usize, const E: usize, const I: usize, const O: usize>
    PatternKernel<T, N, E, I, O>
{
    /// The kernel for `model`, if its structure fits `T`.
    pub(crate) fn try_new(model: &Model, dt: f64) -> Option<Self> {
        if !T::fits(model) {
            return None;
        }
        let vectors = |v: &mut dyn Iterator<Item = &Vec<f64>>| -> Vec<[f64; N]> {
            v.map(|x| <[f64; N]>::try_from(x.as_slice()).expect("fits checked the length")).collect()
        };
        let els = &model.elements;
        Some(PatternKernel {
            dt,
            inv_mass: std::array::from_fn(|i| 1.0 / model.mass[i]),
            a: vectors(&mut els.iter().map(|e| &e.coupling)).try_into().ok()?,
            b: vectors(&mut model.inputs.iter().map(|i| &i.vector)).try_into().ok()?,
            s: vectors(&mut model.outputs.iter().map(|o| &o.vector)).try_into().ok()?,
            k: std::array::from_fn(|e| els[e].k),
            k3: std::array::from_fn(|e| els[e].k_cubic),
            c: std::array::from_fn(|e| els[e].c),
            state: Rk4State::rest(),
            pattern: std::marker::PhantomData,
        })
    }

    /// Generalised accelerations at (q, v) under input forces g: per element its deflection
    /// and rate (sums from `+0` over the coupling), its force, then per coordinate the forces
    /// taken off `g` in element order.
    #[inline(always)]
    fn accel(&self, q: &[f64; N], v: &[f64; N], g: &[f64; N]) -> [f64; N] {
        let mut fe = [0.0; E];
        for e in 0..E {
            let (mut d, mut dv) = (0.0, 0.0);
            for i in 0..N {
                d = T::A[e][i].add(d, self.a[e][i], q[i]);
                dv = T::A[e][i].add(dv, self.a[e][i], v[i]);
            }
            fe[e] = self.k[e] * d + self.k3[e] * d * d * d + self.c[e] * dv;
        }
        let mut f = *g;
        for i in 0..N {
            for e in 0..E {
                f[i] = T::A[e][i].sub(f[i], self.a[e][i], fe[e]);
            }
            f[i] *= self.inv_mass[i];
        }
        f
    }

    /// One RK4 step from forces g0 (previous sample) to g1 (this sample), midpoint in between.
    #[inline(always)]
    fn step(&mut self, g1: &[f64; N]) {
        let (q, v) = rk4_step(
            &self.state.q,
            &self.state.v,
            &self.state.g0,
            g1,
            self.dt,
            #[inline(always)]
            |q, v, g| self.accel(q, v, g),
        );
        (self.state.q, self.state.v) = (q, v);
    }

    /// Integrates one block (the layout of [`Simulator::run_block`](crate::Simulator::run_block)).
    pub(crate) fn run_block(&mut self, drive: &[f64], response: &mut [f64]) -> Result<(), Diverged> {
        let (drive, _) = drive.as_chunks::<I>();
        let (response, _) = response.as_chunks_mut::<O>();
        for (u, y) in drive.iter().zip(response.iter_mut()) {
            let mut g1 = [0.0; N];
            for j in 0..I {
                for i in 0..N {
                    g1[i] = T::B[j][i].add(g1[i], self.b[j][i], u[j]);
                }
            }
            if self.state.has_prev {
                self.step(&g1);
            }
            self.state.took_sample(g1);
            for o in 0..O {
                let mut acc = 0.0;
                for i in 0..N {
                    acc = T::S[o][i].add(acc, self.s[o][i], self.state.q[i]);
                }
                y[o] = acc;
            }
        }
        self.state.check()
    }

    /// Number of coordinates.
    pub(crate) fn dofs(&self) -> usize {
        N
    }

    /// Back to rest: zero state, no previous input sample.
    pub(crate) fn reset(&mut self) {
        self.state = Rk4State::rest();
    }
}
