//! The rigloop orchestrator library: command implementations behind the `rigloop` binary.

pub mod plots;
