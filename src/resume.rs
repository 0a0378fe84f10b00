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
    let dir = RunDir::new(run_dir);
    let shown = run_dir.display();
    if !dir.scenario_toml().is_file() || !dir.pipeline_dir().join("channels.json").is_file() {
        return Err(CliError::input(format!(
            "{shown}: not the run directory of an unfinished `rigloop run` (no scenario.toml or pipeline/channels.json)"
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
