//! rigloop's rig model: the generic lumped-parameter model (`model`), built from a scenario
//! (`spec`) or a preset (`presets`), the RK4 integrator (the scheme `rk4`, the
//! general and pattern kernels, the `simulator` that picks one; its step check is the
//! `rigloop-stability` crate), sensor noise (`noise`), the simulated rig that plays drive cycles (`rig`) and
//! the simulated road target (`target`). Pure library code: no IPC, no files; the plant process
//! (`plant/process`) runs it behind shared memory.

pub mod elements;
mod general;
pub mod model;
pub mod noise;
mod nonsmooth;
pub mod pattern;
pub mod presets;
pub mod rig;
pub mod rk4;
pub mod simulator;
pub mod spec;
pub mod target;

pub use model::{Model, ModelError};
pub use rig::{SensorNoise, SimulatedRig};
pub use rk4::Diverged;
pub use simulator::{SimError, Simulator};
pub use target::SimulatedTarget;
