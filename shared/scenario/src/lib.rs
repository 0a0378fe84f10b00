//! rigloop's scenario vocabulary: every key of a campaign parsed strictly and validated with one
//! sentence naming the key (`scenario`), the built-in cases (`builtin`), and the seed-derived random
//! streams that make one process and three give the same drive (`rng`). Pure data and
//! parsing: no IPC, no files beyond reading a scenario. What a campaign asks of a rig is the
//! `rigloop-rig` crate.
//!
//! The keys are documented in `docs/scenario.md`.

pub mod acceptance;
pub mod builtin;
pub mod keys;
pub mod realtime;
pub mod rng;
pub mod scenario;

pub use scenario::{Override, Scenario, ScenarioError};
