//! FMI 2.0 FMUs as rigloop's plant (issue 21). Pure library code: no IPC, no scenario types.
//!
//! - [`archive`]: the FMU file, its `modelDescription.xml` read and checked without loading
//!   any code, unpacked into a private temporary directory for the loader;
//! - [`description`]: what rigloop reads of `modelDescription.xml`;
//! - [`plant`]: [`FmuPlant`] validates a scenario's FMU plant against the description, then
//!   loads the library; [`FmuSimulator`] plays drives on one instance, Model Exchange
//!   integrated with rigloop's own fixed-step RK4, Co-Simulation one `fmi2DoStep` per sample;
//! - [`example`]: the example FMUs built from the C sources in `c/`.
//!
//! The FMI 2.0 C ABI is declared by hand in `ffi` and resolved with `libloading` (no bindgen,
//! so no libclang at build time); the variadic logger callback is the C function in
//! `c/logger.c`. FMI 3.0 FMUs are refused by their version.

#![warn(missing_docs)]

pub mod archive;
pub mod description;
pub mod error;
pub mod example;
mod ffi;
pub mod plant;

pub use archive::Fmu;
pub use description::{Interface, ModelDescription, VarType, Variable};
pub use error::{FmuError, Role, Status};
pub use plant::{FmuPlant, FmuSimulator, PlantConfig};
