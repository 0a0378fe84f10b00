//! Drives longer than the identification period (issue 22, part 2): `[identification] samples`
//! sets the period, the laws correct the long drive frame by frame. These tests start the real
//! binaries (build them first with `cargo build --release --workspace --bins`). No assertion
//! depends on wall-clock time.

use std::path::Path;
use std::process::Command;

mod support;
use support::{assert_finished, default_ipc_root, expect_bad, json, leftovers, output, rigloop, run_id, solo};

/// Top bits of this file's run ids (`support::run_id`).
const RUN_ID_TAG: u16 = 0x1d1e;

/// The thesis quarter car's drive made eight identification periods long: 8192 samples at
/// 0.01 s identified on periods of 1024.
const EIGHT_PERIODS: [&str; 4] = ["--set", "samples=8192", "--set", "identification.samples=1024"];

fn solo_in(dir: &Path, scenario: &str, extra: &[&str]) -> serde_json::Value {
    let mut args = vec!["--scenario", scenario];
    args.extend_from_slice(extra);
    solo(&args, &dir.join("run"))
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * b.abs().max(1.0)
}

/// The rig time of a SIMO identification of one input (one lead-in and two measured periods of
/// 1024 samples at 0.01 s) and of `cycles` drive cycles of 8192 samples, each from rest.
fn assert_rig_time(j: &serde_json::Value, cycles: u64) {
    let id = j["rig_time"]["identification_s"].as_f64().unwrap();
    let cy = j["rig_time"]["cycles_s"].as_f64().unwrap();
    assert!(close(id, 3.0 * 1024.0 * 0.01), "identification played {id} s, not three 1024-sample periods");
    assert!(close(cy, cycles as f64 * 8192.0 * 0.01), "the cycles played {cy} s");
}

#[test]
fn a_drive_eight_identification_periods_long_converges_on_the_linear_quarter_car() {
    let dir = tempfile::tempdir().unwrap();
    let j = solo_in(dir.path(), "thesis-2dof-lin", &EIGHT_PERIODS);
    assert_eq!(j["status"], "converged", "{j}");
    assert_eq!(j["law_ran"], "fixed-frf");
    let iterations = j["iterations"].as_u64().unwrap();
    assert!(iterations <= 10, "{iterations} cycles");
    assert!(j["united_error_pct"].as_f64().unwrap() <= 1.0, "{j}");
    assert_rig_time(&j, iterations);
}

#[test]
fn a_drive_eight_identification_periods_long_converges_on_the_cubic_quarter_car() {
    let dir = tempfile::tempdir().unwrap();
    let j = solo_in(dir.path(), "thesis-2dof-nl", &EIGHT_PERIODS);
    assert_eq!(j["status"], "converged", "{j}");
    let iterations = j["iterations"].as_u64().unwrap();
    assert!(iterations <= 10, "{iterations} cycles");
    assert!(j["united_error_pct"].as_f64().unwrap() <= 1.0, "{j}");
    assert_rig_time(&j, iterations);
    // the product default law (auto, its gains unset) corrects the long drive too
    let mut extra = EIGHT_PERIODS.to_vec();
    extra.extend(["--set", "iteration.law=\"auto\"", "--unset", "iteration.gain"]);
    let a = solo_in(&dir.path().join("auto"), "thesis-2dof-nl", &extra);
    assert_eq!(a["status"], "converged", "{a}");
    assert_eq!(a["law_ran"], "auto");
    assert!(a["united_error_pct"].as_f64().unwrap() <= 1.0, "{a}");
}

#[test]
fn a_periodic_long_drive_converges_and_its_identification_plays_one_period() {
    // the linear 1-DOF, periodic cycles: the frame-wise correction extends the error periodically
    let dir = tempfile::tempdir().unwrap();
    let long = ["--set", "samples=16384"];
    let j =
        solo_in(dir.path(), "thesis-1dof-lin-random", &[&long[..], &["--set", "identification.samples=1024"]].concat());
    assert_eq!(j["status"], "converged", "{j}");
    assert!(j["united_error_pct"].as_f64().unwrap() <= 1.0, "{j}");
    let whole = [&long[..], &["--set", "identification.samples=16384"]].concat();
    let whole = solo_in(&dir.path().join("whole"), "thesis-1dof-lin-random", &whole);
    let (id, id_whole) =
        (j["rig_time"]["identification_s"].as_f64().unwrap(), whole["rig_time"]["identification_s"].as_f64().unwrap());
    assert!(close(id * 16.0, id_whole), "identification played {id} s, the whole-cycle one {id_whole} s");
    assert_ne!(j["drive_digest"], whole["drive_digest"]);
}

#[test]
fn the_long_drive_is_deterministic_in_one_process_and_in_three() {
    let dir = tempfile::tempdir().unwrap();
    let a = solo_in(&dir.path().join("a"), "thesis-2dof-nl", &EIGHT_PERIODS);
    let b = solo_in(&dir.path().join("b"), "thesis-2dof-nl", &EIGHT_PERIODS);
    assert_eq!(a["drive_digest"], b["drive_digest"], "two solo runs differ");
    let id = run_id(RUN_ID_TAG);
    let out = dir.path().join("run");
    let mut c = Command::new(rigloop());
    c.args(["run", "--scenario", "thesis-2dof-nl"]).args(EIGHT_PERIODS).args(["--json", "--quiet", "--out"]);
    c.arg(&out).args(["--run-id", &format!("{id:016x}")]);
    let o = c.output().unwrap();
    assert_finished(&o, "run");
    assert_eq!(leftovers(id, &default_ipc_root()), Vec::<String>::new(), "shared memory left after the run");
    let run = json(&o);
    assert_eq!(run["drive_digest"], a["drive_digest"], "three processes drive differently from one");
    assert_eq!(run["rig_time"], a["rig_time"]);
}

#[test]
fn an_identification_period_equal_to_the_drive_changes_nothing() {
    // thesis-4dof-nl's drive is 8192 samples: naming its default period keeps the same drive
    let dir = tempfile::tempdir().unwrap();
    let a = solo_in(&dir.path().join("a"), "thesis-4dof-nl", &[]);
    let b = solo_in(&dir.path().join("b"), "thesis-4dof-nl", &["--set", "identification.samples=8192"]);
    assert_eq!(a["drive_digest"], b["drive_digest"]);
    let c = solo_in(&dir.path().join("c"), "thesis-4dof-nl", &["--set", "identification.samples=2048"]);
    assert_ne!(a["drive_digest"], c["drive_digest"], "a shorter period must change the FRF and the drive");
}

#[test]
fn a_bad_identification_period_is_refused_naming_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let out = out.to_str().unwrap();
    for (value, words) in [
        ("1000", "power of two"),
        ("32", "power of two"),
        ("16384", "must not exceed"),
        ("1.5", "identification.samples"),
    ] {
        let set = format!("identification.samples={value}");
        let o = output(&["solo", "--scenario", "thesis-2dof-nl", "--set", "samples=8192", "--set", &set, "--out", out]);
        expect_bad(&o, &["identification.samples", words]);
    }
    // a band between the identification period's lines (0.098 Hz apart), though it holds lines
    // of the drive's (0.012 Hz apart)
    let o = output(&[
        "solo",
        "--scenario",
        "thesis-2dof-nl",
        "--set",
        "samples=8192",
        "--set",
        "identification.samples=1024",
        "--set",
        "identification.band=[0.02, 0.05]",
        "--out",
        out,
    ]);
    expect_bad(&o, &["identification.band", "1024-sample identification period"]);
    // a declared structure is fitted on whole-cycle spectra: refused on a long drive
    let o = output(&[
        "solo",
        "--scenario",
        "thesis-1dof-nl-random",
        "--set",
        "samples=16384",
        "--set",
        "identification.samples=1024",
        "--set",
        "iteration.structure=\"sdof-cubic\"",
        "--out",
        out,
    ]);
    expect_bad(&o, &["identification.samples", "iteration.structure"]);
}
