//! `rigloop clean`: removes what dead runs of this user left behind (shared memory in
//! `/dev/shm`, the iceoryx2 root directory and the owner file) and says what it removed. A run
//! whose supervisor still holds its lock, one with a live process, one still starting and any
//! other user's run are left alone (`docs/reliability.md`).

use crate::error::CliError;
use rigloop_runtime::owner::{clean_stale_runs, find_runs, FoundRun, RunState};

/// One line about a run: its id, owner and files.
fn describe(r: &FoundRun) -> String {
    let mut s = format!("run rl{:016x}", r.run_id);
    if let Some(o) = &r.owner {
        s += &format!(" (supervisor pid {}, run directory {})", o.pid, o.run_dir);
    }
    s += &format!(": {} shared-memory file(s)", r.shm_files.len());
    if let Some(root) = &r.root {
        s += &format!(", root directory {}", root.display());
    }
    s
}

/// Runs `rigloop clean`; prints one line per run removed (or, with `dry_run`, that would be) and
/// one per run left alone, or a JSON object with `--json`.
pub fn clean(dry_run: bool, json: bool) -> Result<u8, CliError> {
    let kept: Vec<FoundRun> =
        find_runs().map_err(CliError::runtime)?.into_iter().filter(|r| r.state != RunState::Stale).collect();
    let removed = clean_stale_runs(dry_run).map_err(CliError::runtime)?;
    if json {
        let run = |r: &FoundRun| {
            serde_json::json!({
                "run_id": format!("{:016x}", r.run_id),
                "state": r.state.as_str(),
                "shm_files": r.shm_files,
                "root": r.root.as_ref().map(|p| p.display().to_string()),
                "supervisor_pid": r.owner.as_ref().map(|o| o.pid),
                "uid": r.uid,
            })
        };
        let v = serde_json::json!({
            "dry_run": dry_run,
            "removed": removed.iter().map(run).collect::<Vec<_>>(),
            "kept": kept.iter().map(run).collect::<Vec<_>>(),
        });
        println!("{v}");
        return Ok(0);
    }
    let verb = if dry_run { "would remove" } else { "removed" };
    for r in &removed {
        println!("{verb} {}", describe(r));
    }
    for r in &kept {
        println!("left alone ({}) {}", r.state.as_str(), describe(r));
    }
    if removed.is_empty() {
        println!("nothing to clean: no dead run of this user");
    }
    Ok(0)
}
