//! Test support for the tests that start real processes (the root integration tests and the
//! runtime's transport tests): what a run left in `/dev/shm`, bounded waits for an event, signals
//! through `libc::kill` and the children and survivors of a process found in `/proc`.
//!
//! A dev-dependency only (`publish = false`); it depends on no workspace crate, so any crate's
//! tests may use it without a dependency cycle.

use std::time::{Duration, Instant};

/// `/dev/shm` entries whose names start with `prefix` (a run's shared-memory prefix). An
/// unreadable `/dev/shm` fails the test rather than passing as clean.
pub fn shm_entries(prefix: &str) -> Vec<String> {
    std::fs::read_dir("/dev/shm")
        .unwrap_or_else(|e| panic!("/dev/shm cannot be read ({e}): an unreadable one would pass as clean"))
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(prefix))
        .collect()
}

/// Polls `ok` every 20 ms until it holds; fails the test naming `what` if it still does not
/// after `limit`. The limit is a generous "it did not hang" bound, never a timing assertion.
pub fn wait_for(what: &str, limit: Duration, mut ok: impl FnMut() -> bool) {
    let start = Instant::now();
    while !ok() {
        assert!(start.elapsed() < limit, "timed out after {limit:?} waiting for {what}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// [`wait_for`] for a value: polls `get` until it gives `Some`, and returns it.
pub fn wait_for_some<T>(what: &str, limit: Duration, mut get: impl FnMut() -> Option<T>) -> T {
    let mut found = None;
    wait_for(what, limit, || {
        found = get();
        found.is_some()
    });
    found.expect("wait_for returned, so the value was found")
}

/// Sends `sig` (e.g. `libc::SIGINT`) to process `pid`, which the test started.
pub fn signal(pid: u32, sig: i32) {
    let pid = i32::try_from(pid).expect("a pid fits in pid_t");
    // SAFETY: kill(2) has no memory-safety preconditions; the pid is a child of this test.
    let rc = unsafe { libc::kill(pid, sig) };
    assert_eq!(rc, 0, "kill({pid}, {sig}): {}", std::io::Error::last_os_error());
}

/// Sends `sig` to every process of the process group `pgid` (a child the test started with
/// `process_group(0)`, and everything it spawned).
pub fn signal_group(pgid: u32, sig: i32) {
    let pgid = i32::try_from(pgid).expect("a pgid fits in pid_t");
    // SAFETY: kill(2) with a negative pid signals the process group this test created.
    let rc = unsafe { libc::kill(-pgid, sig) };
    assert_eq!(rc, 0, "kill(-{pgid}, {sig}): {}", std::io::Error::last_os_error());
}

/// The pids of the current children of `parent` (of any of its threads: the rig host starts
/// its plants from a campaign thread).
pub fn children(parent: u32) -> Vec<u32> {
    let Ok(tasks) = std::fs::read_dir(format!("/proc/{parent}/task")) else { return Vec::new() };
    tasks
        .flatten()
        .filter_map(|t| std::fs::read_to_string(t.path().join("children")).ok())
        .flat_map(|c| c.split_whitespace().filter_map(|p| p.parse::<u32>().ok()).collect::<Vec<_>>())
        .collect()
}

/// The command line of process `pid`, one string per argument, if it still exists.
pub fn cmdline(pid: u32) -> Option<Vec<String>> {
    let raw = std::fs::read(format!("/proc/{pid}/cmdline")).ok()?;
    Some(raw.split(|b| *b == 0).filter(|a| !a.is_empty()).map(|a| String::from_utf8_lossy(a).into_owned()).collect())
}

/// The pid of the child of `parent` whose command name is `name`, if it has one now.
pub fn child_pid(parent: u32, name: &str) -> Option<u32> {
    children(parent)
        .into_iter()
        .find(|p| std::fs::read_to_string(format!("/proc/{p}/comm")).is_ok_and(|c| c.trim() == name))
}

/// Command lines of the live processes that contain `needle` (say, a run directory only that
/// run's processes name): what outlived a run that should have ended.
pub fn survivors(needle: &str) -> Vec<String> {
    std::fs::read_dir("/proc")
        .expect("/proc is readable")
        .flatten()
        .filter_map(|e| std::fs::read(e.path().join("cmdline")).ok())
        .map(|c| String::from_utf8_lossy(&c).replace('\0', " "))
        .filter(|c| c.contains(needle))
        .collect()
}
