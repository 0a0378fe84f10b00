//! Errors at the command line: one sentence each, with the exit code of `docs/cli.md` (2 bad
//! input or configuration, 3 runtime failure). This is the binary's context layer: library
//! errors are typed, and each is classified here once.

use std::fmt;

/// A command failure with its exit code.
#[derive(Debug)]
pub struct CliError {
    /// 2 for bad input, 3 for a runtime failure.
    pub code: u8,
    /// One sentence naming the file, key or byte offset.
    pub message: String,
}

impl CliError {
    /// Bad input or configuration (exit 2).
    pub fn input(e: impl fmt::Display) -> CliError {
        CliError { code: 2, message: e.to_string() }
    }

    /// A runtime failure (exit 3).
    pub fn runtime(e: impl fmt::Display) -> CliError {
        CliError { code: 3, message: e.to_string() }
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for CliError {}

impl From<rigloop_estimator::SetupError> for CliError {
    fn from(e: rigloop_estimator::SetupError) -> Self {
        CliError::input(e)
    }
}
