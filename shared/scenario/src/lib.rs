//! rigloop's scenario vocabulary: every key of a campaign parsed strictly and validated with one
//! sentence naming the key (`scenario`), the built-in cases (`builtin`), the seed-derived random
//! streams that make one process and three give the same drive (`rng`), and what a campaign asks
//! of a rig (`play`). Pure data and parsing: no IPC, no files beyond reading a scenario.
//!
//! The keys are documented in `docs/scenario.md`.

pub mod builtin;
pub mod keys;
pub mod play;
pub mod realtime;
pub mod rng;
pub mod scenario;

pub use play::{Phase, PlayRequest, Rig, RigError};
pub use scenario::{Override, Scenario, ScenarioError};
