//! Who a run belongs to, and whether it is still alive: the supervisor of a run writes
//! `<base>/rl<hex>.owner` (its uid, pid and run directory) and holds an exclusive `flock` on it
//! for as long as it lives. The kernel drops the lock when the supervisor dies, however it dies,
//! so "lock free" means "supervisor gone". [`find_stale_runs`] and [`clean_stale_runs`] use it,
//! together with the uid and iceoryx2's node liveness, to remove only dead runs of this user
//! (`docs/reliability.md`).

use crate::run::{base_root_dir, cleanup, parse_run_dir_name, prefix_for, root_dir_for, RunIpc, SHM_DIR};
use crate::{IpcError, Result};
use iceoryx2::prelude::*;
use std::os::unix::fs::MetadataExt as _;
use std::os::unix::io::AsRawFd as _;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// A run with no owner file and no nodes whose files are younger than this is assumed to be
/// still starting and left alone.
const STARTUP_GRACE: Duration = Duration::from_secs(10);

/// The owner file of a run: `<base>/rl<hex>.owner`.
pub fn owner_file_for(run_id: u64) -> PathBuf {
    base_root_dir().join(format!("rl{run_id:016x}.owner"))
}

/// This process's real user id.
pub fn current_uid() -> u32 {
    // SAFETY: getuid has no preconditions and cannot fail.
    unsafe { libc::getuid() }
}

/// What an owner file says.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct OwnerInfo {
    /// The owning user.
    pub uid: u32,
    /// The supervisor's process id.
    pub pid: i32,
    /// The run directory (for messages).
    pub run_dir: String,
}

impl OwnerInfo {
    fn to_text(&self) -> String {
        format!("uid = {}\npid = {}\nrun_dir = {}\n", self.uid, self.pid, self.run_dir)
    }

    /// Parses an owner file's text; `None` when a field is missing or malformed.
    pub fn parse(text: &str) -> Option<OwnerInfo> {
        let mut info = OwnerInfo::default();
        let (mut uid, mut pid) = (false, false);
        for line in text.lines() {
            let Some((k, v)) = line.split_once('=') else { continue };
            match k.trim() {
                "uid" => {
                    info.uid = v.trim().parse().ok()?;
                    uid = true;
                }
                "pid" => {
                    info.pid = v.trim().parse().ok()?;
                    pid = true;
                }
                "run_dir" => info.run_dir = v.trim().to_string(),
                _ => {}
            }
        }
        (uid && pid).then_some(info)
    }
}

/// The live supervisor's claim on a run: the locked owner file, removed on drop.
#[derive(Debug)]
pub struct RunOwner {
    path: PathBuf,
    _file: std::fs::File,
}

impl RunOwner {
    /// Claims run `run_id` for this process: writes the owner file beside a temporary name,
    /// locks it, then renames it into place, so no one ever sees an unlocked owner file of a
    /// live run.
    pub fn claim(run_id: u64, run_dir: &Path) -> Result<RunOwner> {
        use std::io::Write as _;
        let base = base_root_dir();
        std::fs::create_dir_all(&base).map_err(io("creating", &base))?;
        let path = owner_file_for(run_id);
        let tmp = path.with_extension(format!("owner.{}.tmp", std::process::id()));
        let mut file = std::fs::File::create(&tmp).map_err(io("creating", &tmp))?;
        // SAFETY: flock on a descriptor we own.
        if unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) } != 0 {
            let e = std::io::Error::last_os_error();
            let _ = std::fs::remove_file(&tmp);
            return Err(io("locking", &tmp)(e));
        }
        let info =
            OwnerInfo { uid: current_uid(), pid: std::process::id() as i32, run_dir: run_dir.display().to_string() };
        file.write_all(info.to_text().as_bytes()).map_err(io("writing", &tmp))?;
        std::fs::rename(&tmp, &path).map_err(io("renaming", &tmp))?;
        Ok(RunOwner { path, _file: file })
    }
}

impl Drop for RunOwner {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

fn io<'a>(op: &'static str, path: &'a Path) -> impl FnOnce(std::io::Error) -> IpcError + 'a {
    move |source| IpcError::Io { op, path: path.display().to_string(), source }
}

/// True when some process holds the lock on `path` (a live supervisor).
fn is_locked(path: &Path) -> bool {
    let Ok(f) = std::fs::File::open(path) else { return false };
    // SAFETY: flock on a descriptor we own; a lock we get is released at once.
    unsafe {
        if libc::flock(f.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) == 0 {
            libc::flock(f.as_raw_fd(), libc::LOCK_UN);
            false
        } else {
            true
        }
    }
}

/// A run found on disk with its files and why it may or may not be removed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FoundRun {
    /// The run id.
    pub run_id: u64,
    /// Its `/dev/shm` entries.
    pub shm_files: Vec<String>,
    /// Its iceoryx2 root directory, if present.
    pub root: Option<PathBuf>,
    /// Its owner file's contents, if present and readable.
    pub owner: Option<OwnerInfo>,
    /// The uid the run belongs to (owner file, else the files' owner).
    pub uid: Option<u32>,
    /// Whether it is a dead run of this user (and so may be removed).
    pub state: RunState,
}

/// Whether a found run may be removed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunState {
    /// Dead and ours: removable.
    Stale,
    /// Its supervisor holds the lock or one of its nodes is alive.
    Live,
    /// Too young to tell (starting up).
    Starting,
    /// Another user's.
    NotOurs,
}

impl RunState {
    /// The word used in messages.
    pub fn as_str(self) -> &'static str {
        match self {
            RunState::Stale => "stale",
            RunState::Live => "live",
            RunState::Starting => "starting",
            RunState::NotOurs => "another user's",
        }
    }
}

fn young(path: &Path) -> bool {
    std::fs::metadata(path)
        .and_then(|m| m.modified())
        .ok()
        .and_then(|t| t.elapsed().ok())
        .is_none_or(|age| age < STARTUP_GRACE)
}

/// Every run present in the base root directory or `/dev/shm`, classified.
pub fn find_runs() -> Result<Vec<FoundRun>> {
    let mut ids = std::collections::BTreeSet::new();
    let base = base_root_dir();
    if let Ok(entries) = std::fs::read_dir(&base) {
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            let stem = name.strip_suffix(".owner").unwrap_or(&name);
            if let Some(id) = parse_run_dir_name(stem) {
                ids.insert(id);
            }
        }
    }
    let mut shm: Vec<(String, u32)> = Vec::new();
    if let Ok(entries) = std::fs::read_dir(SHM_DIR) {
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.len() > 19 && name.as_bytes()[18] == b'_' {
                if let Some(id) = parse_run_dir_name(&name) {
                    ids.insert(id);
                    let uid = e.metadata().map(|m| m.uid()).unwrap_or(u32::MAX);
                    shm.push((name, uid));
                }
            }
        }
    }
    let me = current_uid();
    let mut found = Vec::new();
    for run_id in ids {
        let prefix = prefix_for(run_id);
        let files: Vec<&(String, u32)> = shm.iter().filter(|(n, _)| n.starts_with(&prefix)).collect();
        let root = root_dir_for(run_id);
        let owner_path = owner_file_for(run_id);
        let owner = std::fs::read_to_string(&owner_path).ok().and_then(|t| OwnerInfo::parse(&t));
        let uid = owner
            .as_ref()
            .map(|o| o.uid)
            .or_else(|| std::fs::metadata(&owner_path).ok().map(|m| m.uid()))
            .or_else(|| std::fs::metadata(&root).ok().map(|m| m.uid()))
            .or_else(|| files.first().map(|(_, u)| *u));
        let state = if uid != Some(me) {
            RunState::NotOurs
        } else if is_locked(&owner_path) || nodes_alive(run_id) || shm_in_use(&prefix) {
            RunState::Live
        } else if owner_path.exists() {
            // the lock is free: the supervisor is gone (a half-written file of a starting one
            // never appears: it is locked before it is renamed into place)
            RunState::Stale
        } else if root.is_dir() && !has_nodes(run_id) && young(&root) {
            RunState::Starting
        } else if !root.is_dir() && files.iter().any(|(n, _)| young(&Path::new(SHM_DIR).join(n))) {
            // shared memory of a run rooted elsewhere (another RIGLOOP_IPC_ROOT) that no
            // process maps: give a starting one time to map it
            RunState::Starting
        } else {
            RunState::Stale
        };
        found.push(FoundRun {
            run_id,
            shm_files: files.iter().map(|(n, _)| n.clone()).collect(),
            root: root.is_dir().then_some(root),
            owner,
            uid,
            state,
        });
    }
    Ok(found)
}

/// True when a process we can see maps or holds open a `/dev/shm` entry starting with
/// `prefix` (`/proc/<pid>/maps` and `/proc/<pid>/fd`): the run's memory is in use whatever its
/// root directory says (a run of another base directory, a process between start and node).
fn shm_in_use(prefix: &str) -> bool {
    let needle = format!("{SHM_DIR}/{prefix}");
    let Ok(procs) = std::fs::read_dir("/proc") else { return false };
    for p in procs.flatten() {
        let name = p.file_name();
        if !name.to_string_lossy().bytes().all(|b| b.is_ascii_digit()) {
            continue;
        }
        if let Ok(maps) = std::fs::read_to_string(p.path().join("maps")) {
            if maps.contains(&needle) {
                return true;
            }
        }
        if let Ok(fds) = std::fs::read_dir(p.path().join("fd")) {
            for fd in fds.flatten() {
                if std::fs::read_link(fd.path()).is_ok_and(|l| l.to_string_lossy().starts_with(&needle)) {
                    return true;
                }
            }
        }
    }
    false
}

fn list_nodes(run_id: u64, mut f: impl FnMut(bool)) {
    if !root_dir_for(run_id).is_dir() {
        return;
    }
    let Ok(config) = RunIpc::config_for(run_id) else { return };
    // a listing failure means the node dir is unreadable or half removed: not alive
    let _ = Node::<ipc::Service>::list(&config, |state| {
        f(matches!(state, NodeState::Alive(_)));
        CallbackProgression::Continue
    });
}

fn nodes_alive(run_id: u64) -> bool {
    let mut alive = false;
    list_nodes(run_id, |a| alive |= a);
    alive
}

fn has_nodes(run_id: u64) -> bool {
    let mut any = false;
    list_nodes(run_id, |_| any = true);
    any
}

/// The dead runs of this user ([`RunState::Stale`]).
pub fn find_stale_runs() -> Result<Vec<FoundRun>> {
    Ok(find_runs()?.into_iter().filter(|r| r.state == RunState::Stale).collect())
}

/// Removes every dead run of this user (shared memory, root directory, owner file) unless
/// `dry_run`; returns what was (or would be) removed.
pub fn clean_stale_runs(dry_run: bool) -> Result<Vec<FoundRun>> {
    let stale = find_stale_runs()?;
    if !dry_run {
        for r in &stale {
            cleanup(r.run_id)?;
            match std::fs::remove_file(owner_file_for(r.run_id)) {
                Ok(()) => {}
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(e) => return Err(io("removing", &owner_file_for(r.run_id))(e)),
            }
        }
    }
    Ok(stale)
}

/// Cleans up every dead run of this user found in the base root dir or `/dev/shm` (leftovers
/// of a SIGKILLed supervisor; see this module: a run whose supervisor holds its lock or
/// that has a live node is left alone, as is another user's); returns the run ids cleaned.
///
/// A run with no nodes at all whose root dir is younger than a short grace period is treated as
/// still starting and left alone.
pub fn cleanup_stale_runs() -> Result<Vec<u64>> {
    Ok(clean_stale_runs(false)?.into_iter().map(|r| r.run_id).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn owner_text_round_trips_and_rejects_garbage() {
        let o = OwnerInfo { uid: 1000, pid: 42, run_dir: "runs/x".into() };
        assert_eq!(OwnerInfo::parse(&o.to_text()), Some(o));
        assert_eq!(OwnerInfo::parse("uid = x\npid = 1\n"), None);
        assert_eq!(OwnerInfo::parse("pid = 1\n"), None);
        assert_eq!(OwnerInfo::parse(""), None);
    }
}
