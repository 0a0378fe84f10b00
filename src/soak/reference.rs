//! The fault-free references of a soak: every scenario's drive digest, iteration count and
//! blocks per cycle, from one `rigloop solo` each before the first campaign. A campaign passes
//! its digest check when it ends with its scenario's reference digest, faults or not.

use crate::error::CliError;
use serde_json::Value;
use std::path::Path;
use std::process::{Command, Stdio};

/// A scenario of the soak and its fault-free reference.
#[derive(Debug, Clone)]
pub struct Reference {
    /// The built-in scenario.
    pub name: String,
    /// Its fault-free drive digest.
    pub digest: String,
    /// Drive cycles the fault-free campaign plays (the fault schedule's cycle range).
    pub iterations: u32,
    /// Drive blocks per play (the fault schedule's block range).
    pub blocks_per_cycle: u32,
}

/// The references of `names` (each once, in order of first mention), solos run into
/// `dir/reference/<name>`; `say` gets a progress line per scenario. A signal during a solo ends
/// the soak (no campaign ran, nothing to report).
pub fn references(exe: &Path, names: &[String], dir: &Path, say: &dyn Fn(&str)) -> Result<Vec<Reference>, CliError> {
    let mut refs: Vec<Reference> = Vec::new();
    for n in names {
        if refs.iter().any(|r| &r.name == n) {
            continue;
        }
        say(&format!("fault-free reference of {n} (rigloop solo)"));
        let r = reference(exe, n, &dir.join("reference").join(n));
        if let Some(sig) = rigloop_runtime::stop::requested() {
            // a terminal's Ctrl-C also reached the reference run: stop here, nothing to report
            return Err(CliError::new(
                rigloop_runtime::stop::exit_code(sig),
                format!(
                    "the soak was interrupted by {} while computing the fault-free references; no campaign ran",
                    rigloop_runtime::stop::signal_name(sig)
                ),
            ));
        }
        refs.push(r?);
    }
    Ok(refs)
}

/// The fault-free reference of scenario `name`: `rigloop solo` into `out`.
fn reference(exe: &Path, name: &str, out: &Path) -> Result<Reference, CliError> {
    let o = Command::new(exe)
        .args(["solo", "--scenario", name, "--json", "--quiet", "--out"])
        .arg(out)
        .stdin(Stdio::null())
        .stderr(Stdio::piped())
        .output()
        .map_err(|e| CliError::runtime(format!("cannot start {} solo: {e}", exe.display())))?;
    let v: Value = serde_json::from_slice(&o.stdout).unwrap_or(Value::Null);
    let code = o.status.code().unwrap_or(3);
    if !matches!(code, 0 | 1) || v.get("drive_digest").is_none() {
        let why = v["message"].as_str().map(str::to_string).unwrap_or_else(|| last_line(&o.stderr));
        let msg = format!("the fault-free reference of {name} (rigloop solo) failed with exit code {code}: {why}");
        return Err(if code == 2 { CliError::input(msg) } else { CliError::runtime(msg) });
    }
    let b = rigloop_scenario::builtin::builtin(name)
        .ok_or_else(|| CliError::input(format!("--scenario {name}: no built-in scenario of that name")))?;
    let sc =
        rigloop_scenario::Scenario::from_toml_str(&b.toml, name, &[]).map_err(|e| CliError::input(e.to_string()))?;
    let samples = sc.samples.unwrap_or(sc.block).max(1);
    Ok(Reference {
        name: name.to_string(),
        digest: v["drive_digest"].as_str().unwrap_or_default().to_string(),
        iterations: v["iterations"].as_u64().unwrap_or(1) as u32,
        blocks_per_cycle: samples.div_ceil(sc.block.max(1)) as u32,
    })
}

/// The last non-blank line of a captured output (a failed child's sentence), or `no message`.
pub fn last_line(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes)
        .lines()
        .rev()
        .find(|l| !l.trim().is_empty())
        .unwrap_or("no message")
        .trim()
        .to_string()
}
