//! The two FMI C APIs behind one internal type: [`Binding`] dispatches each call rigloop makes
//! to the FMI 2.0 ([`crate::ffi`]) or FMI 3.0 ([`crate::ffi3`]) function, so the plant logic
//! (RK4 on the derivatives for Model Exchange, one step per sample for Co-Simulation, a reset
//! per play, the error path) is written once. Every method is a plain call: no allocation.

use crate::description::Interface;
use crate::ffi::{self, CallbackFunctions, Component, EventInfo, RawStatus, Sink, ValueReference};
use crate::ffi3;
use std::ffi::{c_char, c_int, c_void};

/// The FMI function names of one version, for error messages.
pub(crate) struct Names {
    pub(crate) instantiate_me: &'static str,
    pub(crate) instantiate_cs: &'static str,
    pub(crate) enter_initialization_mode: &'static str,
    pub(crate) exit_initialization_mode: &'static str,
    pub(crate) reset: &'static str,
    pub(crate) set_real: &'static str,
    pub(crate) set_parameter: &'static str,
    pub(crate) get_real: &'static str,
    pub(crate) set_time: &'static str,
    pub(crate) set_states: &'static str,
    pub(crate) get_states: &'static str,
    pub(crate) get_derivatives: &'static str,
    pub(crate) completed_integrator_step: &'static str,
    pub(crate) enter_event_mode: &'static str,
    pub(crate) new_discrete_states: &'static str,
    pub(crate) enter_continuous_time_mode: &'static str,
    pub(crate) do_step: &'static str,
}

const NAMES2: Names = Names {
    instantiate_me: "fmi2Instantiate",
    instantiate_cs: "fmi2Instantiate",
    enter_initialization_mode: "fmi2EnterInitializationMode",
    exit_initialization_mode: "fmi2ExitInitializationMode",
    reset: "fmi2Reset",
    set_real: "fmi2SetReal",
    set_parameter: "fmi2SetReal (parameter)",
    get_real: "fmi2GetReal",
    set_time: "fmi2SetTime",
    set_states: "fmi2SetContinuousStates",
    get_states: "fmi2GetContinuousStates",
    get_derivatives: "fmi2GetDerivatives",
    completed_integrator_step: "fmi2CompletedIntegratorStep",
    enter_event_mode: "fmi2EnterEventMode",
    new_discrete_states: "fmi2NewDiscreteStates",
    enter_continuous_time_mode: "fmi2EnterContinuousTimeMode",
    do_step: "fmi2DoStep",
};

const NAMES3: Names = Names {
    instantiate_me: "fmi3InstantiateModelExchange",
    instantiate_cs: "fmi3InstantiateCoSimulation",
    enter_initialization_mode: "fmi3EnterInitializationMode",
    exit_initialization_mode: "fmi3ExitInitializationMode",
    reset: "fmi3Reset",
    set_real: "fmi3SetFloat64",
    set_parameter: "fmi3SetFloat64 (parameter)",
    get_real: "fmi3GetFloat64",
    set_time: "fmi3SetTime",
    set_states: "fmi3SetContinuousStates",
    get_states: "fmi3GetContinuousStates",
    get_derivatives: "fmi3GetContinuousStateDerivatives",
    completed_integrator_step: "fmi3CompletedIntegratorStep",
    enter_event_mode: "fmi3EnterEventMode",
    new_discrete_states: "fmi3UpdateDiscreteStates",
    enter_continuous_time_mode: "fmi3EnterContinuousTimeMode",
    do_step: "fmi3DoStep",
};

/// What an event-mode round said.
#[derive(Default)]
pub(crate) struct Discrete {
    pub(crate) needed: bool,
    pub(crate) terminate: bool,
    pub(crate) values_changed: bool,
}

/// A step's flags besides its status.
#[derive(Default)]
pub(crate) struct StepFlags {
    /// Model Exchange: the FMU asks for event mode.
    pub(crate) enter_event: bool,
    /// The FMU asks to end the simulation.
    pub(crate) terminate: bool,
    /// Co-Simulation (3.0): the step ended early (rigloop does not allow it).
    pub(crate) early: bool,
}

/// One loaded FMU library of either version.
pub(crate) enum Binding {
    /// FMI 2.0.
    V2(ffi::Api),
    /// FMI 3.0.
    V3(ffi3::Api),
}

impl std::fmt::Debug for Binding {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Binding::V2(_) => "Binding::V2",
            Binding::V3(_) => "Binding::V3",
        })
    }
}

/// `true`/`false` as `fmi2Boolean`.
fn b2(b: c_int) -> bool {
    b != 0
}

impl Binding {
    /// Loads the library of the version `fmi3` says.
    ///
    /// # Safety
    /// As [`ffi::Api::load`]: the caller vouches for the file.
    pub(crate) unsafe fn load(
        path: &std::path::Path,
        fmi3: bool,
        interface: Interface,
        interpolate: bool,
    ) -> Result<(Binding, String), String> {
        if fmi3 {
            ffi3::Api::load(path, interface).map(|(a, v)| (Binding::V3(a), v))
        } else {
            ffi::Api::load(path, interface, interpolate).map(|(a, v)| (Binding::V2(a), v))
        }
    }

    /// The function names of this version.
    #[inline]
    pub(crate) fn names(&self) -> &'static Names {
        match self {
            Binding::V2(_) => &NAMES2,
            Binding::V3(_) => &NAMES3,
        }
    }

    /// The free function.
    pub(crate) fn free_instance(&self) -> unsafe extern "C" fn(Component) {
        match self {
            Binding::V2(a) => a.free_instance,
            Binding::V3(a) => a.free_instance,
        }
    }

    /// Instantiates for `interface`: the component (NULL on failure) and the FMI 2.0 callback
    /// struct it keeps a pointer to (none for 3.0).
    ///
    /// # Safety
    /// The strings and `sink` must outlive the instance.
    pub(crate) unsafe fn instantiate(
        &self,
        interface: Interface,
        token: *const c_char,
        location: *const c_char,
        sink: *mut Sink,
    ) -> (Component, Option<Box<CallbackFunctions>>) {
        let name = c"rigloop";
        let env = sink.cast::<c_void>();
        match self {
            Binding::V2(a) => {
                let callbacks = Box::new(CallbackFunctions {
                    logger: ffi::rigloop_fmi2_logger,
                    allocate_memory: libc::calloc,
                    free_memory: libc::free,
                    step_finished: None,
                    component_environment: env,
                });
                let kind: c_int = match interface {
                    Interface::ModelExchange => 0,
                    Interface::CoSimulation => 1,
                };
                let c = (a.instantiate)(name.as_ptr(), kind, token, location, &*callbacks, 0, 0);
                (c, Some(callbacks))
            }
            Binding::V3(a) => {
                let c = match interface {
                    Interface::ModelExchange => {
                        let me = a.me.as_ref().expect("Model Exchange functions");
                        (me.instantiate)(name.as_ptr(), token, location, false, false, env, ffi3::log_message)
                    }
                    Interface::CoSimulation => {
                        let cs = a.cs.as_ref().expect("Co-Simulation functions");
                        (cs.instantiate)(
                            name.as_ptr(),
                            token,
                            location,
                            false,
                            false,
                            false,
                            false,
                            std::ptr::null(),
                            0,
                            env,
                            ffi3::log_message,
                            None,
                        )
                    }
                };
                (c, None)
            }
        }
    }

    /// FMI 2.0: `fmi2SetupExperiment` at t = 0 (FMI 3.0 has none: OK).
    pub(crate) unsafe fn setup_experiment(&self, c: Component) -> RawStatus {
        match self {
            Binding::V2(a) => (a.setup_experiment)(c, 0, 0.0, 0.0, 0, 0.0),
            Binding::V3(_) => 0,
        }
    }

    /// Enters initialisation mode at t = 0, no tolerance, no stop time.
    pub(crate) unsafe fn enter_initialization_mode(&self, c: Component) -> RawStatus {
        match self {
            Binding::V2(a) => (a.enter_initialization_mode)(c),
            Binding::V3(a) => (a.enter_initialization_mode)(c, false, 0.0, 0.0, false, 0.0),
        }
    }

    /// Leaves initialisation mode.
    pub(crate) unsafe fn exit_initialization_mode(&self, c: Component) -> RawStatus {
        match self {
            Binding::V2(a) => (a.exit_initialization_mode)(c),
            Binding::V3(a) => (a.exit_initialization_mode)(c),
        }
    }

    /// Back to the instantiated state.
    pub(crate) unsafe fn reset(&self, c: Component) -> RawStatus {
        match self {
            Binding::V2(a) => (a.reset)(c),
            Binding::V3(a) => (a.reset)(c),
        }
    }

    /// Sets real (Float64) scalars.
    #[inline]
    pub(crate) unsafe fn set_real(&self, c: Component, vrs: &[ValueReference], values: &[f64]) -> RawStatus {
        let n = vrs.len().min(values.len());
        match self {
            Binding::V2(a) => (a.set_real)(c, vrs.as_ptr(), n, values.as_ptr()),
            Binding::V3(a) => (a.set_float64)(c, vrs.as_ptr(), n, values.as_ptr(), n),
        }
    }

    /// Gets real (Float64) scalars.
    #[inline]
    pub(crate) unsafe fn get_real(&self, c: Component, vrs: &[ValueReference], values: &mut [f64]) -> RawStatus {
        let n = vrs.len().min(values.len());
        match self {
            Binding::V2(a) => (a.get_real)(c, vrs.as_ptr(), n, values.as_mut_ptr()),
            Binding::V3(a) => (a.get_float64)(c, vrs.as_ptr(), n, values.as_mut_ptr(), n),
        }
    }

    /// Model Exchange: sets the time.
    #[inline]
    pub(crate) unsafe fn set_time(&self, c: Component, t: f64) -> RawStatus {
        match self {
            Binding::V2(a) => (a.me.as_ref().expect("Model Exchange functions").set_time)(c, t),
            Binding::V3(a) => (a.me.as_ref().expect("Model Exchange functions").set_time)(c, t),
        }
    }

    /// Model Exchange: sets the continuous states.
    #[inline]
    pub(crate) unsafe fn set_states(&self, c: Component, x: &[f64]) -> RawStatus {
        match self {
            Binding::V2(a) => (a.me.as_ref().expect("Model Exchange functions").set_states)(c, x.as_ptr(), x.len()),
            Binding::V3(a) => (a.me.as_ref().expect("Model Exchange functions").set_states)(c, x.as_ptr(), x.len()),
        }
    }

    /// Model Exchange: gets the continuous states.
    #[inline]
    pub(crate) unsafe fn get_states(&self, c: Component, x: &mut [f64]) -> RawStatus {
        match self {
            Binding::V2(a) => (a.me.as_ref().expect("Model Exchange functions").get_states)(c, x.as_mut_ptr(), x.len()),
            Binding::V3(a) => (a.me.as_ref().expect("Model Exchange functions").get_states)(c, x.as_mut_ptr(), x.len()),
        }
    }

    /// Model Exchange: gets the state derivatives.
    #[inline]
    pub(crate) unsafe fn get_derivatives(&self, c: Component, dx: &mut [f64]) -> RawStatus {
        match self {
            Binding::V2(a) => {
                (a.me.as_ref().expect("Model Exchange functions").get_derivatives)(c, dx.as_mut_ptr(), dx.len())
            }
            Binding::V3(a) => {
                (a.me.as_ref().expect("Model Exchange functions").get_derivatives)(c, dx.as_mut_ptr(), dx.len())
            }
        }
    }

    /// Model Exchange, FMI 3.0: the number of continuous states the instance reports (`None`
    /// for FMI 2.0, which has no such call).
    pub(crate) unsafe fn number_of_states(&self, c: Component) -> Option<(RawStatus, usize)> {
        match self {
            Binding::V2(_) => None,
            Binding::V3(a) => {
                let mut n = 0usize;
                let s = (a.me.as_ref().expect("Model Exchange functions").number_of_states)(c, &mut n);
                Some((s, n))
            }
        }
    }

    /// Model Exchange: the integrator step to the current time is complete.
    #[inline]
    pub(crate) unsafe fn completed_integrator_step(&self, c: Component) -> (RawStatus, StepFlags) {
        match self {
            Binding::V2(a) => {
                let (mut e, mut t) = (0, 0);
                let s =
                    (a.me.as_ref().expect("Model Exchange functions").completed_integrator_step)(c, 1, &mut e, &mut t);
                (s, StepFlags { enter_event: b2(e), terminate: b2(t), early: false })
            }
            Binding::V3(a) => {
                let (mut e, mut t) = (false, false);
                let s = (a.me.as_ref().expect("Model Exchange functions").completed_integrator_step)(
                    c, true, &mut e, &mut t,
                );
                (s, StepFlags { enter_event: e, terminate: t, early: false })
            }
        }
    }

    /// Model Exchange: enters event mode.
    pub(crate) unsafe fn enter_event_mode(&self, c: Component) -> RawStatus {
        match self {
            Binding::V2(a) => (a.me.as_ref().expect("Model Exchange functions").enter_event_mode)(c),
            Binding::V3(a) => (a.me.as_ref().expect("Model Exchange functions").enter_event_mode)(c),
        }
    }

    /// Model Exchange: one round of the event iteration (`fmi2NewDiscreteStates`,
    /// `fmi3UpdateDiscreteStates`).
    pub(crate) unsafe fn new_discrete_states(&self, c: Component) -> (RawStatus, Discrete) {
        match self {
            Binding::V2(a) => {
                let mut info = EventInfo::default();
                let s = (a.me.as_ref().expect("Model Exchange functions").new_discrete_states)(c, &mut info);
                (
                    s,
                    Discrete {
                        needed: b2(info.new_discrete_states_needed),
                        terminate: b2(info.terminate_simulation),
                        values_changed: b2(info.values_changed),
                    },
                )
            }
            Binding::V3(a) => {
                let (mut needed, mut terminate, mut nominals, mut values, mut next_defined, mut next) =
                    (false, false, false, false, false, 0.0);
                let s = (a.me.as_ref().expect("Model Exchange functions").update_discrete_states)(
                    c,
                    &mut needed,
                    &mut terminate,
                    &mut nominals,
                    &mut values,
                    &mut next_defined,
                    &mut next,
                );
                (s, Discrete { needed, terminate, values_changed: values })
            }
        }
    }

    /// Model Exchange: enters continuous-time mode.
    pub(crate) unsafe fn enter_continuous_time_mode(&self, c: Component) -> RawStatus {
        match self {
            Binding::V2(a) => (a.me.as_ref().expect("Model Exchange functions").enter_continuous_time_mode)(c),
            Binding::V3(a) => (a.me.as_ref().expect("Model Exchange functions").enter_continuous_time_mode)(c),
        }
    }

    /// Co-Simulation, FMI 2.0 with `canInterpolateInputs`: the input ramp over the next step.
    /// FMI 3.0 has no input derivatives: OK, nothing called.
    #[inline]
    pub(crate) unsafe fn set_input_derivatives(
        &self,
        c: Component,
        vrs: &[ValueReference],
        orders: &[c_int],
        du: &[f64],
    ) -> RawStatus {
        match self {
            Binding::V2(a) => match a.cs.as_ref().and_then(|cs| cs.set_input_derivatives) {
                Some(f) => f(c, vrs.as_ptr(), vrs.len(), orders.as_ptr(), du.as_ptr()),
                None => 0,
            },
            Binding::V3(_) => 0,
        }
    }

    /// Co-Simulation: one communication step from `t0` of `h`.
    #[inline]
    pub(crate) unsafe fn do_step(&self, c: Component, t0: f64, h: f64) -> (RawStatus, StepFlags) {
        match self {
            Binding::V2(a) => {
                let s = (a.cs.as_ref().expect("Co-Simulation functions").do_step)(c, t0, h, 1);
                (s, StepFlags::default())
            }
            Binding::V3(a) => {
                let (mut event, mut terminate, mut early, mut last) = (false, false, false, 0.0);
                let s = (a.cs.as_ref().expect("Co-Simulation functions").do_step)(
                    c,
                    t0,
                    h,
                    true,
                    &mut event,
                    &mut terminate,
                    &mut early,
                    &mut last,
                );
                (s, StepFlags { enter_event: false, terminate, early })
            }
        }
    }
}
