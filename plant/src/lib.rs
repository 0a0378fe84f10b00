//! rigloop's rig: the generic lumped-parameter model, its presets, the RK4 integrator with its
//! step check, measurement noise and the simulated rig: pure library code, no IPC, except [`pipeline`], the
//! plant process's block loop over iceoryx2 (behind the `rigloop-plant` binary).

pub mod model;
pub mod noise;
pub mod pipeline;
pub mod presets;
pub mod rig;
pub mod simulator;
pub mod stability;

pub use model::{Model, ModelError};
pub use rig::{SensorNoise, SimulatedRig};
pub use simulator::{Diverged, Simulator};
