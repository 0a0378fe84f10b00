//! The FMI 3.0 C ABI, declared by hand (the standard's `fmi3FunctionTypes.h`) and resolved from
//! the FMU's shared library with `libloading`: only the functions rigloop calls, the Model
//! Exchange ones or the Co-Simulation ones as the interface in use needs. FMI 3.0's logger is
//! not variadic, so it is the Rust function [`log_message`].

use crate::description::Interface;
use crate::ffi::{Component, RawStatus, Sink, ValueReference};
use std::ffi::{c_char, c_int, c_void};

/// `fmi3LogMessageCallback`.
pub(crate) type LogMessage = unsafe extern "C" fn(*mut c_void, c_int, *const c_char, *const c_char);
/// `fmi3IntermediateUpdateCallback` (rigloop passes none).
type IntermediateUpdate = unsafe extern "C" fn(*mut c_void, f64, bool, bool, bool, bool, *mut bool, *mut f64);

/// Copies the message of an `fmi3Error` (3) or `fmi3Fatal` (4) into the [`Sink`] passed as
/// instanceEnvironment, truncated to fit; other messages are dropped.
pub(crate) unsafe extern "C" fn log_message(
    env: *mut c_void,
    status: c_int,
    _category: *const c_char,
    message: *const c_char,
) {
    if env.is_null() || message.is_null() || status < 3 {
        return;
    }
    // SAFETY: `env` is the boxed Sink the instance was created with; `message` is a C string.
    let sink = unsafe { &mut *env.cast::<Sink>() };
    let bytes = unsafe { std::ffi::CStr::from_ptr(message) }.to_bytes();
    let n = bytes.len().min(sink.message.len() - 1);
    for (d, s) in sink.message.iter_mut().zip(&bytes[..n]) {
        *d = *s as c_char;
    }
    sink.message[n] = 0;
}

type InstantiateMe =
    unsafe extern "C" fn(*const c_char, *const c_char, *const c_char, bool, bool, *mut c_void, LogMessage) -> Component;
type InstantiateCs = unsafe extern "C" fn(
    *const c_char,
    *const c_char,
    *const c_char,
    bool,
    bool,
    bool,
    bool,
    *const ValueReference,
    usize,
    *mut c_void,
    LogMessage,
    Option<IntermediateUpdate>,
) -> Component;
type Free = unsafe extern "C" fn(Component);
type EnterInit = unsafe extern "C" fn(Component, bool, f64, f64, bool, f64) -> RawStatus;
type Plain = unsafe extern "C" fn(Component) -> RawStatus;
type SetFloat64 = unsafe extern "C" fn(Component, *const ValueReference, usize, *const f64, usize) -> RawStatus;
type GetFloat64 = unsafe extern "C" fn(Component, *const ValueReference, usize, *mut f64, usize) -> RawStatus;
type SetTime = unsafe extern "C" fn(Component, f64) -> RawStatus;
type SetStates = unsafe extern "C" fn(Component, *const f64, usize) -> RawStatus;
type GetStates = unsafe extern "C" fn(Component, *mut f64, usize) -> RawStatus;
type NumberOfStates = unsafe extern "C" fn(Component, *mut usize) -> RawStatus;
type Completed = unsafe extern "C" fn(Component, bool, *mut bool, *mut bool) -> RawStatus;
type UpdateDiscrete =
    unsafe extern "C" fn(Component, *mut bool, *mut bool, *mut bool, *mut bool, *mut bool, *mut f64) -> RawStatus;
type DoStep = unsafe extern "C" fn(Component, f64, f64, bool, *mut bool, *mut bool, *mut bool, *mut f64) -> RawStatus;
type GetVersion = unsafe extern "C" fn() -> *const c_char;

/// The Model Exchange functions.
pub(crate) struct MeApi {
    pub(crate) instantiate: InstantiateMe,
    pub(crate) set_time: SetTime,
    pub(crate) set_states: SetStates,
    pub(crate) get_states: GetStates,
    pub(crate) get_derivatives: GetStates,
    pub(crate) number_of_states: NumberOfStates,
    pub(crate) completed_integrator_step: Completed,
    pub(crate) enter_event_mode: Plain,
    pub(crate) update_discrete_states: UpdateDiscrete,
    pub(crate) enter_continuous_time_mode: Plain,
}

/// The Co-Simulation functions.
pub(crate) struct CsApi {
    pub(crate) instantiate: InstantiateCs,
    pub(crate) do_step: DoStep,
}

/// The functions of one loaded FMI 3.0 library, with the library kept loaded while they live.
pub(crate) struct Api {
    pub(crate) free_instance: Free,
    pub(crate) enter_initialization_mode: EnterInit,
    pub(crate) exit_initialization_mode: Plain,
    pub(crate) reset: Plain,
    pub(crate) set_float64: SetFloat64,
    pub(crate) get_float64: GetFloat64,
    pub(crate) me: Option<MeApi>,
    pub(crate) cs: Option<CsApi>,
    _library: libloading::Library,
}

impl Api {
    /// Loads the library at `path` and resolves the functions `interface` needs. Returns the
    /// FMU's `fmi3GetVersion` with it.
    ///
    /// # Safety
    /// Loading a shared library runs its initialisers: the caller vouches for the file (an
    /// FMU that passed validation, from a place its operator chose).
    pub(crate) unsafe fn load(path: &std::path::Path, interface: Interface) -> Result<(Api, String), String> {
        let library = libloading::Library::new(path).map_err(|e| e.to_string())?;
        macro_rules! sym {
            ($name:literal) => {
                *library.get(concat!($name, "\0").as_bytes()).map_err(|_| format!("it does not export {}", $name))?
            };
        }
        let get_version: GetVersion = sym!("fmi3GetVersion");
        let version_ptr = get_version();
        let version = if version_ptr.is_null() {
            String::new()
        } else {
            std::ffi::CStr::from_ptr(version_ptr).to_string_lossy().into_owned()
        };
        let me = match interface {
            Interface::ModelExchange => Some(MeApi {
                instantiate: sym!("fmi3InstantiateModelExchange"),
                set_time: sym!("fmi3SetTime"),
                set_states: sym!("fmi3SetContinuousStates"),
                get_states: sym!("fmi3GetContinuousStates"),
                get_derivatives: sym!("fmi3GetContinuousStateDerivatives"),
                number_of_states: sym!("fmi3GetNumberOfContinuousStates"),
                completed_integrator_step: sym!("fmi3CompletedIntegratorStep"),
                enter_event_mode: sym!("fmi3EnterEventMode"),
                update_discrete_states: sym!("fmi3UpdateDiscreteStates"),
                enter_continuous_time_mode: sym!("fmi3EnterContinuousTimeMode"),
            }),
            Interface::CoSimulation => None,
        };
        let cs = match interface {
            Interface::CoSimulation => {
                Some(CsApi { instantiate: sym!("fmi3InstantiateCoSimulation"), do_step: sym!("fmi3DoStep") })
            }
            Interface::ModelExchange => None,
        };
        let api = Api {
            free_instance: sym!("fmi3FreeInstance"),
            enter_initialization_mode: sym!("fmi3EnterInitializationMode"),
            exit_initialization_mode: sym!("fmi3ExitInitializationMode"),
            reset: sym!("fmi3Reset"),
            set_float64: sym!("fmi3SetFloat64"),
            get_float64: sym!("fmi3GetFloat64"),
            me,
            cs,
            _library: library,
        };
        Ok((api, version))
    }
}
