//! Helpers shared by the integration tests that start the real binaries (`mod support;` in
//! each test file): the `rigloop` path (with its pipeline binaries checked beside it where a
//! test needs them), `rigloop` commands and their output, run ids unique per test process and
//! call, what a run left in `/dev/shm` or its iceoryx2 root, and measured-target CSV edits. The
//! process helpers that tests of other crates need too (shared-memory listing, bounded waits,
//! signals, children and survivors in `/proc`) live in `rigloop-testkit` and are re-exported
//! here. Each test file uses only some of them.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::{AtomicU64, Ordering};

#[allow(unused_imports)] // each test file uses some
pub use rigloop_testkit::{
    child_pid, children, cmdline, shm_entries, signal, signal_group, survivors, wait_for, wait_for_some,
};

/// The pipeline binaries `rigloop run` spawns from its own directory.
pub const PIPELINE_BINS: [&str; 3] = ["rigloop-plant", "rigloop-estimator", "rigloop-recorder"];

/// The `rigloop` binary of this build, unchecked: enough for commands that start no pipeline
/// process (`solo`, `validate`, `convert`, `report`...).
pub fn bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_rigloop"))
}

/// `rigloop`, after checking that the pipeline binaries (and `extra` ones) sit beside it: a test
/// of `run` against a stale or missing process binary would test the wrong thing.
pub fn rigloop_with(extra: &[&str]) -> PathBuf {
    let bin = bin();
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

/// The output of `rigloop ARGS` run to its end.
pub fn output(args: &[&str]) -> Output {
    output_in(None, args)
}

/// The output of `rigloop ARGS` run to its end in the working directory `cwd` (this one if
/// `None`).
pub fn output_in(cwd: Option<&Path>, args: &[&str]) -> Output {
    let mut c = Command::new(bin());
    c.args(args);
    if let Some(d) = cwd {
        c.current_dir(d);
    }
    c.output().expect("rigloop runs")
}

/// A fresh, empty scratch directory `name` for this test process (a left-over one of an
/// earlier process with the same pid is emptied).
pub fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rigloop-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Fails unless the command ran its campaign to an end: exit 0 (converged) or 1 (not
/// converged), not an error exit, a signal or a panic. `what` names the command.
pub fn assert_finished(o: &Output, what: &str) {
    assert!(matches!(o.status.code(), Some(0 | 1)), "{what} failed ({:?}): {}", o.status, stderr(o));
}

/// `rigloop solo --json --quiet --out OUT ARGS`, which must finish (exit 0 converged or 1 not
/// converged): its output and its JSON summary.
pub fn solo_output(args: &[&str], out: &Path) -> (Output, serde_json::Value) {
    let mut a = vec!["solo", "--json", "--quiet", "--out", out.to_str().unwrap()];
    a.extend_from_slice(args);
    let o = output(&a);
    assert_finished(&o, &format!("{a:?}"));
    let j = json(&o);
    (o, j)
}

/// The JSON summary of [`solo_output`].
pub fn solo(args: &[&str], out: &Path) -> serde_json::Value {
    solo_output(args, out).1
}

/// Bad input: exit 2, no panic, and one line on stderr that contains every one of `names`.
/// Returns that line.
pub fn expect_bad(out: &Output, names: &[&str]) -> String {
    let err = stderr(out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    for n in names {
        assert!(err.contains(n), "stderr does not name {n:?}: {err}");
    }
    assert_eq!(err.trim().lines().count(), 1, "more than one line: {err}");
    err
}

/// A three-column CSV (time and two channels) with its two channel columns swapped, header
/// included: the same data under the same names in the other order.
pub fn swap_channel_columns(csv: &str) -> String {
    csv.lines()
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            assert_eq!(c.len(), 3, "not a time and two channels: {l}");
            format!("{},{},{}\n", c[0], c[2], c[1])
        })
        .collect()
}

/// Rows of a run directory's `convergence.csv` (header excluded); 0 while it does not exist.
pub fn convergence_rows(dir: &Path) -> usize {
    std::fs::read_to_string(dir.join("convergence.csv"))
        .map(|t| t.lines().skip(1).filter(|l| !l.is_empty()).count())
        .unwrap_or(0)
}

/// A run id unique to this test process and call: `tag` (one per test file) in the top 16 bits,
/// the pid, then a counter. Passed as `--run-id`, it makes the run's shared-memory prefix known.
/// Bits 44-47 are always zero, so [`absent_run_id`] never names a test's run.
pub fn run_id(tag: u16) -> u64 {
    static N: AtomicU64 = AtomicU64::new(1);
    ((tag as u64) << 48)
        | ((std::process::id() as u64 & 0xffff_ffff) << 12)
        | (N.fetch_add(1, Ordering::Relaxed) & 0xfff)
}

/// A run id next to `id` that no test's run has (bit 47 set): the control of a leftover check,
/// which must find nothing of it even while run `id` is alive.
pub fn absent_run_id(id: u64) -> u64 {
    id | 1 << 47
}

/// `/dev/shm` entries of run `id` (the runtime's own prefix for it). An unreadable `/dev/shm`
/// fails the test rather than passing as clean.
pub fn shm_of(id: u64) -> Vec<String> {
    shm_entries(&rigloop_runtime::prefix_for(id))
}

/// The directory of run `id` below the iceoryx2 base directory `ipc_root`.
pub fn ipc_dir_of(id: u64, ipc_root: &Path) -> PathBuf {
    ipc_root.join(format!("rl{id:016x}"))
}

/// Everything run `id` left behind: its `/dev/shm` entries and its directory below the iceoryx2
/// base directory `ipc_root` if that still exists.
pub fn leftovers(id: u64, ipc_root: &Path) -> Vec<String> {
    let mut left = shm_of(id);
    let root = ipc_dir_of(id, ipc_root);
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

/// A child's stdout as the one JSON object it must be, or a failure quoting its stdout and stderr.
pub fn json(o: &Output) -> serde_json::Value {
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| {
        panic!("stdout is not one JSON object ({e}): {}; stderr: {}", String::from_utf8_lossy(&o.stdout), stderr(o))
    })
}
