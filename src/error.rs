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
    /// Blocks lost in the sequence gap that ended a `run` (its `--json` error object's
    /// `lost_blocks`); `None` for every other failure.
    pub lost_blocks: Option<u64>,
}

impl CliError {
    /// A failure with exit code `code` and sentence `message`.
    pub fn new(code: u8, message: impl Into<String>) -> CliError {
        CliError { code, message: message.into(), lost_blocks: None }
    }

    /// Bad input or configuration (exit 2).
    pub fn input(e: impl fmt::Display) -> CliError {
        CliError::new(2, e.to_string())
    }

    /// A runtime failure (exit 3).
    pub fn runtime(e: impl fmt::Display) -> CliError {
        CliError::new(3, e.to_string())
    }

    /// The `--json` error object: `status`, `exit_code`, `message`, and `lost_blocks` when the
    /// failure was a sequence gap (`docs/cli.md`).
    pub fn to_json(&self) -> serde_json::Value {
        let mut o = serde_json::json!({ "status": "error", "exit_code": self.code, "message": self.message });
        if let Some(n) = self.lost_blocks {
            o["lost_blocks"] = n.into();
        }
        o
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_json_error_object_has_lost_blocks_only_after_a_gap() {
        let plain = CliError::runtime("it broke").to_json();
        assert_eq!(plain, serde_json::json!({"status": "error", "exit_code": 3, "message": "it broke"}));
        let gap = CliError { lost_blocks: Some(2), ..CliError::new(3, "sequence gap") }.to_json();
        assert_eq!(gap["lost_blocks"], 2);
        assert_eq!((gap["status"].as_str(), gap["exit_code"].as_u64()), (Some("error"), Some(3)));
    }
}
