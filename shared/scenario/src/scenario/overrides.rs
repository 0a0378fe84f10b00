//! `--set KEY=VALUE` and `--unset KEY`: parsed against the schema's keys and applied to the
//! scenario's TOML table before it is deserialised, so an override is checked like the file.

use super::ScenarioError;

/// A `--set KEY=VALUE` or `--unset KEY` argument.
#[derive(Debug, Clone, PartialEq)]
pub enum Override {
    /// Sets a dotted key to a TOML value.
    Set(String, toml::Value),
    /// Removes a dotted key so the default applies.
    Unset(String),
}

impl Override {
    /// Parses `KEY=VALUE` (VALUE in TOML syntax; a bare word is taken as a string).
    pub fn parse_set(arg: &str) -> Result<Override, ScenarioError> {
        let (key, value) =
            arg.split_once('=').ok_or_else(|| ScenarioError::Override(format!("--set {arg}: expected KEY=VALUE")))?;
        let key = key.trim();
        check_key(key, "--set")?;
        let value = value.trim();
        let parsed: Result<toml::Table, _> = format!("v = {value}").parse::<toml::Table>();
        if value.parse::<f64>().is_ok_and(|x| x.is_infinite()) && !value.to_ascii_lowercase().contains("inf") {
            return Err(ScenarioError::Override(format!(
                "--set {key}: {value} is out of the range of a 64-bit floating-point number"
            )));
        }
        let v = match parsed {
            Ok(mut t) => t.remove("v").unwrap_or(toml::Value::String(value.to_string())),
            Err(_) if !value.is_empty() && value.chars().all(|c| c.is_ascii_alphanumeric() || "-_./".contains(c)) => {
                toml::Value::String(value.to_string())
            }
            Err(e) => {
                return Err(ScenarioError::Override(format!(
                    "--set {key}: value '{value}' is not valid TOML ({})",
                    e.message().trim()
                )))
            }
        };
        Ok(Override::Set(key.to_string(), v))
    }

    /// Parses `KEY` of `--unset KEY`; the key must be one the schema knows.
    pub fn parse_unset(arg: &str) -> Result<Override, ScenarioError> {
        let key = arg.trim();
        if let Some((k, _)) = key.split_once('=') {
            return Err(ScenarioError::Override(format!(
                "--unset {key}: takes a key only, not KEY=VALUE (to give {} a value use --set {key})",
                k.trim()
            )));
        }
        check_key(key, "--unset")?;
        if !crate::keys::is_known(key) {
            return Err(ScenarioError::Override(format!(
                "--unset {key}: no such scenario key (docs/scenario.md lists them)"
            )));
        }
        Ok(Override::Unset(key.to_string()))
    }
}

fn check_key(key: &str, flag: &str) -> Result<(), ScenarioError> {
    if key.is_empty() || key.split('.').any(|p| p.is_empty()) {
        return Err(ScenarioError::Override(format!("{flag} '{key}': not a dotted key such as iteration.gain")));
    }
    Ok(())
}

/// Applies overrides to a parsed scenario table, creating intermediate tables as needed.
pub fn apply_overrides(table: &mut toml::Table, overrides: &[Override]) -> Result<(), ScenarioError> {
    for o in overrides {
        match o {
            Override::Set(key, value) => {
                let parts: Vec<&str> = key.split('.').collect();
                let mut t = &mut *table;
                for p in &parts[..parts.len() - 1] {
                    let entry = t.entry(p.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
                    t = entry.as_table_mut().ok_or_else(|| {
                        ScenarioError::Override(format!("--set {key}: '{p}' is not a table in this scenario"))
                    })?;
                }
                t.insert(parts[parts.len() - 1].to_string(), value.clone());
            }
            Override::Unset(key) => {
                let parts: Vec<&str> = key.split('.').collect();
                remove_path(table, &parts);
            }
        }
    }
    Ok(())
}

fn remove_path(table: &mut toml::Table, parts: &[&str]) {
    match parts {
        [] => {}
        [last] => {
            table.remove(*last);
        }
        [first, rest @ ..] => {
            if let Some(t) = table.get_mut(*first).and_then(|v| v.as_table_mut()) {
                remove_path(t, rest);
            }
        }
    }
}
