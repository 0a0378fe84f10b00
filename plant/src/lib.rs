//! rigloop's rig model: the generic lumped-parameter model (`model`), built from a scenario
//! (`spec`) or a preset (`presets`), the RK4 integrator (`simulator`; its step check is the
//! `rigloop-stability` crate), sensor noise (`noise`), the simulated rig that plays drive cycles (`rig`) and
//! the simulated road target (`target`). Pure library code: no IPC, no files; the plant process
//! (`plant/process`) runs it behind shared memory.

pub mod model;
pub mod noise;
pub mod pattern;
pub mod presets;
pub mod reference;
pub mod rig;
pub mod simulator;
pub mod spec;
pub mod target;

pub use model::{Model, ModelError};
pub use rig::{SensorNoise, SimulatedRig};
pub use simulator::{Diverged, Simulator};
pub use target::SimulatedTarget;
