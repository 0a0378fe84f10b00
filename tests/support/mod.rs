//! Helpers shared by the integration tests that start the real binaries (`mod support;` in
//! each test file): the `rigloop` path with its pipeline binaries checked beside it, run ids
//! unique per test process and call, and what a run left in `/dev/shm` or its iceoryx2 root.
//! Each test file uses only some of them.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Output;
use std::sync::atomic::{AtomicU64, Ordering};

/// The pipeline binaries `rigloop run` spawns from its own directory.
pub const PIPELINE_BINS: [&str; 3] = ["rigloop-plant", "rigloop-estimator", "rigloop-recorder"];

/// `rigloop`, after checking that the pipeline binaries (and `extra` ones) sit beside it: a test
/// of `run` against a stale or missing process binary would test the wrong thing.
pub fn rigloop_with(extra: &[&str]) -> PathBuf {
    let bin = PathBuf::from(env!("CARGO_BIN_EXE_rigloop"));
    let dir = bin.parent().expect("binary directory").to_path_buf();
    for name in PIPELINE_BINS.iter().chain(extra) {
        assert!(
            dir.join(name).is_file(),
            "{name} is missing beside {}: run `cargo build --release --workspace --bins` (same profile) before these tests",
            bin.display()
        );
    }
    bin
}

/// `rigloop` with the three pipeline binaries checked beside it.
pub fn rigloop() -> PathBuf {
    rigloop_with(&[])
}

/// A run id unique to this test process and call: `tag` (one per test file) in the top 16 bits,
/// the pid, then a counter. Passed as `--run-id`, it makes the run's shared-memory prefix known.
pub fn run_id(tag: u16) -> u64 {
    static N: AtomicU64 = AtomicU64::new(1);
    ((tag as u64) << 48) | ((std::process::id() as u64 & 0xffff_ffff) << 12) | N.fetch_add(1, Ordering::Relaxed)
}

/// `/dev/shm` entries of run `id` (prefix `rl<id>_`). An unreadable `/dev/shm` fails the test
/// rather than passing as clean.
pub fn shm_of(id: u64) -> Vec<String> {
    let prefix = format!("rl{id:016x}_");
    std::fs::read_dir("/dev/shm")
        .unwrap_or_else(|e| panic!("/dev/shm cannot be read ({e}): an unreadable one would pass as clean"))
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(&prefix))
        .collect()
}

/// Everything run `id` left behind: its `/dev/shm` entries and its directory below the iceoryx2
/// base directory `ipc_root` if that still exists.
pub fn leftovers(id: u64, ipc_root: &Path) -> Vec<String> {
    let mut left = shm_of(id);
    let root = ipc_root.join(format!("rl{id:016x}"));
    if root.exists() {
        left.push(root.display().to_string());
    }
    left
}

/// The default iceoryx2 base directory of a run without `RIGLOOP_IPC_ROOT`.
pub fn default_ipc_root() -> PathBuf {
    std::env::temp_dir().join("rigloop-ipc")
}

/// A child's stderr as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A child's stdout as the one JSON object it must be, or a failure quoting its stderr.
pub fn json(o: &Output) -> serde_json::Value {
    serde_json::from_slice(&o.stdout)
        .unwrap_or_else(|e| panic!("stdout is not one JSON object ({e}); stderr: {}", stderr(o)))
}

/// The pid of the child of `parent` whose command name is `name`, if it has one now (a child of
/// any of its threads: the rig host starts its plants from a campaign thread).
pub fn child_pid(parent: u32, name: &str) -> Option<u32> {
    let tasks = std::fs::read_dir(format!("/proc/{parent}/task")).ok()?;
    tasks
        .flatten()
        .filter_map(|t| std::fs::read_to_string(t.path().join("children")).ok())
        .flat_map(|c| c.split_whitespace().filter_map(|p| p.parse::<u32>().ok()).collect::<Vec<_>>())
        .find(|p| std::fs::read_to_string(format!("/proc/{p}/comm")).map(|c| c.trim() == name).unwrap_or(false))
}
