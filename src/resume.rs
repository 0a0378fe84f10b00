//! `rigloop run --resume RUN_DIR`: continue a campaign whose supervisor died (SIGKILL, power
//! cut of the controlling terminal, ...). Its processes died with it (`PR_SET_PDEATHSIG`), but
//! the run directory still holds the resolved scenario, the hand-over files in `pipeline/` and
//! the estimator's last checkpoint (`pipeline/estimator.ckpt`, written atomically after
//! identification and after every cycle). A new run with a fresh run id starts the three
//! processes on that directory; the estimator resumes from the checkpoint (or identifies again
//! when the supervisor died during identification), so the campaign ends with the drive digest
//! of an undisturbed one (`docs/reliability.md`).

use crate::error::CliError;
use rigloop_rundir::{ConvergenceTable, RunDir, Summary};
use rigloop_runtime::owner::{find_runs, RunState};
use std::path::Path;

/// Checks that `run_dir` holds an unfinished, unowned `rigloop run` and returns it.
pub fn check(run_dir: &Path) -> Result<RunDir, CliError> {
    // absolute, so the resumed summary's run_dir names the directory from anywhere
    let dir = RunDir::new(std::path::absolute(run_dir).unwrap_or_else(|_| run_dir.to_path_buf()));
    let shown = run_dir.display();
    if dir.summary_json().is_file() {
        let status = dir.read_summary().ok().flatten().map(|s| format!(" (status {})", s.status)).unwrap_or_default();
        return Err(CliError::input(format!(
            "{shown}: the campaign has finished already{status}: its summary.json is written; there is nothing to resume"
        )));
    }
    if !dir.scenario_toml().is_file() || !dir.pipeline_dir().join("channels.json").is_file() {
        return Err(CliError::input(format!(
            "{shown}: not the run directory of an unfinished `rigloop run` (no scenario.toml or pipeline/channels.json)"
        )));
    }
    if run_dir.join(crate::offline::OFFLINE_DIR).join("state.json").is_file() {
        return Err(CliError::input(format!(
            "{shown}: is an offline campaign, played by its rig's controller: go on with `rigloop offline next {shown} RESPONSE` (`rigloop offline status {shown}` says what to play)"
        )));
    }
    if dir.summary_json().is_file() {
        return Err(CliError::input(format!("{shown}: the campaign has finished already (summary.json exists)")));
    }
    let canonical = std::fs::canonicalize(run_dir).ok();
    for r in find_runs().map_err(CliError::runtime)? {
        let Some(owner) = &r.owner else { continue };
        let same = std::fs::canonicalize(&owner.run_dir).ok() == canonical || Path::new(&owner.run_dir) == run_dir;
        if same && r.state == RunState::Live {
            return Err(CliError::input(format!(
                "{shown}: the campaign is still running (supervisor pid {}, run rl{:016x})",
                owner.pid, r.run_id
            )));
        }
    }
    // what the dead run's processes left for their supervisor is stale now
    for role in ["plant", "estimator", "recorder", "bridge"] {
        let _ = std::fs::remove_file(dir.process_error(role));
    }
    let _ = std::fs::remove_file(dir.estimator_summary());
    let _ = std::fs::remove_file(dir.timing_json());
    Ok(dir)
}

/// After a resumed run: `convergence.csv` again holds every cycle of the campaign (the
/// recorder of the resumed run saw only the cycles after the checkpoint), from the history the
/// checkpoint carried.
pub fn rewrite_convergence(dir: &RunDir, summary: &Summary) -> Result<(), CliError> {
    let channels = dir.read_channels().map_err(CliError::runtime)?.output_names();
    let table = ConvergenceTable {
        channels,
        history: summary.history.iter().map(|h| (h.iteration, h.error_pct.clone())).collect(),
    };
    rigloop_rundir::write_atomic(&dir.convergence_csv(), table.to_csv().as_bytes()).map_err(CliError::runtime)
}

/// How a `rigloop run` was launched, kept in `pipeline/launch.json` so that `--resume` goes on
/// the same way: on the same rig host (never silently on the local simulator) and in the same
/// mode unless told otherwise.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Launch {
    /// `--rig LOCATOR` of a remote campaign.
    pub rig: Option<String>,
    /// `--auth FILE` of a remote campaign, absolute.
    pub auth: Option<String>,
    /// `free` or `paced`.
    pub mode: String,
}

impl Launch {
    fn path(dir: &RunDir) -> std::path::PathBuf {
        dir.pipeline_dir().join("launch.json")
    }

    /// Records how the campaign in `dir` is launched.
    pub fn write(&self, dir: &RunDir) -> Result<(), CliError> {
        rigloop_rundir::write_json(&Self::path(dir), self).map_err(CliError::runtime)
    }

    /// How the campaign in `dir` was launched (`None` for a run of a version that did not say).
    pub fn read(dir: &RunDir) -> Result<Option<Launch>, CliError> {
        let path = Self::path(dir);
        if !path.is_file() {
            return Ok(None);
        }
        rigloop_rundir::read_json(&path).map(Some).map_err(CliError::input)
    }

    /// The options that resume the campaign as it was launched, for advice (` --rig X --auth Y`).
    pub fn resume_options(&self) -> String {
        let mut s = String::new();
        if let Some(r) = &self.rig {
            s.push_str(&format!(" --rig {r}"));
        }
        if let Some(a) = &self.auth {
            s.push_str(&format!(" --auth {a}"));
        }
        if self.mode != "free" {
            s.push_str(&format!(" --mode {}", self.mode));
        }
        s
    }
}
