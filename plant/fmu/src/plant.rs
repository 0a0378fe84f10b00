//! An FMU as rigloop's plant. [`FmuPlant::load`] validates everything a scenario says about
//! the FMU against its description (interface, binary for this platform, inputs, outputs,
//! parameters) before any of its code is loaded, then unpacks it, loads its library and
//! instantiates it once to prove it works. [`FmuSimulator`] is one instance playing drives
//! sample by sample with the built-in simulator's convention: drive sample `n` acts at
//! `t = n dt`, response sample `n` is the FMU's outputs at `t = n dt`, every play from the
//! FMU's initial state.
//!
//! - Model Exchange: rigloop integrates the FMU's derivatives with the classic fixed-step RK4 of
//!   its own kernels, at `dt`, the inputs ramped linearly over the step (stages 2 and 3 see
//!   the midpoint), so the result is as deterministic as the built-in models'.
//! - Co-Simulation: one `fmi2DoStep` of `dt` per sample, from the previous sample's input, with
//!   the ramp to the next one given as input derivatives when the FMU can interpolate inputs
//!   (`canInterpolateInputs`), held otherwise. FMI 3.0 (`fmi3DoStep`) has no input
//!   derivatives: the input is held over the step.
//!
//! FMI 2.0 and FMI 3.0 FMUs share all of this: the version only picks the C functions
//! (`binding`).
//!
//! The per-sample path allocates nothing (errors excepted).

use crate::archive::{Fmu, Unpacked};
use crate::binding::Binding;
use crate::description::{Interface, ModelDescription};
use crate::error::{FmuError, Role, Status};
use crate::ffi::{CallbackFunctions, Component, Sink, ValueReference};
use std::collections::BTreeMap;
use std::ffi::{c_int, CString};
use std::path::PathBuf;
use std::sync::Arc;

/// A state or output magnitude past which the plant is taken to have diverged (the built-in
/// kernels' bound).
const BLOW_UP: f64 = 1.0e100;

/// What a scenario says about its FMU plant.
#[derive(Debug, Clone, PartialEq)]
pub struct PlantConfig {
    /// The FMU file.
    pub path: PathBuf,
    /// The FMU's real inputs that are the drive channels, in channel order.
    pub inputs: Vec<String>,
    /// The FMU's real outputs that are the response channels, in channel order.
    pub outputs: Vec<String>,
    /// Start values of real parameters, set before every initialisation.
    pub parameters: BTreeMap<String, f64>,
    /// The interface to use; `None`: the one the FMU offers, Model Exchange when both.
    pub interface: Option<Interface>,
}

/// A validated, loaded FMU ready to instantiate as many simulators as needed.
pub struct FmuPlant {
    config: PlantConfig,
    description: ModelDescription,
    interface: Interface,
    interpolate: bool,
    api: Binding,
    version: String,
    inputs: Vec<ValueReference>,
    outputs: Vec<ValueReference>,
    input_units: Vec<String>,
    output_units: Vec<String>,
    parameters: Vec<(ValueReference, f64)>,
    guid: CString,
    location: CString,
    model: String,
    // Last: the unpacked files outlive the library loaded from them.
    _unpacked: Unpacked,
}

impl std::fmt::Debug for FmuPlant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FmuPlant")
            .field("path", &self.config.path)
            .field("model", &self.model)
            .field("interface", &self.interface)
            .finish_non_exhaustive()
    }
}

impl PartialEq for FmuPlant {
    /// Two loaded plants are the same plant when the scenario said the same of them.
    fn eq(&self, other: &Self) -> bool {
        self.config == other.config && self.interface == other.interface
    }
}

/// Checks `config` against the FMU's description without loading any code: the interface
/// (chosen when not given), its binary for this platform, every input, output and parameter.
/// Returns the interface and the archive entry of its library.
pub fn validate(fmu: &Fmu, config: &PlantConfig) -> Result<(Interface, String), FmuError> {
    let d = fmu.description();
    let path = fmu.path().display().to_string();
    let interface = match config.interface {
        Some(i) => i,
        None if d.model_exchange.is_some() => Interface::ModelExchange,
        None => Interface::CoSimulation,
    };
    let entry = fmu.binary_entry(interface)?;
    let check = |role: Role, names: &[String]| -> Result<(), FmuError> {
        for (i, name) in names.iter().enumerate() {
            if names[..i].contains(name) {
                return Err(FmuError::Duplicate { role, name: name.clone() });
            }
            let v = d.variable(name).ok_or_else(|| FmuError::UnknownVariable {
                path: path.clone(),
                role,
                name: name.clone(),
            })?;
            let causality_ok = match role {
                Role::Input => v.causality == "input",
                Role::Output => v.causality == "output",
                Role::Parameter => v.causality == "parameter" && v.variability != "constant",
            };
            if !v.kind.is_real() || v.array || !causality_ok {
                return Err(FmuError::WrongVariable {
                    path: path.clone(),
                    role,
                    name: name.clone(),
                    kind: format!("{}{}", v.kind.as_str(), if v.array { "[]" } else { "" }),
                    causality: v.causality.clone(),
                });
            }
        }
        Ok(())
    };
    check(Role::Input, &config.inputs)?;
    check(Role::Output, &config.outputs)?;
    let names: Vec<String> = config.parameters.keys().cloned().collect();
    check(Role::Parameter, &names)?;
    Ok((interface, entry))
}

impl FmuPlant {
    /// Opens and validates the FMU of `config` ([`validate`]), then unpacks it into a private
    /// temporary directory, loads its library and instantiates and initialises it once.
    pub fn load(config: PlantConfig) -> Result<FmuPlant, FmuError> {
        let fmu = Fmu::open(&config.path)?;
        let (interface, entry) = validate(&fmu, &config)?;
        let d = fmu.description().clone();
        let path = config.path.display().to_string();
        let info = d.interface(interface).expect("validate checked the interface");
        if info.needs_execution_tool {
            return Err(FmuError::Load {
                path,
                detail: "it needs its authoring tool running (needsExecutionTool), which rigloop cannot provide".into(),
            });
        }
        let interpolate = interface == Interface::CoSimulation && info.can_interpolate_inputs;
        let unpacked = fmu.unpack()?;
        // SAFETY: the FMU passed validation and comes from the path the scenario (and, on a
        // rig host, its operator's --fmu-dir) names: its code is trusted as the plant's.
        let fmi3 = d.is_fmi3();
        let (api, version) = unsafe { Binding::load(&unpacked.path().join(&entry), fmi3, interface, interpolate) }
            .map_err(|detail| FmuError::Load { path: path.clone(), detail })?;
        let (wanted, get_version) = if fmi3 { ("3.", "fmi3GetVersion") } else { ("2.0", "fmi2GetVersion") };
        if !version.starts_with(wanted) {
            return Err(FmuError::UnsupportedVersion { path, version: format!("{version} ({get_version})") });
        }
        let vr = |name: &String| d.variable(name).expect("validated").value_reference;
        let unit = |name: &String| d.variable(name).and_then(|v| v.unit.clone()).unwrap_or_default();
        // FMI 2.0 takes the resources' URI, FMI 3.0 their path with a trailing separator.
        let location = if fmi3 {
            format!("{}/resources/", unpacked.path().display())
        } else {
            format!("file://{}/resources", unpacked.path().display())
        };
        let plant = FmuPlant {
            inputs: config.inputs.iter().map(vr).collect(),
            outputs: config.outputs.iter().map(vr).collect(),
            input_units: config.inputs.iter().map(unit).collect(),
            output_units: config.outputs.iter().map(unit).collect(),
            parameters: config.parameters.iter().map(|(k, v)| (vr(k), *v)).collect(),
            guid: CString::new(d.guid.clone()).map_err(|_| FmuError::BadDescription {
                path: path.clone(),
                detail: format!("its {} holds a NUL character", if fmi3 { "instantiationToken" } else { "guid" }),
            })?,
            location: CString::new(location).map_err(|_| FmuError::Io {
                path: path.clone(),
                detail: "the temporary directory's path holds a NUL character".into(),
            })?,
            model: d.model_name.clone(),
            description: d,
            interface,
            interpolate,
            api,
            version,
            config,
            _unpacked: unpacked,
        };
        // One instance, initialised and freed: a parameter the FMU refuses fails here, before
        // anything plays.
        drop(Instance::new(&plant)?);
        Ok(plant)
    }

    /// The configuration it was loaded from.
    pub fn config(&self) -> &PlantConfig {
        &self.config
    }

    /// The FMU's description.
    pub fn description(&self) -> &ModelDescription {
        &self.description
    }

    /// The interface in use.
    pub fn interface(&self) -> Interface {
        self.interface
    }

    /// What the library's `fmi2GetVersion` (`fmi3GetVersion`) says.
    pub fn version(&self) -> &str {
        &self.version
    }

    /// Number of drive channels.
    pub fn n_inputs(&self) -> usize {
        self.inputs.len()
    }

    /// Number of response channels.
    pub fn n_outputs(&self) -> usize {
        self.outputs.len()
    }

    /// The declared units of the inputs (empty where none is declared).
    pub fn input_units(&self) -> &[String] {
        &self.input_units
    }

    /// The declared units of the outputs (empty where none is declared).
    pub fn output_units(&self) -> &[String] {
        &self.output_units
    }

    /// A simulator on a fresh instance, stepping at `dt`.
    pub fn simulator(self: &Arc<Self>, dt: f64) -> Result<FmuSimulator, FmuError> {
        let instance = Instance::new(self)?;
        let n = self.description.n_states;
        let (me, n) = if self.interface == Interface::ModelExchange { (true, n) } else { (false, 0) };
        let mut sim = FmuSimulator {
            plant: self.clone(),
            instance: Some(instance),
            dt,
            me,
            x: vec![0.0; n],
            x0: vec![0.0; n],
            k: [vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            xs: vec![0.0; n],
            u_prev: vec![0.0; self.inputs.len()],
            u_mid: vec![0.0; self.inputs.len()],
            du: vec![0.0; self.inputs.len()],
            orders: vec![1; self.inputs.len()],
            has_prev: false,
            samples: 0,
            pending: None,
        };
        sim.start()?;
        Ok(sim)
    }
}

/// One FMI instance with the callbacks (FMI 2.0) and the log sink it was given (both boxed: the
/// FMU keeps pointers to them).
struct Instance {
    component: Component,
    free: unsafe extern "C" fn(Component),
    sink: Box<Sink>,
    _callbacks: Option<Box<CallbackFunctions>>,
    /// It returned fmi2Error or fmi2Fatal: only fmi2FreeInstance may be called.
    broken: bool,
}

// SAFETY: an FMI 2.0 or 3.0 instance may be used from any thread as long as calls are not concurrent;
// `Instance` is only used through `&mut`.
unsafe impl Send for Instance {}

impl Instance {
    fn new(plant: &FmuPlant) -> Result<Instance, FmuError> {
        let mut sink = Box::new(Sink { message: [0; 1024] });
        // SAFETY: the strings, the sink and the callback struct outlive the instance (owned by
        // it or by the plant, which the simulator keeps alive).
        let (component, callbacks) =
            unsafe { plant.api.instantiate(plant.interface, plant.guid.as_ptr(), plant.location.as_ptr(), &mut *sink) };
        if component.is_null() {
            let names = plant.api.names();
            let function = match plant.interface {
                Interface::ModelExchange => names.instantiate_me,
                Interface::CoSimulation => names.instantiate_cs,
            };
            return Err(FmuError::Instantiate {
                model: plant.model.clone(),
                function,
                message: take_message(&mut sink),
            });
        }
        let mut instance =
            Instance { component, free: plant.api.free_instance(), sink, _callbacks: callbacks, broken: false };
        instance.initialise(plant)?;
        Ok(instance)
    }

    /// Turns a raw status into a result, keeping the FMU's message; warnings pass.
    #[inline]
    fn check(&mut self, plant: &FmuPlant, function: &'static str, raw: c_int, time: f64) -> Result<(), FmuError> {
        match Status::from_raw(raw) {
            None | Some(Status::Warning) => Ok(()),
            Some(status) => {
                self.broken = true;
                Err(FmuError::Call {
                    model: plant.model.clone(),
                    function,
                    status,
                    time,
                    message: take_message(&mut self.sink),
                })
            }
        }
    }

    /// From the instantiated state to the first sample: experiment set up at t = 0 (FMI 2.0),
    /// parameter start values set, initialisation run; Model Exchange then settles the initial
    /// event iteration (an FMI 3.0 Model Exchange FMU leaves initialisation in event mode too)
    /// and enters continuous-time mode.
    fn initialise(&mut self, plant: &FmuPlant) -> Result<(), FmuError> {
        let c = self.component;
        let api = &plant.api;
        let names = api.names();
        // SAFETY (every call below): `c` is a live instance of `api`'s library and the
        // pointers passed point to buffers of the lengths passed.
        let s = unsafe { api.setup_experiment(c) };
        self.check(plant, "fmi2SetupExperiment", s, 0.0)?;
        for (vr, value) in &plant.parameters {
            let s = unsafe { api.set_real(c, std::slice::from_ref(vr), std::slice::from_ref(value)) };
            self.check(plant, names.set_parameter, s, 0.0)?;
        }
        let s = unsafe { api.enter_initialization_mode(c) };
        self.check(plant, names.enter_initialization_mode, s, 0.0)?;
        let s = unsafe { api.exit_initialization_mode(c) };
        self.check(plant, names.exit_initialization_mode, s, 0.0)?;
        if plant.interface == Interface::ModelExchange {
            self.event_iteration(plant, 0.0)?;
            let s = unsafe { api.enter_continuous_time_mode(c) };
            self.check(plant, names.enter_continuous_time_mode, s, 0.0)?;
        }
        Ok(())
    }

    /// Model Exchange event mode: `fmi2NewDiscreteStates` (`fmi3UpdateDiscreteStates`) until
    /// no new discrete states are needed. Returns whether the continuous states changed.
    fn event_iteration(&mut self, plant: &FmuPlant, time: f64) -> Result<bool, FmuError> {
        let mut changed = false;
        let function = plant.api.names().new_discrete_states;
        for _ in 0..1000 {
            let (s, info) = unsafe { plant.api.new_discrete_states(self.component) };
            self.check(plant, function, s, time)?;
            if info.terminate {
                self.broken = true;
                return Err(FmuError::Terminated { model: plant.model.clone(), time });
            }
            changed |= info.values_changed;
            if !info.needed {
                return Ok(changed);
            }
        }
        self.broken = true;
        Err(FmuError::Call {
            model: plant.model.clone(),
            function,
            status: Status::Discard,
            time,
            message: ": the event iteration did not settle in 1000 rounds".into(),
        })
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        // SAFETY: the component was returned by this library's instantiate function and is
        // freed once.
        unsafe { (self.free)(self.component) }
    }
}

/// The logged message of an instance as `": ..."` (empty when nothing was logged), cleared.
fn take_message(sink: &mut Sink) -> String {
    let bytes: Vec<u8> = sink.message.iter().take_while(|c| **c != 0).map(|c| *c as u8).collect();
    sink.message[0] = 0;
    if bytes.is_empty() {
        String::new()
    } else {
        format!(": {}", String::from_utf8_lossy(&bytes))
    }
}

/// One FMU instance playing drives at a fixed step (module docs: the conventions).
pub struct FmuSimulator {
    plant: Arc<FmuPlant>,
    instance: Option<Instance>,
    dt: f64,
    me: bool,
    /// Model Exchange: the continuous state at the last sample.
    x: Vec<f64>,
    /// The initial state (after initialisation).
    x0: Vec<f64>,
    /// RK4 stage derivatives.
    k: [Vec<f64>; 4],
    /// A stage's state.
    xs: Vec<f64>,
    u_prev: Vec<f64>,
    u_mid: Vec<f64>,
    du: Vec<f64>,
    orders: Vec<c_int>,
    has_prev: bool,
    samples: u64,
    /// A failure of `reset`, returned by the next block.
    pending: Option<FmuError>,
}

impl std::fmt::Debug for FmuSimulator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FmuSimulator").field("plant", &self.plant).field("samples", &self.samples).finish()
    }
}

impl FmuSimulator {
    /// The plant it runs.
    pub fn plant(&self) -> &Arc<FmuPlant> {
        &self.plant
    }

    /// Number of drive channels per sample.
    pub fn n_inputs(&self) -> usize {
        self.plant.inputs.len()
    }

    /// Number of response channels per sample.
    pub fn n_outputs(&self) -> usize {
        self.plant.outputs.len()
    }

    /// Model Exchange: the continuous state at the last sample (empty for Co-Simulation).
    pub fn states(&self) -> &[f64] {
        &self.x
    }

    /// The step (= sample interval).
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Samples taken since the last reset.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// After (re)initialisation: the initial state read, no previous sample.
    fn start(&mut self) -> Result<(), FmuError> {
        self.has_prev = false;
        self.samples = 0;
        if self.me {
            let plant = self.plant.clone();
            let inst = self.instance.as_mut().expect("a started simulator has an instance");
            // FMI 3.0 says how many states the instance has: it must be what the description
            // declares, or the state buffers would not fit.
            if let Some((s, n)) = unsafe { plant.api.number_of_states(inst.component) } {
                inst.check(&plant, "fmi3GetNumberOfContinuousStates", s, 0.0)?;
                if n != self.x.len() {
                    inst.broken = true;
                    return Err(FmuError::Call {
                        model: plant.model.clone(),
                        function: "fmi3GetNumberOfContinuousStates",
                        status: Status::Discard,
                        time: 0.0,
                        message: format!(
                            ": it reports {n} continuous states, its modelDescription.xml declares {}",
                            self.x.len()
                        ),
                    });
                }
            }
            if !self.x.is_empty() {
                let s = unsafe { plant.api.get_states(inst.component, &mut self.x0) };
                inst.check(&plant, plant.api.names().get_states, s, 0.0)?;
                self.x.copy_from_slice(&self.x0);
            }
        }
        Ok(())
    }

    /// Back to the FMU's initial state for a new play: `fmi2Reset` (`fmi3Reset`) and a new
    /// initialisation,
    /// or a fresh instance when the last one failed. A failure is returned by the next
    /// [`run_block`](Self::run_block).
    pub fn reset(&mut self) {
        self.pending = self.try_reset().err();
    }

    fn try_reset(&mut self) -> Result<(), FmuError> {
        let plant = self.plant.clone();
        let reusable = self.instance.as_ref().is_some_and(|i| !i.broken);
        if reusable {
            let inst = self.instance.as_mut().expect("checked");
            let s = unsafe { plant.api.reset(inst.component) };
            inst.check(&plant, plant.api.names().reset, s, 0.0)?;
            inst.initialise(&plant)?;
        } else {
            self.instance = None;
            self.instance = Some(Instance::new(&plant)?);
        }
        self.start()
    }

    /// Plays one block: `drive` holds samples of `n_inputs` channels interleaved, `response`
    /// receives as many samples of `n_outputs` channels. Blocks of a play are fed back to back;
    /// a block split never changes a result.
    pub fn run_block(&mut self, drive: &[f64], response: &mut [f64]) -> Result<(), FmuError> {
        if let Some(e) = self.pending.take() {
            return Err(e);
        }
        let Some(mut inst) = self.instance.take() else {
            let names = self.plant.api.names();
            return Err(FmuError::Instantiate {
                model: self.plant.model.clone(),
                function: if self.me { names.instantiate_me } else { names.instantiate_cs },
                message: ": no live instance".into(),
            });
        };
        let plant = self.plant.clone();
        let (n_in, n_out) = (plant.inputs.len(), plant.outputs.len());
        let mut result = Ok(());
        for (u, y) in drive.chunks_exact(n_in.max(1)).zip(response.chunks_exact_mut(n_out)) {
            let u = if n_in == 0 { &[][..] } else { u };
            result =
                if self.me { self.sample_me(&plant, &mut inst, u, y) } else { self.sample_cs(&plant, &mut inst, u, y) };
            if result.is_err() {
                break;
            }
            if y.iter().any(|v| !v.is_finite() || v.abs() >= BLOW_UP)
                || self.x.iter().any(|v| !v.is_finite() || v.abs() >= BLOW_UP)
            {
                result = Err(FmuError::Diverged { sample: self.samples });
                break;
            }
        }
        self.instance = Some(inst);
        result
    }

    /// Model Exchange: the derivatives at `(t, x, u)` into `dx`.
    #[inline]
    fn derivatives(
        plant: &FmuPlant,
        inst: &mut Instance,
        t: f64,
        x: &[f64],
        u: &[f64],
        dx: &mut [f64],
    ) -> Result<(), FmuError> {
        let api = &plant.api;
        let names = api.names();
        let c = inst.component;
        let s = unsafe { api.set_time(c, t) };
        inst.check(plant, names.set_time, s, t)?;
        let s = unsafe { api.set_states(c, x) };
        inst.check(plant, names.set_states, s, t)?;
        if !u.is_empty() {
            let s = unsafe { api.set_real(c, &plant.inputs, u) };
            inst.check(plant, names.set_real, s, t)?;
        }
        let s = unsafe { api.get_derivatives(c, dx) };
        inst.check(plant, names.get_derivatives, s, t)
    }

    fn sample_me(&mut self, plant: &FmuPlant, inst: &mut Instance, u: &[f64], y: &mut [f64]) -> Result<(), FmuError> {
        let api = &plant.api;
        let names = api.names();
        let h = self.dt;
        let t = self.samples as f64 * h;
        if self.has_prev {
            // The built-in kernels' RK4 (plant/src/rk4.rs), expression for expression.
            let t0 = (self.samples - 1) as f64 * h;
            for (m, (a, b)) in self.u_mid.iter_mut().zip(self.u_prev.iter().zip(u)) {
                *m = 0.5 * (a + b);
            }
            let n = self.x.len();
            let [k1, k2, k3, k4] = &mut self.k;
            Self::derivatives(plant, inst, t0, &self.x, &self.u_prev, k1)?;
            for ((s, x), k) in self.xs.iter_mut().zip(&self.x).zip(k1.iter()) {
                *s = x + 0.5 * h * k;
            }
            Self::derivatives(plant, inst, t0 + 0.5 * h, &self.xs, &self.u_mid, k2)?;
            for ((s, x), k) in self.xs.iter_mut().zip(&self.x).zip(k2.iter()) {
                *s = x + 0.5 * h * k;
            }
            Self::derivatives(plant, inst, t0 + 0.5 * h, &self.xs, &self.u_mid, k3)?;
            for ((s, x), k) in self.xs.iter_mut().zip(&self.x).zip(k3.iter()) {
                *s = x + h * k;
            }
            Self::derivatives(plant, inst, t, &self.xs, u, k4)?;
            let h6 = h / 6.0;
            for i in 0..n {
                self.x[i] += h6 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
        let c = inst.component;
        let s = unsafe { api.set_time(c, t) };
        inst.check(plant, names.set_time, s, t)?;
        if !self.x.is_empty() {
            let s = unsafe { api.set_states(c, &self.x) };
            inst.check(plant, names.set_states, s, t)?;
        }
        if !u.is_empty() {
            let s = unsafe { api.set_real(c, &plant.inputs, u) };
            inst.check(plant, names.set_real, s, t)?;
        }
        if self.has_prev {
            let (s, flags) = unsafe { api.completed_integrator_step(c) };
            inst.check(plant, names.completed_integrator_step, s, t)?;
            if flags.terminate {
                inst.broken = true;
                return Err(FmuError::Terminated { model: plant.model.clone(), time: t });
            }
            if flags.enter_event {
                let s = unsafe { api.enter_event_mode(c) };
                inst.check(plant, names.enter_event_mode, s, t)?;
                let changed = inst.event_iteration(plant, t)?;
                let s = unsafe { api.enter_continuous_time_mode(c) };
                inst.check(plant, names.enter_continuous_time_mode, s, t)?;
                if changed && !self.x.is_empty() {
                    let s = unsafe { api.get_states(c, &mut self.x) };
                    inst.check(plant, names.get_states, s, t)?;
                }
            }
        }
        let s = unsafe { api.get_real(c, &plant.outputs, y) };
        inst.check(plant, names.get_real, s, t)?;
        self.u_prev.copy_from_slice(u);
        self.has_prev = true;
        self.samples += 1;
        Ok(())
    }

    fn sample_cs(&mut self, plant: &FmuPlant, inst: &mut Instance, u: &[f64], y: &mut [f64]) -> Result<(), FmuError> {
        let api = &plant.api;
        let names = api.names();
        let c = inst.component;
        let h = self.dt;
        let t = self.samples as f64 * h;
        if self.has_prev {
            let t0 = (self.samples - 1) as f64 * h;
            if plant.interpolate && !u.is_empty() {
                for (d, (a, b)) in self.du.iter_mut().zip(self.u_prev.iter().zip(u)) {
                    *d = (b - a) / h;
                }
                let s = unsafe { api.set_input_derivatives(c, &plant.inputs, &self.orders, &self.du) };
                inst.check(plant, "fmi2SetRealInputDerivatives", s, t0)?;
            }
            let (s, flags) = unsafe { api.do_step(c, t0, h) };
            inst.check(plant, names.do_step, s, t0)?;
            if flags.terminate {
                inst.broken = true;
                return Err(FmuError::Terminated { model: plant.model.clone(), time: t0 });
            }
            if flags.early {
                inst.broken = true;
                return Err(FmuError::Call {
                    model: plant.model.clone(),
                    function: names.do_step,
                    status: Status::Discard,
                    time: t0,
                    message: ": it returned early, which rigloop did not allow (earlyReturnAllowed = false)".into(),
                });
            }
        }
        if !u.is_empty() {
            let s = unsafe { api.set_real(c, &plant.inputs, u) };
            inst.check(plant, names.set_real, s, t)?;
        }
        let s = unsafe { api.get_real(c, &plant.outputs, y) };
        inst.check(plant, names.get_real, s, t)?;
        self.u_prev.copy_from_slice(u);
        self.has_prev = true;
        self.samples += 1;
        Ok(())
    }
}
