//! rigloop's rig: the generic lumped-parameter model, its presets, the RK4 integrator with its
//! step check, measurement noise and the simulated rig. Pure library code, no IPC.

pub mod model;
pub mod noise;
pub mod presets;
pub mod rig;
pub mod simulator;
pub mod stability;

pub use model::{Model, ModelError};
pub use rig::{SensorNoise, SimulatedRig};
pub use simulator::{Diverged, Simulator};
