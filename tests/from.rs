//! `--from RUN_DIR`: a campaign started from an earlier run's FRF and/or final drive identifies
//! nothing and/or plays that drive first, in `solo`, `run` (the same drive digest) and `offline
//! start`; what does not fit the new campaign is refused with exit 2 naming the file.

mod support;
use support::{expect_bad, json, output, rigloop_with, solo, stderr, tmp};

use std::path::Path;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn a_campaign_starts_from_an_earlier_runs_frf_and_drive() {
    let first = tmp("from-first");
    let a = solo(&["--scenario", "thesis-4dof-nl"], &first);
    assert_eq!(a["status"], "converged");
    let a_iterations = a["iterations"].as_u64().unwrap();
    assert!(a_iterations > 2);

    // FRF and drive: the converged drive is played first and is converged again at once
    let both = solo(&["--scenario", "thesis-4dof-nl", "--from", s(&first)], &tmp("from-both"));
    assert_eq!(both["status"], "converged");
    assert_eq!(both["iterations"], 1, "{both}");
    let first_error = both["history"][0]["united_error_pct"].as_f64().unwrap();
    let a_final = a["united_error_pct"].as_f64().unwrap();
    assert!((first_error - a_final).abs() < 1e-3 * a_final + 1e-6, "cycle 1 {first_error} % vs {a_final} %");
    let w = both["warnings"].to_string();
    assert!(w.contains("started from") && w.contains("FRF") && w.contains("drive"), "{w}");

    // the FRF only: no identification, the iteration from a zero drive converges as the first did
    let frf = solo(&["--scenario", "thesis-4dof-nl", "--from", s(&first), "--from-parts", "frf"], &tmp("from-frf"));
    assert_eq!(frf["status"], "converged");
    let it = frf["iterations"].as_u64().unwrap();
    assert!(it.abs_diff(a_iterations) <= 1, "{it} cycles from the stored FRF vs {a_iterations}");
    // the rig time it saves: no identification played, the cycles as many as played
    let secs = |r: &serde_json::Value, k: &str| r["rig_time"][k].as_f64().unwrap();
    assert!(secs(&a, "identification_s") > 0.0, "{}", a["rig_time"]);
    assert_eq!(secs(&frf, "identification_s"), 0.0, "{}", frf["rig_time"]);
    let per_cycle = secs(&a, "cycles_s") / a_iterations as f64;
    assert!((secs(&frf, "cycles_s") - per_cycle * it as f64).abs() < 1e-6 * per_cycle, "{}", frf["rig_time"]);
    assert!(secs(&frf, "total_s") < secs(&a, "total_s"));

    // the drive only: identified again, the stored drive played first
    let drive = solo(&["--scenario", "thesis-4dof-nl", "--from", s(&first), "--from-parts", "drive"], &tmp("from-drv"));
    assert_eq!(drive["iterations"], 1, "{drive}");

    // three processes start from the same files to the same drive
    let run_dir = tmp("from-run");
    let o = std::process::Command::new(rigloop_with(&[]))
        .args(["run", "--scenario", "thesis-4dof-nl", "--quiet", "--json", "--out", s(&run_dir), "--from", s(&first)])
        .args(["--from-parts", "frf"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let r = json(&o);
    assert_eq!(r["drive_digest"], frf["drive_digest"], "run --from and solo --from differ");
    assert_eq!(r["rig_time"], frf["rig_time"], "run --from and solo --from played for different times");
}

#[test]
fn a_start_that_does_not_fit_is_refused() {
    let other = tmp("from-other");
    solo(&["--scenario", "thesis-2dof-lin"], &other);
    let out = tmp("from-refused");
    // another rig's FRF
    let o =
        output(&["solo", "--scenario", "thesis-4dof-nl", "--out", s(&out), "--from", s(&other), "--from-parts", "frf"]);
    expect_bad(&o, &["frf.bin", "no FRF from input"]);
    // another rig's drive
    let o = output(&[
        "solo",
        "--scenario",
        "thesis-4dof-nl",
        "--out",
        s(&out),
        "--from",
        s(&other),
        "--from-parts",
        "drive",
    ]);
    expect_bad(&o, &["drive.drv"]);
    // not a run directory, and parts that do not exist
    let o = output(&["solo", "--out", s(&out), "--from", s(&out.join("nothing"))]);
    expect_bad(&o, &["--from", "not a rigloop run directory"]);
    let o = output(&[
        "solo",
        "--scenario",
        "thesis-2dof-lin",
        "--out",
        s(&out),
        "--from",
        s(&other),
        "--from-parts",
        "frf,law",
    ]);
    expect_bad(&o, &["--from-parts", "law"]);
    // a law that learns from the identification plays cannot skip them
    let cubic = tmp("from-cubic");
    solo(&["--scenario", "thesis-1dof-nl-cosine"], &cubic);
    let o = output(&[
        "solo",
        "--scenario",
        "thesis-1dof-nl-cosine",
        "--out",
        s(&out),
        "--from",
        s(&cubic),
        "--set",
        "iteration.law=\"restoring-force\"",
        "--set",
        "iteration.structure=\"sdof-cubic\"",
    ]);
    expect_bad(&o, &["restoring-force", "identification plays"]);
    assert!(!out.join("drive.drv").exists(), "a refused start wrote a drive");
}

#[test]
fn offline_start_from_an_earlier_run_writes_the_first_drive_at_once() {
    let first = tmp("from-offline-first");
    solo(&["--scenario", "thesis-4dof-nl"], &first);
    let camp = tmp("from-offline");
    let o =
        output(&["offline", "start", "--out", s(&camp), "--format", "csv", "--from", s(&first), "--json", "--quiet"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let r = json(&o);
    assert_eq!(r["from"]["frf"], true);
    assert_eq!(r["play"][0]["file"], "drive-001.csv", "{r}");
    assert!(!camp.join("ident-01.csv").exists(), "identification drives written although the FRF was given");
    let rec = camp.join("rec.csv");
    let p = output(&["play", s(&camp.join("drive-001.csv")), "--out", s(&rec)]);
    assert_eq!(p.status.code(), Some(0), "{}", stderr(&p));
    let n = output(&["offline", "next", s(&camp), s(&rec), "--json"]);
    assert_eq!(n.status.code(), Some(0), "{}", stderr(&n));
    let j = json(&n);
    assert_eq!(j["status"], "converged", "{j}");
    assert_eq!(j["cycle"], 1);
}
