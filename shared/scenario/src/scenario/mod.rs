//! Scenario files: every key of a rigloop campaign, parsed strictly (the types, `spec.rs`),
//! validated with one sentence per problem naming the key (`validate.rs`), and overridable with
//! `--set KEY=VALUE` / `--unset KEY` (`overrides.rs`).

mod overrides;
mod spec;
mod validate;

pub use overrides::{apply_overrides, Override};
pub use spec::*;

/// A scenario error: one sentence naming the file and key.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The text is not valid TOML.
    #[error("{file}: {message}")]
    Syntax {
        /// Where the text came from.
        file: String,
        /// The parser's words, with line and column.
        message: String,
    },
    /// A key is unknown, of the wrong type or has an invalid value.
    #[error("{file}: {key}: {message}")]
    Invalid {
        /// Where the text came from.
        file: String,
        /// The dotted key.
        key: String,
        /// What is wrong with it.
        message: String,
    },
    /// A `--set`/`--unset` argument is malformed.
    #[error("{0}")]
    Override(String),
    /// The scenario could not be written as TOML (a value TOML cannot hold).
    #[error("the scenario cannot be written as TOML: {0}")]
    Serialise(String),
    /// No built-in scenario of that name.
    #[error("no built-in scenario named '{0}' (rigloop scenarios lists them)")]
    UnknownScenario(String),
    /// The scenario file could not be read.
    #[error("{file}: {source}")]
    Io {
        /// The file.
        file: String,
        /// The I/O error.
        source: std::io::Error,
    },
}

impl Scenario {
    /// Parses scenario text (`file` names it in errors), applies overrides, and validates.
    pub fn from_toml_str(text: &str, file: &str, overrides: &[Override]) -> Result<Scenario, ScenarioError> {
        let mut table: toml::Table = text.parse().map_err(|e: toml::de::Error| ScenarioError::Syntax {
            file: file.to_string(),
            message: syntax_message(text, &e),
        })?;
        apply_overrides(&mut table, overrides)?;
        Self::from_table(table, file)
    }

    /// Deserialises an already-parsed table and validates it.
    pub fn from_table(table: toml::Table, file: &str) -> Result<Scenario, ScenarioError> {
        let value = toml::Value::Table(table);
        let scenario: Scenario = serde_path_to_error::deserialize(value).map_err(|e| {
            let path = e.path().to_string();
            let inner = e.into_inner();
            let message = inner.message().trim().to_string();
            let mut key = if path == "." || path.is_empty() { "scenario".to_string() } else { path };
            // An unknown field is named by its full dotted key (`iteration.gane`), not its table.
            if let Some(field) = message.strip_prefix("unknown field `").and_then(|m| m.split('`').next()) {
                if key == "scenario" {
                    key = field.to_string();
                } else if key != field && !key.ends_with(&format!(".{field}")) {
                    key = format!("{key}.{field}");
                }
            }
            ScenarioError::Invalid { file: file.to_string(), key, message }
        })?;
        scenario.validate(file)?;
        Ok(scenario)
    }

    /// Reads and parses a scenario file.
    pub fn from_file(path: &std::path::Path, overrides: &[Override]) -> Result<Scenario, ScenarioError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Io { file: file.clone(), source })?;
        Self::from_toml_str(&text, &file, overrides)
    }

    /// The scenario as TOML text; [`Scenario::from_toml_str`] reads it back to an equal scenario.
    pub fn to_toml(&self) -> Result<String, ScenarioError> {
        toml::to_string(self).map_err(|e| ScenarioError::Serialise(e.to_string()))
    }

    /// The sample interval; defaults to 0.01 s when neither the file nor a target sets it.
    pub fn dt(&self) -> f64 {
        self.dt.unwrap_or(0.01)
    }

    /// Samples per drive cycle; defaults to 4096.
    pub fn samples(&self) -> usize {
        self.samples.unwrap_or(4096)
    }
}

fn syntax_message(text: &str, e: &toml::de::Error) -> String {
    let msg = e.message().trim().replace('\n', " ");
    match e.span() {
        Some(span) => {
            let line = text[..span.start.min(text.len())].matches('\n').count() + 1;
            format!("line {line}: {msg}")
        }
        None => msg,
    }
}
