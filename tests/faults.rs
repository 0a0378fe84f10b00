//! Fault injection and recovery (`docs/reliability.md`): `rigloop run --inject` kills (SIGKILL)
//! or freezes (SIGSTOP) a pipeline process at an exact block; the supervisor notices, restarts
//! the processes from the estimator's checkpoint and the campaign ends with the drive digest of
//! an undisturbed `solo`, every fault listed in the summary, and nothing of the run left in
//! `/dev/shm` or the iceoryx2 base directory. They start the real binaries (`cargo build
//! --release --workspace --bins` first). No assertion depends on wall-clock time.
//!
//! The scenario is thesis-2dof-lin with blocks of 50 samples (0.5 s at dt = 0.01), so the stall
//! deadline is its 5 s floor; event waits keep the parallel tests from spinning on 2 cores.

use std::process::{Command, Output};
use std::sync::OnceLock;

mod support;
use support::{convergence_rows, rigloop, run_id, shm_of, stderr};

/// Top bits of this file's run ids (`support::run_id`).
const RUN_ID_TAG: u16 = 0xfa17;

const SCENARIO: [&str; 4] = ["--scenario", "thesis-2dof-lin", "--set", "block=50"];

/// The digest of the undisturbed campaign (solo, one process).
fn fault_free_digest() -> &'static str {
    static DIGEST: OnceLock<String> = OnceLock::new();
    DIGEST.get_or_init(|| {
        let out = tempfile::tempdir().unwrap();
        let o = Command::new(rigloop())
            .arg("solo")
            .args(SCENARIO)
            .args(["--json", "--quiet", "--out"])
            .arg(out.path())
            .output()
            .unwrap();
        assert!(o.status.success(), "solo failed: {}", stderr(&o));
        let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(j["faults"], serde_json::json!([]), "solo lists no faults");
        j["drive_digest"].as_str().unwrap().to_string()
    })
}

/// What a run with faults left.
struct Faulted {
    output: Output,
    out: tempfile::TempDir,
}

/// `rigloop run` of the test scenario with `--inject` for each spec, in its own iceoryx2 base
/// directory; checks that nothing of the run is left in /dev/shm or the base directory.
fn run_with(specs: &[&str]) -> Faulted {
    run_with_options(specs, &["--wait", "event"])
}

/// [`run_with`] with other pipeline options.
fn run_with_options(specs: &[&str], options: &[&str]) -> Faulted {
    let out = tempfile::tempdir().unwrap();
    let base = tempfile::tempdir().unwrap();
    let id = run_id(RUN_ID_TAG);
    let mut c = Command::new(rigloop());
    c.arg("run").args(SCENARIO).args(options).args(["--json", "--quiet", "--force"]);
    c.args(["--run-id", &format!("{id:016x}"), "--out"]).arg(out.path());
    for s in specs {
        c.args(["--inject", s]);
    }
    let output = c.env("RIGLOOP_IPC_ROOT", base.path()).output().unwrap();
    assert_eq!(shm_of(id), Vec::<String>::new(), "/dev/shm holds files of the run");
    let left: Vec<_> = std::fs::read_dir(base.path()).unwrap().flatten().map(|e| e.file_name()).collect();
    assert!(left.is_empty(), "the iceoryx2 base directory holds {left:?}");
    Faulted { output, out }
}

/// Runs with `specs`, expects the fault-free digest and one recovered, injected fault per spec
/// of `process` and `kind` at the spec's point, and a complete convergence.csv.
fn recovers(specs: &[&str], process: &str, kind: &str, points: &[(u64, u64)]) -> serde_json::Value {
    let r = run_with(specs);
    assert_eq!(r.output.status.code(), Some(0), "stderr: {}", stderr(&r.output));
    let j: serde_json::Value = serde_json::from_slice(&r.output.stdout).expect("one JSON summary");
    assert_eq!(j["drive_digest"], fault_free_digest(), "the drive differs from the undisturbed campaign's");
    let faults = j["faults"].as_array().expect("faults is a list");
    assert_eq!(faults.len(), points.len(), "{faults:?}");
    for (f, (cycle, block)) in faults.iter().zip(points) {
        assert_eq!(f["process"], process, "{f}");
        assert_eq!(f["kind"], kind, "{f}");
        assert_eq!(f["injected"], true, "{f}");
        assert_eq!(f["recovered"], true, "{f}");
        assert_eq!(f["cycle"].as_u64(), Some(*cycle), "{f}");
        assert_eq!(f["block"].as_u64(), Some(*block), "{f}");
        assert!(f["detected_after_ms"].as_f64().is_some_and(|ms| ms >= 0.0), "{f}");
    }
    // no convergence record is lost: every cycle of the history, 2 channels each
    let cycles = j["history"].as_array().unwrap().len();
    assert_eq!(j["iterations"].as_u64(), Some(cycles as u64));
    assert_eq!(convergence_rows(r.out.path()), 2 * cycles, "convergence.csv lacks cycles");
    assert!(j["lost_timing_samples"].as_u64().is_some(), "lost_timing_samples is reported");
    j
}

#[test]
fn a_killed_plant_is_restarted_during_identification_and_mid_cycle() {
    let j =
        recovers(&["kill-plant@cycle=0,block=3", "kill-plant@cycle=3,block=5"], "plant", "killed", &[(0, 3), (3, 5)]);
    assert!(j["lost_timing_samples"].as_u64().unwrap() > 0, "the restarted recorders lost timing records");
}

#[test]
fn a_killed_estimator_is_restarted_during_identification_and_mid_cycle() {
    recovers(
        &["kill-estimator@cycle=0,block=7", "kill-estimator@cycle=2,block=11"],
        "estimator",
        "killed",
        &[(0, 7), (2, 11)],
    );
}

#[test]
fn a_killed_recorder_is_restarted_during_identification_and_at_a_cycle_start() {
    recovers(&["kill-recorder@cycle=0,block=1", "kill-recorder@cycle=4"], "recorder", "killed", &[(0, 1), (4, 0)]);
}

#[test]
fn a_stopped_plant_is_detected_and_restarted() {
    let j = recovers(&["stall-plant@cycle=2,block=4"], "plant", "stalled", &[(2, 4)]);
    // detected after the stall deadline (5 s here), not before
    assert!(j["faults"][0]["detected_after_ms"].as_f64().unwrap() >= 5000.0, "{}", j["faults"]);
}

#[test]
fn a_stopped_estimator_is_detected_and_restarted() {
    let j = recovers(&["stall-estimator@cycle=0,block=2"], "estimator", "stalled", &[(0, 2)]);
    assert!(j["faults"][0]["detected_after_ms"].as_f64().unwrap() >= 5000.0, "{}", j["faults"]);
}

#[test]
fn faults_of_every_process_in_one_paced_run_are_all_recovered() {
    // paced: several drive blocks are in flight when the plant dies
    let specs = ["kill-plant@cycle=1,block=3", "kill-recorder@cycle=0,block=5", "kill-estimator@cycle=5,block=1"];
    let r = run_with_options(&specs, &["--mode", "paced", "--pace", "50", "--wait", "event"]);
    assert_eq!(r.output.status.code(), Some(0), "stderr: {}", stderr(&r.output));
    let j: serde_json::Value = serde_json::from_slice(&r.output.stdout).unwrap();
    assert_eq!(j["drive_digest"], fault_free_digest(), "the drive differs from the undisturbed campaign's");
    let seen: Vec<(&str, u64, u64, bool)> = j["faults"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| {
            assert_eq!((f["kind"].as_str(), f["injected"].as_bool()), (Some("killed"), Some(true)), "{f}");
            (
                f["process"].as_str().unwrap(),
                f["cycle"].as_u64().unwrap(),
                f["block"].as_u64().unwrap(),
                f["recovered"] == true,
            )
        })
        .collect();
    assert_eq!(seen, [("recorder", 0, 5, true), ("plant", 1, 3, true), ("estimator", 5, 1, true)]);
    assert!(j["deadline_misses"].as_u64().is_some(), "a paced summary counts deadline misses");
}

#[test]
fn a_process_killed_on_every_restart_ends_the_run_with_3_after_the_cap() {
    // each spec fires once: the fourth death of the plant at the same point is one too many
    let spec = "kill-plant@cycle=1,block=2";
    let r = run_with(&[spec, spec, spec, spec]);
    assert_eq!(r.output.status.code(), Some(3), "stderr: {}", stderr(&r.output));
    let j: serde_json::Value = serde_json::from_slice(&r.output.stdout).expect("one JSON object");
    let message = j["message"].as_str().unwrap();
    assert!(message.contains("rigloop-plant") && message.contains("after 3 restarts"), "{message}");
    assert!(!r.out.path().join("summary.json").exists());
    // the checkpoint is still there, so the campaign can be resumed
    assert!(r.out.path().join("pipeline/estimator.ckpt").is_file());
}

#[test]
fn a_spec_that_never_fires_is_a_warning() {
    let r = run_with(&["kill-recorder@cycle=99"]);
    assert_eq!(r.output.status.code(), Some(0), "stderr: {}", stderr(&r.output));
    let j: serde_json::Value = serde_json::from_slice(&r.output.stdout).unwrap();
    assert_eq!(j["faults"], serde_json::json!([]));
    assert_eq!(j["lost_timing_samples"], 0);
    let w = j["warnings"].as_array().unwrap();
    assert!(w.iter().any(|w| w.as_str().unwrap().contains("kill-recorder@cycle=99 never fired")), "{w:?}");
}

#[test]
fn bad_specs_exit_2_naming_the_spec() {
    for spec in ["kill-plant", "kill-supervisor@cycle=1", "stall-plant@cycle=1,blk=2", "freeze-plant@cycle=1"] {
        let o = Command::new(rigloop()).arg("run").args(SCENARIO).args(["--quiet", "--inject", spec]).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{spec}: {}", stderr(&o));
        assert!(stderr(&o).contains(spec), "{spec}: {}", stderr(&o));
    }
}

#[test]
fn a_fault_ended_by_another_faults_restart_is_still_listed() {
    // The recorder freezes at the first identification block; the estimator is killed at cycle 2,
    // usually before the recorder's stall deadline: the restart ends the stall too, and both
    // faults are listed (in either order: on a slow machine the stall may be noticed first).
    let r = run_with(&["stall-recorder@cycle=0,block=0", "kill-estimator@cycle=2,block=1"]);
    assert_eq!(r.output.status.code(), Some(0), "stderr: {}", stderr(&r.output));
    let j: serde_json::Value = serde_json::from_slice(&r.output.stdout).expect("one JSON summary");
    assert_eq!(j["drive_digest"], fault_free_digest());
    let faults = j["faults"].as_array().expect("faults is a list");
    let mut seen: Vec<(String, String, u64, u64)> = faults
        .iter()
        .map(|f| {
            assert_eq!((f["injected"].as_bool(), f["recovered"].as_bool()), (Some(true), Some(true)), "{f}");
            let s = |k: &str| f[k].as_str().unwrap().to_string();
            (s("process"), s("kind"), f["cycle"].as_u64().unwrap(), f["block"].as_u64().unwrap())
        })
        .collect();
    seen.sort();
    assert_eq!(
        seen,
        vec![("estimator".into(), "killed".into(), 2, 1), ("recorder".into(), "stalled".into(), 0, 0)],
        "{faults:?}"
    );
}

#[test]
fn the_auto_laws_multisecant_state_survives_a_killed_estimator() {
    // The half car at 3.5x force (benches/laws/halfcar-3x.toml, seed 2, 0-20 Hz) takes `auto`
    // four cycles, the later ones with the multisecant step learnt from the cycles played; an
    // estimator killed in cycle 3 restarts from its checkpoint, which must carry that state: the
    // drive is the undisturbed solo's, bit for bit.
    let config = concat!(env!("CARGO_MANIFEST_DIR"), "/benches/laws/halfcar-3x.toml");
    let force = r#"target.force=[{ kind = "random", amplitude = 35000.0, band = [0.0, 20.0] }]"#;
    let case = ["--config", config, "--set", "seed=2", "--set", force, "--json", "--quiet", "--force"];
    let solo_out = tempfile::tempdir().unwrap();
    let solo = Command::new(rigloop()).arg("solo").args(case).arg("--out").arg(solo_out.path()).output().unwrap();
    assert!(solo.status.success(), "solo failed: {}", stderr(&solo));
    let solo: serde_json::Value = serde_json::from_slice(&solo.stdout).unwrap();
    assert!(solo["history"].as_array().unwrap().len() >= 4, "the case no longer reaches cycle 3: {solo}");

    let out = tempfile::tempdir().unwrap();
    let base = tempfile::tempdir().unwrap();
    let id = run_id(RUN_ID_TAG);
    let o = Command::new(rigloop())
        .arg("run")
        .args(case)
        .args(["--wait", "event", "--inject", "kill-estimator@cycle=3,block=5"])
        .args(["--run-id", &format!("{id:016x}"), "--out"])
        .arg(out.path())
        .env("RIGLOOP_IPC_ROOT", base.path())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "stderr: {}", stderr(&o));
    assert_eq!(shm_of(id), Vec::<String>::new(), "/dev/shm holds files of the run");
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let faults = j["faults"].as_array().unwrap();
    assert_eq!(faults.len(), 1, "{faults:?}");
    assert_eq!(faults[0]["recovered"], true, "{faults:?}");
    assert_eq!(j["drive_digest"], solo["drive_digest"], "the restarted estimator lost the law's state");
    assert_eq!(j["history"], solo["history"]);
}
