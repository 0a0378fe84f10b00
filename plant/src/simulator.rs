//! The simulator: a model compiled to the kernel that fits it (a pattern kernel, `pattern.rs`,
//! when its structure is one of the built-in presets', otherwise the general kernel,
//! `general.rs`; a model with non-smooth elements always runs on the non-smooth kernel,
//! `nonsmooth.rs`), all integrating with the deterministic fixed-step RK4 of `rk4.rs`.
//! Sample `n` of the drive acts at `t = n dt`; response sample `n` is the state at `t = n dt`.
//! The per-sample path allocates nothing, and a block split never changes a result.

use crate::general::Kernel;
use crate::model::Model;
use crate::nonsmooth::NsKernel;
use crate::pattern::{FullCar, HalfCar, Pattern, PatternKernel, QuarterCar, Sdof};
pub use crate::rk4::Diverged;
use rigloop_fmu::{FmuError, FmuSimulator};

/// Why a block could not be integrated: the specimen diverged (a campaign outcome), or the FMU
/// plant failed (a fault of the plant: its message, exit 3).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// The state blew up.
    #[error(transparent)]
    Diverged(#[from] Diverged),
    /// An FMU plant's call failed (an error or fatal status, a refused instantiation).
    #[error(transparent)]
    Fmu(FmuError),
}

impl From<FmuError> for SimError {
    fn from(e: FmuError) -> SimError {
        match e {
            FmuError::Diverged { sample } => SimError::Diverged(Diverged { sample }),
            e => SimError::Fmu(e),
        }
    }
}

/// An FMU plant's simulator as an engine. Cloning it instantiates the FMU afresh (at rest).
#[derive(Debug)]
struct FmuEngine(Box<FmuSimulator>);

impl Clone for FmuEngine {
    fn clone(&self) -> FmuEngine {
        // The plant instantiated and initialised when it was loaded: a new instance failing
        // now is the FMU breaking its own contract, not bad input.
        let sim = self.0.plant().simulator(self.0.dt()).expect("the FMU plant failed to instantiate again");
        FmuEngine(Box::new(sim))
    }
}

macro_rules! engines {
    (
        general: $($variant:ident = $n:literal),*;
        nonsmooth: $($nvariant:ident = $nn:literal),*;
        patterns: $($pvariant:ident = $pat:ident<$pn:literal, $pe:literal, $pi:literal, $po:literal>),* $(,)?
    ) => {
        /// The kernel compiled for the model: a pattern kernel when the model's structure fits
        /// one, otherwise the general kernel sized for it (smallest supported size that holds its
        /// coordinates).
        #[derive(Debug, Clone)]
        enum Engine {
            /// An FMU plant (`rigloop-fmu`).
            Fmu(FmuEngine),
            $($variant(Box<Kernel<$n>>),)*
            $($nvariant(Box<NsKernel<$nn>>),)*
            $($pvariant(Box<PatternKernel<$pat, $pn, $pe, $pi, $po>>),)*
        }

        impl Engine {
            fn new(model: &Model, dt: f64) -> Engine {
                if model.is_nonsmooth() {
                    return Engine::nonsmooth(model, dt);
                }
                $(if let Some(k) = PatternKernel::<$pat, $pn, $pe, $pi, $po>::try_new(model, dt) {
                    return Engine::$pvariant(Box::new(k));
                })*
                Engine::general(model, dt)
            }

            fn general(model: &Model, dt: f64) -> Engine {
                if model.is_nonsmooth() {
                    return Engine::nonsmooth(model, dt);
                }
                let n = model.n_dofs();
                $(if n <= $n { return Engine::$variant(Box::new(Kernel::<$n>::new(model, dt))); })*
                panic!("models are validated to at most 64 coordinates, this one has {n}")
            }

            fn nonsmooth(model: &Model, dt: f64) -> Engine {
                let n = model.n_dofs();
                $(if n <= $nn { return Engine::$nvariant(Box::new(NsKernel::<$nn>::new(model, dt))); })*
                panic!("models are validated to at most 64 coordinates, this one has {n}")
            }

            fn name(&self) -> &'static str {
                match self {
                    Engine::Fmu(_) => "fmu",
                    $(Engine::$variant(_) => "general",)*
                    $(Engine::$nvariant(_) => "nonsmooth",)*
                    $(Engine::$pvariant(_) => <$pat as Pattern<$pn, $pe, $pi, $po>>::NAME,)*
                }
            }
        }

        /// Runs `$body` on the lumped kernel, `$fbody` on an FMU plant's simulator.
        macro_rules! with_kernel {
            ($e:expr, $k:ident => $body:expr, $f:ident => $fbody:expr) => {
                match $e {
                    Engine::Fmu(FmuEngine($f)) => $fbody,
                    $(Engine::$variant($k) => $body,)*
                    $(Engine::$nvariant($k) => $body,)*
                    $(Engine::$pvariant($k) => $body,)*
                }
            };
        }
    };
}

engines!(
    general: D1 = 1, D2 = 2, D3 = 3, D4 = 4, D5 = 5, D6 = 6, D7 = 7, D8 = 8, D16 = 16, D32 = 32, D64 = 64;
    nonsmooth: N1 = 1, N2 = 2, N4 = 4, N8 = 8, N16 = 16, N32 = 32, N64 = 64;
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
    /// `rigloop_stability::check_step`.
    ///
    /// # Panics
    /// For an FMU plant whose new instance fails; use [`try_new`](Self::try_new) there.
    pub fn new(model: &Model, dt: f64) -> Simulator {
        Simulator::try_new(model, dt).expect("the FMU plant failed to instantiate")
    }

    /// As [`new`](Self::new), the FMU plant's instantiation failing as an error (only an FMU
    /// plant can fail).
    pub fn try_new(model: &Model, dt: f64) -> Result<Simulator, SimError> {
        let engine = match &model.fmu {
            Some(plant) => Engine::Fmu(FmuEngine(Box::new(plant.simulator(dt)?))),
            None => Engine::new(model, dt),
        };
        Ok(Simulator { engine, n_in: model.n_inputs(), n_out: model.n_outputs(), dt })
    }

    /// Compiles `model` for the general kernel only, whatever its structure: the fallback every
    /// model can use, for benches and cross-checks of the pattern kernels (same bits). A model
    /// with non-smooth elements runs on the non-smooth kernel either way.
    pub fn general(model: &Model, dt: f64) -> Simulator {
        if model.fmu.is_some() {
            return Simulator::new(model, dt);
        }
        Simulator { engine: Engine::general(model, dt), n_in: model.n_inputs(), n_out: model.n_outputs(), dt }
    }

    /// Which kernel runs the model: the name of its coupling pattern (one of
    /// [`crate::pattern::PATTERNS`]), `"general"`, `"nonsmooth"` or `"fmu"`.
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

    /// Back to rest: zero state, no previous input sample (an FMU plant: its initial state;
    /// a failure to get there is returned by the next block).
    pub fn reset(&mut self) {
        with_kernel!(&mut self.engine, k => k.reset(), f => f.reset())
    }

    /// Generalised positions (for tests and diagnostics; an FMU plant under Model Exchange:
    /// its continuous states, under Co-Simulation: none).
    pub fn positions(&self) -> &[f64] {
        with_kernel!(&self.engine, k => &k.state.q[..k.dofs()], f => f.states())
    }

    /// Generalised velocities (none for an FMU plant).
    pub fn velocities(&self) -> &[f64] {
        with_kernel!(&self.engine, k => &k.state.v[..k.dofs()], _f => &[])
    }

    /// The Bouc-Wen states `z` of a non-smooth model, in element order (empty for any other).
    pub fn hysteretic_states(&self) -> &[f64] {
        match &self.engine {
            Engine::N1(k) => &k.z[..k.nz],
            Engine::N2(k) => &k.z[..k.nz],
            Engine::N4(k) => &k.z[..k.nz],
            Engine::N8(k) => &k.z[..k.nz],
            Engine::N16(k) => &k.z[..k.nz],
            Engine::N32(k) => &k.z[..k.nz],
            Engine::N64(k) => &k.z[..k.nz],
            _ => &[],
        }
    }

    /// Sets the state (free-response tests start from a displaced state); an FMU plant's
    /// state is the FMU's own, so this does nothing there.
    pub fn set_state(&mut self, q: &[f64], v: &[f64]) {
        with_kernel!(&mut self.engine, k => {
            let n = k.dofs();
            k.state.q[..n].copy_from_slice(q);
            k.state.v[..n].copy_from_slice(v);
        }, _f => ())
    }

    /// Integrates one block: `drive` holds samples with `n_inputs` channels interleaved,
    /// `response` receives as many samples with `n_outputs` channels interleaved. Blocks of a play
    /// are fed back to back; the first sample after [`reset`](Self::reset) is the rest state.
    pub fn run_block(&mut self, drive: &[f64], response: &mut [f64]) -> Result<(), SimError> {
        debug_assert_eq!(drive.len() / self.n_in, response.len() / self.n_out);
        with_kernel!(&mut self.engine, k => Ok(k.run_block(drive, response)?), f => Ok(f.run_block(drive, response)?))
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
        out.extend_from_slice(&k.state.q);
        out.extend_from_slice(&k.state.v);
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
            if presets::build(preset, &BTreeMap::new()).unwrap().is_nonsmooth() {
                continue; // the non-smooth kernel's own tests: plant/tests/nonsmooth.rs
            }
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
