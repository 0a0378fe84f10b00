//! `rigloop soak` (`docs/reliability.md#soak`): a short soak runs campaigns, checks their digests
//! and leftovers and writes a complete report; bad options exit 2; SIGINT ends it with 130 and
//! a report; with random faults (once `rigloop run --inject` exists) every injected fault is
//! recovered with the fault-free digest. They start the real binaries (`cargo build --release
//! --workspace --bins` first), each with its own `RIGLOOP_IPC_ROOT`. No assertion depends on
//! wall-clock time; waits have generous "it did not hang" bounds.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

mod support;
use support::{rigloop, signal, stderr, wait_for};

/// `rigloop soak ARGS` with its own iceoryx2 base directory `ipc`.
fn soak_cmd(ipc: &Path, args: &[&str]) -> Command {
    let mut c = Command::new(rigloop());
    c.arg("soak").args(args).env("RIGLOOP_IPC_ROOT", ipc).stdin(Stdio::null());
    c
}

/// The fields every soak.json has (docs/cli.md).
const FIELDS: [&str; 28] = [
    "status",
    "exit_code",
    "message",
    "soak_dir",
    "started_utc",
    "duration_s",
    "campaign_limit",
    "elapsed_s",
    "scenarios",
    "parallel",
    "mode",
    "inject_random",
    "reference_digests",
    "campaigns",
    "campaigns_failed",
    "campaigns_interrupted",
    "faults_scheduled",
    "faults_injected",
    "faults_recovered",
    "lost_blocks",
    "deadline_misses",
    "leaked_files",
    "digest_mismatches",
    "drive_latency",
    "rss_growth_kib_per_hour",
    "open_files_growth_per_hour",
    "peak_rss_kib",
    "failures",
];

/// A soak that ran to its end, in temporary directories kept while it is in scope.
struct Finished {
    /// Its soak directory.
    dir: PathBuf,
    /// Its exit status, stdout and stderr.
    output: std::process::Output,
    _ipc: tempfile::TempDir,
    _out: tempfile::TempDir,
}

/// Runs `rigloop soak ARGS --out DIR` to its end, with its own iceoryx2 base directory and a
/// fresh soak directory.
fn run_soak(args: &[&str]) -> Finished {
    let ipc = tempfile::tempdir().unwrap();
    let out = tempfile::tempdir().unwrap();
    let dir = out.path().join("soak");
    let output = soak_cmd(ipc.path(), args).arg("--out").arg(&dir).output().unwrap();
    Finished { dir, output, _ipc: ipc, _out: out }
}

/// Reads `soak.json` of `dir` and checks it has every field and agrees with campaigns.csv.
fn read_report(dir: &Path) -> Value {
    let text = std::fs::read_to_string(dir.join("soak.json")).expect("soak.json written");
    let r: Value = serde_json::from_str(&text).expect("soak.json is JSON");
    for f in FIELDS {
        assert!(r.get(f).is_some(), "soak.json lacks {f}: {text}");
    }
    let rows = std::fs::read_to_string(dir.join("campaigns.csv")).expect("campaigns.csv written");
    let finished = rows.lines().skip(1).filter(|l| !l.contains(",interrupted,")).count() as u64;
    assert_eq!(finished, r["campaigns"].as_u64().unwrap(), "one campaigns.csv row per campaign");
    let svg = std::fs::read_to_string(dir.join("soak.svg")).expect("soak.svg written");
    assert!(svg.trim_start().starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    r
}

/// Run ids of the campaigns in campaigns.csv (none while it does not exist).
fn run_ids(dir: &Path) -> Vec<String> {
    let rows = std::fs::read_to_string(dir.join("campaigns.csv")).unwrap_or_default();
    rows.lines().skip(1).filter_map(|l| l.split(',').nth(2).map(str::to_string)).collect()
}

fn assert_no_shm_of(dir: &Path) {
    let names: Vec<String> = std::fs::read_dir("/dev/shm")
        .map(|d| d.flatten().map(|e| e.file_name().to_string_lossy().into_owned()).collect())
        .unwrap_or_default();
    for id in run_ids(dir) {
        let prefix = format!("rl{id}_");
        assert!(!names.iter().any(|n| n.starts_with(&prefix)), "shared memory of run {id} left in /dev/shm");
    }
}

#[test]
fn short_soak_passes_and_reports_every_field() {
    // two campaigns, however long the reference or the campaigns take
    let Finished { dir, output: o, _ipc, _out } = run_soak(&["--duration", "1h", "--campaigns", "2", "--json"]);
    assert_eq!(o.status.code(), Some(0), "stderr: {}", stderr(&o));
    let printed: Value = serde_json::from_slice(&o.stdout).expect("--json prints one object");
    let r = read_report(&dir);
    assert_eq!(printed, r, "stdout and soak.json agree");
    assert_eq!(r["status"], "passed");
    assert_eq!(r["campaigns"].as_u64(), Some(2), "--campaigns 2: {r}");
    assert_eq!(r["campaign_limit"].as_u64(), Some(2), "{r}");
    for k in ["campaigns_failed", "digest_mismatches", "leaked_files", "lost_blocks", "faults_injected"] {
        assert_eq!(r[k].as_u64(), Some(0), "{k}: {r}");
    }
    assert_eq!(r["scenarios"], serde_json::json!(["thesis-2dof-nl"]));
    assert_eq!(r["reference_digests"]["thesis-2dof-nl"].as_str().map(str::len), Some(64));
    assert!(r["drive_latency"]["count"].as_u64().unwrap() > 0, "{r}");
    // the soak itself is sampled; the campaigns' processes only when a 100 ms sample falls
    // within their life (two campaigns of this case can end in 0.2 s), and then with a peak
    assert!(r["peak_rss_kib"]["soak"].as_u64().unwrap() > 0, "{r}");
    for (process, peak) in r["peak_rss_kib"].as_object().unwrap() {
        assert!(peak.is_u64(), "{process}: {r}");
        assert!(r["rss_samples"][process].as_u64().unwrap_or(0) > 0, "{process} has a peak but no sample: {r}");
    }
    let samples = std::fs::read_to_string(dir.join("soak.csv")).unwrap();
    assert!(samples.starts_with("t_s,campaign,process,pid,rss_kib,hwm_kib,open_files\n"));
    assert!(samples.lines().any(|l| l.contains(",soak,")));
    // successful campaigns' run directories are gone, the reference stays
    let left: Vec<_> = std::fs::read_dir(dir.join("campaigns")).unwrap().flatten().collect();
    assert!(left.is_empty(), "{left:?}");
    assert!(dir.join("reference/thesis-2dof-nl/summary.json").is_file());
    assert_no_shm_of(&dir);
}

#[test]
fn parallel_soak_keeps_runs_when_asked() {
    let Finished { dir, output: o, _ipc, _out } = run_soak(&[
        "--duration",
        "1h",
        "--campaigns",
        "2",
        "--parallel",
        "2",
        "--wait",
        "event",
        "--keep-runs",
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(0), "stderr: {}", stderr(&o));
    assert!(stderr(&o).is_empty(), "--quiet: {}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.starts_with("soak passed: "), "{text}");
    let r = read_report(&dir);
    let n = r["campaigns"].as_u64().unwrap();
    assert_eq!(n, 2, "--campaigns 2: {r}");
    assert_eq!(r["parallel"], 2);
    let kept = std::fs::read_dir(dir.join("campaigns"))
        .unwrap()
        .flatten()
        .filter(|e| e.path().join("summary.json").is_file())
        .count();
    assert_eq!(kept as u64, n, "--keep-runs keeps every campaign's run directory");
    assert_no_shm_of(&dir);
}

#[test]
fn bad_options_exit_2_with_one_sentence() {
    let ipc = tempfile::tempdir().unwrap();
    let out = tempfile::tempdir().unwrap();
    let used = out.path().join("used");
    std::fs::create_dir_all(&used).unwrap();
    std::fs::write(used.join("x"), "x").unwrap();
    let fresh = out.path().join("fresh");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--duration", "5x"], "--duration '5x'"),
        (vec!["--duration", "0s"], "--duration '0s'"),
        (vec!["--duration", "1.5h"], "--duration '1.5h'"),
        (vec!["--duration", "10s", "--scenario", "no-such-case"], "no-such-case"),
        (vec!["--duration", "10s", "--parallel", "0"], "--parallel"),
        (vec!["--duration", "10s", "--campaigns", "0"], "--campaigns 0"),
        (vec!["--duration", "10s", "--out", used.to_str().unwrap()], "not empty"),
    ];
    for (args, needle) in cases {
        let mut a = args.clone();
        if !a.contains(&"--out") {
            a.extend(["--out", fresh.to_str().unwrap()]);
        }
        a.push("--json");
        let o = soak_cmd(ipc.path(), &a).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(e.starts_with("rigloop: ") && e.contains(needle) && e.trim_end().lines().count() == 1, "{args:?}: {e}");
        let v: Value = serde_json::from_slice(&o.stdout).expect("--json prints an error object");
        assert_eq!(v["exit_code"], 2);
        assert!(!fresh.exists(), "{args:?}: nothing is created for bad input");
    }
    // a missing --duration is a usage error (clap), also 2
    let o = soak_cmd(ipc.path(), &[]).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn sigint_ends_the_soak_with_130_and_a_report() {
    let ipc = tempfile::tempdir().unwrap();
    let out = tempfile::tempdir().unwrap();
    let dir = out.path().join("soak");
    let mut child = soak_cmd(ipc.path(), &["--duration", "10m", "--json", "--quiet", "--out", dir.to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    wait_for("the first finished campaign", Duration::from_secs(120), || !run_ids(&dir).is_empty());
    signal(child.id(), libc::SIGINT);
    wait_for("the soak to stop after SIGINT", Duration::from_secs(120), || child.try_wait().unwrap().is_some());
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(130), "stderr: {}", stderr(&o));
    let r = read_report(&dir);
    assert_eq!(r["status"], "interrupted");
    assert_eq!(r["exit_code"], 130);
    assert!(r["campaigns"].as_u64().unwrap() >= 1);
    let printed: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(printed["status"], "interrupted");
    assert!(stderr(&o).contains("interrupted by SIGINT"));
    assert_no_shm_of(&dir);
}

/// The CI soak: two minutes of campaigns with seeded random faults (kills and stalls of every
/// process), every one recovered with the fault-free digest, nothing leaked.
#[test]
fn fault_soak_recovers_every_fault_with_the_fault_free_digest() {
    let Finished { dir, output: o, _ipc, _out } = run_soak(&["--duration", "2m", "--inject-random", "1", "--json"]);
    let r = read_report(&dir);
    assert_eq!(o.status.code(), Some(0), "{r}\nstderr: {}", stderr(&o));
    assert_eq!(r["inject_random"], 1);
    // a run lists the faults that fired; a scheduled point the campaign never reaches does not
    // fire (a warning), so injected may be fewer than scheduled, but every injected one is recovered
    let injected = r["faults_injected"].as_u64().unwrap();
    assert!(injected > 0 && injected <= r["faults_scheduled"].as_u64().unwrap(), "{r}");
    assert_eq!(r["faults_recovered"], r["faults_injected"], "{r}");
    for k in ["campaigns_failed", "digest_mismatches", "leaked_files", "lost_blocks"] {
        assert_eq!(r[k].as_u64(), Some(0), "{k}: {r}");
    }
    assert_no_shm_of(&dir);
}

#[test]
fn failed_campaigns_make_the_soak_exit_1_and_are_kept() {
    // every campaign's plant skips response block 5: the estimator reports a sequence gap and
    // the run fails (exit 3), which the soak must count, keep and report
    let Finished { dir, output: o, _ipc, _out } =
        run_soak(&["--duration", "1h", "--campaigns", "2", "--json", "--run-arg=--test-skip-sequence", "--run-arg=5"]);
    assert_eq!(o.status.code(), Some(1), "stderr: {}", stderr(&o));
    let r = read_report(&dir);
    assert_eq!(r["status"], "failed");
    let n = r["campaigns"].as_u64().unwrap();
    assert_eq!(n, 2, "--campaigns 2: {r}");
    assert_eq!(r["campaigns_failed"].as_u64(), Some(n), "{r}");
    assert_eq!(r["lost_blocks"].as_u64(), Some(n), "one block lost per campaign: {r}");
    assert_eq!(r["leaked_files"].as_u64(), Some(0), "{r}");
    let e = stderr(&o);
    assert!(e.contains(&format!("rigloop: the soak failed: {n} campaign(s) failed")), "{e}");
    let first = &r["failures"][0];
    assert!(first["error"].as_str().unwrap().contains("sequence gap"), "{first}");
    let kept = PathBuf::from(first["run_dir"].as_str().unwrap());
    assert!(kept.is_dir(), "a failed campaign's run directory is kept");
    let captured = std::fs::read_to_string(kept.with_extension("stderr")).expect("its stderr is kept beside it");
    assert!(captured.contains("sequence gap"), "{captured}");
    assert_no_shm_of(&dir);
}
