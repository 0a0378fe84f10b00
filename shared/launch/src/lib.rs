//! How the supervisor (`rigloop run`, or the rig host) starts a pipeline process: the command line
//! every process takes ([`ProcessArgs`], with the run [`Mode`] and [`WaitMode`]) and the grammar of
//! the faults it may be told to inject ([`FaultSpec`]). One type writes each and reads it back, so
//! the supervisor and its children cannot drift apart.
//!
//! The command line is described in `docs/protocol.md`, the faults in `docs/reliability.md`.

pub mod args;
pub mod fault;

pub use args::{ArgsError, Mode, ProcessArgs, WaitMode};
pub use fault::{FaultAction, FaultSpec, FaultSpecError, Role};

use std::path::PathBuf;

/// The directory holding rigloop's binaries: that of the running executable. The supervisor and
/// the rig host start the pipeline processes from there, so a build's binaries run together.
pub fn binary_dir() -> std::io::Result<PathBuf> {
    let exe = std::env::current_exe()?;
    Ok(exe.parent().map(PathBuf::from).unwrap_or_default())
}
