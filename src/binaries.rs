//! Where the `rigloop` command finds the binaries it starts (the pipeline processes and
//! `rigloop-bridge`): beside its own executable, so a build's binaries run together.

use crate::error::CliError;
use std::path::PathBuf;

/// The directory holding the pipeline binaries: that of the running executable.
pub fn binary_dir() -> Result<PathBuf, CliError> {
    rigloop_launch::binary_dir().map_err(|e| CliError::runtime(format!("cannot locate the rigloop executable: {e}")))
}

/// The path of binary `name` beside this executable, or the sentence that says how to build it.
pub fn binary(name: &str) -> Result<PathBuf, CliError> {
    let bin = binary_dir()?.join(name);
    if !bin.is_file() {
        return Err(CliError::runtime(format!(
            "{} is missing: build the pipeline binaries with `cargo build --release --workspace --bins`",
            bin.display()
        )));
    }
    Ok(bin)
}
