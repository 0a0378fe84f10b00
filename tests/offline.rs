//! The offline loop end to end (`docs/offline.md`): `offline start`, `identify` and `next` with
//! `rigloop play` as the rig, through files only, give the drive `solo` gives (bit for bit
//! through CSV files, to 32-bit float rounding through RPC-III); every step's JSON; a repeated
//! step; bad responses refused with exit 2 naming the file; `--force` and `--resume` on a
//! campaign directory.

mod support;
use support::{expect_bad, json, output, solo, stderr, tmp};

use std::path::{Path, PathBuf};

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// `rigloop play --scenario SCENARIO DRIVE --out OUT --force`.
fn play(scenario: &str, drive: &Path, out: &Path) {
    play_with(scenario, &[], drive, out)
}

/// [`play`] with the scenario overrides `extra` (`--set KEY=VALUE`...).
fn play_with(scenario: &str, extra: &[&str], drive: &Path, out: &Path) {
    let mut args = vec!["play", "--scenario", scenario];
    args.extend_from_slice(extra);
    args.extend([s(drive), "--out", s(out), "--force", "--json"]);
    let o = output(&args);
    assert_eq!(o.status.code(), Some(0), "play {}: {}", drive.display(), stderr(&o));
    assert_eq!(json(&o)["played"], true);
}

/// The files a step's JSON says to play.
fn files(report: &serde_json::Value, dir: &Path) -> Vec<PathBuf> {
    let play = report["play"].as_array().expect("play list");
    play.iter().map(|p| dir.join(p["file"].as_str().unwrap())).collect()
}

/// Runs a whole offline campaign of `scenario` in `format` with `play` as the rig; returns the
/// final step's report and the number of `next` steps.
fn offline_loop(scenario: &str, format: &str, dir: &Path, ext: &str) -> (serde_json::Value, usize) {
    offline_loop_with(scenario, &[], format, dir, ext)
}

/// [`offline_loop`] with the scenario overrides `extra` given to `start` and to every play.
fn offline_loop_with(
    scenario: &str,
    extra: &[&str],
    format: &str,
    dir: &Path,
    ext: &str,
) -> (serde_json::Value, usize) {
    let mut start = vec!["offline", "start", "--scenario", scenario];
    start.extend_from_slice(extra);
    start.extend(["--out", s(dir), "--format", format, "--json"]);
    let o = output(&start);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let start = json(&o);
    assert_eq!(start["step"], "start");
    let drives = files(&start, dir);
    assert!(!drives.is_empty());
    assert!(dir.join("PLAY.md").is_file());
    let mut responses = Vec::new();
    for (i, d) in drives.iter().enumerate() {
        let r = dir.join(format!("rec-ident-{i}.{ext}"));
        play_with(scenario, extra, d, &r);
        responses.push(r);
    }
    let mut args = vec!["offline", "identify", s(dir)];
    args.extend(responses.iter().map(|r| s(r)));
    args.push("--json");
    let o = output(&args);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let mut report = json(&o);
    assert_eq!(report["step"], "identify");
    assert!(report["frf"]["lines"].as_u64().unwrap() > 0);
    assert!(report["frf"]["coherence_min"].as_f64().unwrap() > 0.9);
    let mut steps = 0;
    while report["status"].is_null() {
        let drive = dir.join(report["drive"]["file"].as_str().unwrap());
        assert!(drive.is_file(), "{} missing", drive.display());
        let rec = dir.join(format!("rec-{steps}.{ext}"));
        play_with(scenario, extra, &drive, &rec);
        let o = output(&["offline", "next", s(dir), s(&rec), "--json"]);
        assert!(matches!(o.status.code(), Some(0 | 1)), "{}", stderr(&o));
        report = json(&o);
        assert_eq!(report["step"], "next");
        assert_eq!(report["cycle"].as_u64().unwrap() as usize, steps + 1);
        steps += 1;
        assert!(steps <= 60, "the loop does not end");
    }
    (report, steps)
}

#[test]
fn the_loop_through_csv_files_gives_solos_drive_bit_for_bit() {
    for scenario in ["thesis-4dof-nl", "full-car-nl"] {
        let dir = tmp(&format!("offline-csv-{scenario}"));
        let (last, steps) = offline_loop(scenario, "csv", &dir, "csv");
        let reference = solo(&["--scenario", scenario], &tmp(&format!("offline-solo-{scenario}")));
        let summary = &last["summary"];
        assert_eq!(summary["status"], reference["status"], "{scenario}");
        assert_eq!(summary["drive_digest"], reference["drive_digest"], "{scenario}: the file loop changed the drive");
        assert_eq!(summary["iterations"], reference["iterations"]);
        assert_eq!(steps as u64, reference["iterations"].as_u64().unwrap());
        // the campaign directory is a complete run directory
        for f in ["summary.json", "drive.drv", "response.rsp", "convergence.csv", "frf.bin", "report.html"] {
            assert!(dir.join(f).is_file(), "{scenario}: {f} missing");
        }
        assert!(last["rig_time_s"].as_f64().unwrap() > 0.0);
        // the rig time survives the checkpoints between steps
        assert_eq!(summary["rig_time"], reference["rig_time"], "{scenario}");
        let o = output(&["report", s(&dir)]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    }
}

/// A drive eight identification periods long through files: the identification files hold
/// 1024-sample periods, the drive files the 8192-sample cycle, and the loop gives solo's drive.
#[test]
fn a_long_drive_through_csv_files_gives_solos_drive_bit_for_bit() {
    let extra = ["--set", "samples=8192", "--set", "identification.samples=1024"];
    let dir = tmp("offline-long");
    let (last, steps) = offline_loop_with("thesis-2dof-nl", &extra, "csv", &dir, "csv");
    let mut args = vec!["--scenario", "thesis-2dof-nl"];
    args.extend_from_slice(&extra);
    let reference = solo(&args, &tmp("offline-long-solo"));
    let summary = &last["summary"];
    assert_eq!(summary["status"], "converged");
    assert_eq!(summary["drive_digest"], reference["drive_digest"], "the file loop changed the long drive");
    assert_eq!(steps as u64, reference["iterations"].as_u64().unwrap());
    assert_eq!(summary["rig_time"], reference["rig_time"]);
}

#[test]
fn the_loop_through_rpc3_files_matches_solo_to_float_rounding() {
    let dir = tmp("offline-rpc3");
    let (last, steps) = offline_loop("thesis-4dof-nl", "rpc3", &dir, "rsp");
    let reference = solo(&["--scenario", "thesis-4dof-nl"], &tmp("offline-rpc3-solo"));
    assert_eq!(last["status"], "converged");
    assert_eq!(steps as u64, reference["iterations"].as_u64().unwrap());
    let (a, b) =
        (last["summary"]["united_error_pct"].as_f64().unwrap(), reference["united_error_pct"].as_f64().unwrap());
    // 32-bit float samples round the drive and the response at 6e-8 relative
    assert!((a - b).abs() < 1e-4 * b, "offline {a} % vs solo {b} %");
}

#[test]
fn steps_are_repeatable_and_refuse_what_does_not_fit() {
    let dir = tmp("offline-steps");
    let scenario = "thesis-2dof-lin";
    let o = output(&["offline", "start", "--scenario", scenario, "--out", s(&dir), "--format", "csv", "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let drives = files(&json(&o), &dir);
    let rec: Vec<PathBuf> = (0..drives.len()).map(|i| dir.join(format!("r{i}.csv"))).collect();
    for (d, r) in drives.iter().zip(&rec) {
        play(scenario, d, r);
    }
    // the wrong number of responses
    let o = output(&["offline", "identify", s(&dir), s(&rec[0]), s(&rec[0])]);
    if drives.len() != 2 {
        expect_bad(&o, &["identification responses given"]);
    }
    // a response in the wrong unit: z in mm where the rig's output is in m
    let text = std::fs::read_to_string(&rec[0]).unwrap();
    let mm = dir.join("mm.csv");
    std::fs::write(&mm, text.replacen("[m]", "[mm]", 1)).unwrap();
    let mut args = vec!["offline", "identify", s(&dir), s(&mm)];
    args.extend(rec.iter().skip(1).map(|r| s(r)));
    expect_bad(&output(&args), &["mm.csv", "mm", "in m"]);
    // a response too short for its play
    let short = dir.join("short.csv");
    let lines: Vec<&str> = text.lines().collect();
    std::fs::write(&short, lines[..lines.len() / 3].join("\n") + "\n").unwrap();
    let mut args = vec!["offline", "identify", s(&dir), s(&short)];
    args.extend(rec.iter().skip(1).map(|r| s(r)));
    expect_bad(&output(&args), &["short.csv", "samples"]);
    // nothing was taken: the right files still identify
    let mut args = vec!["offline", "identify", s(&dir)];
    args.extend(rec.iter().map(|r| s(r)));
    args.push("--json");
    let first = output(&args);
    assert_eq!(first.status.code(), Some(0), "{}", stderr(&first));
    // the same step again, with the same files: the same report, nothing changed
    let again = output(&args);
    assert_eq!(again.status.code(), Some(0), "{}", stderr(&again));
    assert_eq!(json(&first), json(&again));
    // identification with other files, once it is done, is refused and says what comes next
    let mut args = vec!["offline", "identify", s(&dir), s(&rec[0])];
    args.extend(rec.iter().skip(1).map(|r| s(r)));
    args[3] = s(&mm);
    let err = expect_bad(&output(&args), &["identification is done already", "offline next"]);
    assert!(err.contains("drive-001"), "{err}");
    // status says what to play
    let st = json(&output(&["offline", "status", s(&dir), "--json"]));
    assert_eq!(st["stage"], "iterate");
    assert_eq!(st["play"][0]["file"], "drive-001.csv");
    // --resume of `run` is refused on an offline campaign, naming the offline step
    let o = output(&["run", "--resume", s(&dir)]);
    expect_bad(&o, &["offline campaign", "offline next"]);
    // a drive cycle's response, then the same again
    let r1 = dir.join("c1.csv");
    play(scenario, &dir.join("drive-001.csv"), &r1);
    let n1 = output(&["offline", "next", s(&dir), s(&r1), "--json"]);
    assert!(matches!(n1.status.code(), Some(0 | 1)), "{}", stderr(&n1));
    let n1again = output(&["offline", "next", s(&dir), s(&r1), "--json"]);
    assert_eq!(json(&n1), json(&n1again));
    // --force on the campaign directory keeps the user's recordings
    let o = output(&["offline", "start", "--scenario", scenario, "--out", s(&dir), "--force", "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    for r in rec.iter().chain([&r1, &mm, &short]) {
        assert!(r.is_file(), "--force deleted the user's {}", r.display());
    }
    assert!(!dir.join("drive-001.csv").exists(), "--force kept a drive of the old campaign");
}

#[test]
fn play_refuses_what_it_cannot_play() {
    let dir = tmp("play-bad");
    let o = output(&[
        "offline",
        "start",
        "--scenario",
        "thesis-2dof-lin",
        "--out",
        s(&dir.join("c")),
        "--format",
        "csv",
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let drive = files(&json(&o), &dir.join("c"))[0].clone();
    // a drive at another sample interval than the scenario's rig
    let o = output(&[
        "play",
        "--scenario",
        "thesis-2dof-lin",
        "--set",
        "dt=0.002",
        s(&drive),
        "--out",
        s(&dir.join("r.csv")),
    ]);
    expect_bad(&o, &["sampled every", "0.002"]);
    // an existing --out is not overwritten without --force
    std::fs::write(dir.join("mine.csv"), "keep me").unwrap();
    let o = output(&["play", "--scenario", "thesis-2dof-lin", s(&drive), "--out", s(&dir.join("mine.csv"))]);
    expect_bad(&o, &["mine.csv", "--force"]);
    assert_eq!(std::fs::read_to_string(dir.join("mine.csv")).unwrap(), "keep me");
    // a drive with a channel the model does not have (fx where the half car has fa and fb)
    let c2 = dir.join("c2");
    let o = output(&["offline", "start", "--scenario", "thesis-4dof-nl", "--out", s(&c2), "--format", "csv", "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let drive = files(&json(&o), &c2)[0].clone();
    let text = std::fs::read_to_string(&drive).unwrap();
    let first = text.lines().next().unwrap().to_string();
    let renamed = first.replacen("fa [N]", "fx [N]", 1);
    assert_ne!(first, renamed, "header {first}");
    std::fs::write(dir.join("renamed.csv"), text.replacen(&first, &renamed, 1)).unwrap();
    let o =
        output(&["play", "--scenario", "thesis-2dof-lin", s(&dir.join("renamed.csv")), "--out", s(&dir.join("r.csv"))]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("renamed.csv"), "{err}");
}
