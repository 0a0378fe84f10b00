//! FMI 2.0 and FMI 3.0 FMUs as rigloop's plant (issue 21). Pure library code: no IPC, no
//! scenario types.
//!
//! - [`archive`]: the FMU file, its `modelDescription.xml` read and checked without loading
//!   any code, unpacked into a private temporary directory for the loader;
//! - [`description`]: what rigloop reads of `modelDescription.xml`;
//! - [`plant`]: [`FmuPlant`] validates a scenario's FMU plant against the description, then
//!   loads the library; [`FmuSimulator`] plays drives on one instance, Model Exchange
//!   integrated with rigloop's own fixed-step RK4, Co-Simulation one `fmi2DoStep` (or
//!   `fmi3DoStep`) per sample;
//! - [`example`]: the example FMUs built from the C sources in `c/`.
//!
//! The FMI 2.0 C ABI is declared by hand in `ffi`, the FMI 3.0 one in `ffi3`, both resolved
//! with `libloading` (no bindgen, so no libclang at build time); `binding` puts the two behind
//! one internal type so the plant logic is written once. FMI 2.0's variadic logger callback is
//! the C function in `c/logger.c`; FMI 3.0's is a Rust function. Other FMI versions are refused
//! by their version.

#![warn(missing_docs)]

pub mod archive;
mod binding;
pub mod description;
pub mod error;
pub mod example;
mod ffi;
mod ffi3;
pub mod plant;

pub use archive::Fmu;
pub use description::{Interface, ModelDescription, VarType, Variable};
pub use error::{FmuError, Role, Status};
pub use plant::{FmuPlant, FmuSimulator, PlantConfig};
