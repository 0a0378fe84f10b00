//! The FMI 2.0 C ABI, declared by hand (the standard's `fmi2FunctionTypes.h`) and resolved
//! from the FMU's shared library with `libloading`: only the functions rigloop calls, the Model
//! Exchange ones or the Co-Simulation ones as the interface in use needs.

use crate::description::Interface;
use std::ffi::{c_char, c_int, c_void};

/// `fmi2Component`.
pub(crate) type Component = *mut c_void;
/// `fmi2Status` as returned (an `int`-sized enum).
pub(crate) type RawStatus = c_int;
/// `fmi2ValueReference`.
pub(crate) type ValueReference = u32;

/// `fmi2CallbackLogger`: variadic, defined in C (`c/logger.c`).
pub(crate) type Logger = unsafe extern "C" fn(*mut c_void, *const c_char, c_int, *const c_char, *const c_char, ...);

extern "C" {
    /// Formats error and fatal messages into the [`Sink`] passed as componentEnvironment.
    pub(crate) fn rigloop_fmi2_logger(
        env: *mut c_void,
        instance: *const c_char,
        status: c_int,
        category: *const c_char,
        message: *const c_char,
        ...
    );
}

/// Where the logger writes an instance's last error message (`rigloop_fmi2_sink` in C).
#[repr(C)]
pub(crate) struct Sink {
    pub(crate) message: [c_char; 1024],
}

/// `fmi2CallbackFunctions`.
#[repr(C)]
pub(crate) struct CallbackFunctions {
    pub(crate) logger: Logger,
    pub(crate) allocate_memory: unsafe extern "C" fn(usize, usize) -> *mut c_void,
    pub(crate) free_memory: unsafe extern "C" fn(*mut c_void),
    pub(crate) step_finished: Option<unsafe extern "C" fn(*mut c_void, c_int)>,
    pub(crate) component_environment: *mut c_void,
}

/// `fmi2EventInfo`.
#[repr(C)]
#[derive(Default)]
pub(crate) struct EventInfo {
    pub(crate) new_discrete_states_needed: c_int,
    pub(crate) terminate_simulation: c_int,
    pub(crate) nominals_changed: c_int,
    pub(crate) values_changed: c_int,
    pub(crate) next_event_time_defined: c_int,
    pub(crate) next_event_time: f64,
}

type Instantiate = unsafe extern "C" fn(
    *const c_char,
    c_int,
    *const c_char,
    *const c_char,
    *const CallbackFunctions,
    c_int,
    c_int,
) -> Component;
type Free = unsafe extern "C" fn(Component);
type Setup = unsafe extern "C" fn(Component, c_int, f64, f64, c_int, f64) -> RawStatus;
type Plain = unsafe extern "C" fn(Component) -> RawStatus;
type SetReal = unsafe extern "C" fn(Component, *const ValueReference, usize, *const f64) -> RawStatus;
type GetReal = unsafe extern "C" fn(Component, *const ValueReference, usize, *mut f64) -> RawStatus;
type SetTime = unsafe extern "C" fn(Component, f64) -> RawStatus;
type SetStates = unsafe extern "C" fn(Component, *const f64, usize) -> RawStatus;
type GetStates = unsafe extern "C" fn(Component, *mut f64, usize) -> RawStatus;
type Completed = unsafe extern "C" fn(Component, c_int, *mut c_int, *mut c_int) -> RawStatus;
type NewDiscrete = unsafe extern "C" fn(Component, *mut EventInfo) -> RawStatus;
type DoStep = unsafe extern "C" fn(Component, f64, f64, c_int) -> RawStatus;
type SetInputDerivatives =
    unsafe extern "C" fn(Component, *const ValueReference, usize, *const c_int, *const f64) -> RawStatus;
type GetVersion = unsafe extern "C" fn() -> *const c_char;

/// The Model Exchange functions.
pub(crate) struct MeApi {
    pub(crate) set_time: SetTime,
    pub(crate) set_states: SetStates,
    pub(crate) get_states: GetStates,
    pub(crate) get_derivatives: GetStates,
    pub(crate) completed_integrator_step: Completed,
    pub(crate) enter_event_mode: Plain,
    pub(crate) new_discrete_states: NewDiscrete,
    pub(crate) enter_continuous_time_mode: Plain,
}

/// The Co-Simulation functions.
pub(crate) struct CsApi {
    pub(crate) do_step: DoStep,
    pub(crate) set_input_derivatives: Option<SetInputDerivatives>,
}

/// The functions of one loaded FMU library, with the library kept loaded while they live.
pub(crate) struct Api {
    pub(crate) instantiate: Instantiate,
    pub(crate) free_instance: Free,
    pub(crate) setup_experiment: Setup,
    pub(crate) enter_initialization_mode: Plain,
    pub(crate) exit_initialization_mode: Plain,
    pub(crate) reset: Plain,
    pub(crate) set_real: SetReal,
    pub(crate) get_real: GetReal,
    pub(crate) me: Option<MeApi>,
    pub(crate) cs: Option<CsApi>,
    _library: libloading::Library,
}

impl std::fmt::Debug for Api {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Api { .. }")
    }
}

impl Api {
    /// Loads the library at `path` and resolves the functions `interface` needs; `interpolate`
    /// asks for `fmi2SetRealInputDerivatives` too. Returns the FMU's `fmi2GetVersion` with it.
    ///
    /// # Safety
    /// Loading a shared library runs its initialisers: the caller vouches for the file (an
    /// FMU that passed validation, from a place its operator chose).
    pub(crate) unsafe fn load(
        path: &std::path::Path,
        interface: Interface,
        interpolate: bool,
    ) -> Result<(Api, String), String> {
        let library = libloading::Library::new(path).map_err(|e| e.to_string())?;
        macro_rules! sym {
            ($name:literal) => {
                *library.get(concat!($name, "\0").as_bytes()).map_err(|_| format!("it does not export {}", $name))?
            };
        }
        let get_version: GetVersion = sym!("fmi2GetVersion");
        let version_ptr = get_version();
        let version = if version_ptr.is_null() {
            String::new()
        } else {
            std::ffi::CStr::from_ptr(version_ptr).to_string_lossy().into_owned()
        };
        let me = match interface {
            Interface::ModelExchange => Some(MeApi {
                set_time: sym!("fmi2SetTime"),
                set_states: sym!("fmi2SetContinuousStates"),
                get_states: sym!("fmi2GetContinuousStates"),
                get_derivatives: sym!("fmi2GetDerivatives"),
                completed_integrator_step: sym!("fmi2CompletedIntegratorStep"),
                enter_event_mode: sym!("fmi2EnterEventMode"),
                new_discrete_states: sym!("fmi2NewDiscreteStates"),
                enter_continuous_time_mode: sym!("fmi2EnterContinuousTimeMode"),
            }),
            Interface::CoSimulation => None,
        };
        let cs = match interface {
            Interface::CoSimulation => Some(CsApi {
                do_step: sym!("fmi2DoStep"),
                set_input_derivatives: if interpolate { Some(sym!("fmi2SetRealInputDerivatives")) } else { None },
            }),
            Interface::ModelExchange => None,
        };
        let api = Api {
            instantiate: sym!("fmi2Instantiate"),
            free_instance: sym!("fmi2FreeInstance"),
            setup_experiment: sym!("fmi2SetupExperiment"),
            enter_initialization_mode: sym!("fmi2EnterInitializationMode"),
            exit_initialization_mode: sym!("fmi2ExitInitializationMode"),
            reset: sym!("fmi2Reset"),
            set_real: sym!("fmi2SetReal"),
            get_real: sym!("fmi2GetReal"),
            me,
            cs,
            _library: library,
        };
        Ok((api, version))
    }
}
