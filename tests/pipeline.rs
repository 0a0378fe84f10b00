//! Integration tests of `rigloop run`: they start the real binaries (build them first with
//! `cargo build --release --workspace --bins`; the pipeline binaries must sit beside `rigloop`).
//! No assertion depends on wall-clock time.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

mod support;
use support::{
    absent_run_id, assert_finished, child_pid, default_ipc_root, ipc_dir_of, json, leftovers, rigloop, run_id, shm_of,
    signal, stderr, survivors, wait_for, wait_for_some,
};

/// Top bits of this file's run ids (`support::run_id`).
const RUN_ID_TAG: u16 = 0x7e57;

/// `rigloop ARGS --json --quiet --out OUT`; a `run` also gets the run id `id` (hidden option), so
/// its shared-memory prefix is known.
fn command(id: u64, args: &[&str], out: &Path) -> Command {
    let mut c = Command::new(rigloop());
    c.args(args).args(["--json", "--quiet", "--out"]).arg(out);
    if args.first() == Some(&"run") {
        c.args(["--run-id", &format!("{id:016x}")]);
    }
    c
}

fn solo_digest(scenario: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let o = command(0, &["solo", "--scenario", scenario], dir.path()).output().unwrap();
    assert_finished(&o, "solo");
    json(&o)["drive_digest"].as_str().unwrap().to_string()
}

/// The JSON summary of `rigloop solo --scenario SCENARIO EXTRA`, which must finish.
fn solo_json(scenario: &str, extra: &[&str]) -> serde_json::Value {
    let dir = tempfile::tempdir().unwrap();
    let mut args = vec!["solo", "--scenario", scenario];
    args.extend_from_slice(extra);
    let o = command(0, &args, dir.path()).output().unwrap();
    assert_finished(&o, &format!("{args:?}"));
    json(&o)
}

fn run_ok(scenario: &str, extra: &[&str]) -> serde_json::Value {
    let mut args = vec!["run", "--scenario", scenario];
    args.extend_from_slice(extra);
    run_args_ok(&args)
}

/// `rigloop ARGS` (a `run`) that must finish with three processes, a complete run directory
/// and nothing of it left in shared memory.
fn run_args_ok(args: &[&str]) -> serde_json::Value {
    let dir = tempfile::tempdir().unwrap();
    let id = run_id(RUN_ID_TAG);
    let o = command(id, args, dir.path()).output().unwrap();
    assert_finished(&o, &format!("{args:?}"));
    assert_eq!(leftovers(id, &default_ipc_root()), Vec::<String>::new(), "shared memory left after the run");
    let j = json(&o);
    assert_eq!(j["processes"], 3);
    for f in ["summary.json", "convergence.csv", "frf.csv", "drive.drv", "histograms/drive_latency.hgrm"] {
        assert!(dir.path().join(f).is_file(), "run directory lacks {f}");
    }
    j
}

fn check_timing(j: &serde_json::Value, paced: bool) {
    let mut names = vec!["drive_latency", "response_latency", "plant_block_compute", "estimator_correction"];
    if paced {
        names.push("paced_lateness");
        assert!(j["deadline_misses"].is_u64(), "paced run lacks deadline_misses");
    }
    for n in names {
        assert!(j["timing"][n]["count"].as_u64().unwrap_or(0) > 0, "timing {n} is empty: {}", j["timing"]);
    }
}

/// `scenario` run free with spin waits and paced at `pace` times real time with event waits:
/// both give solo's drive and a full timing summary.
fn run_equals_solo_in_every_mode(scenario: &str, pace: &str) {
    let solo = solo_digest(scenario);
    let free = run_ok(scenario, &["--mode", "free", "--wait", "spin"]);
    assert_eq!(free["drive_digest"].as_str().unwrap(), solo, "free/spin digest differs from solo");
    check_timing(&free, false);
    let paced = run_ok(scenario, &["--mode", "paced", "--pace", pace, "--wait", "event"]);
    assert_eq!(paced["drive_digest"].as_str().unwrap(), solo, "paced/event digest differs from solo");
    check_timing(&paced, true);
}

#[test]
fn quarter_car_run_equals_solo_in_every_mode() {
    run_equals_solo_in_every_mode("thesis-2dof-nl", "1000");
}

#[test]
fn half_car_run_equals_solo_in_every_mode() {
    run_equals_solo_in_every_mode("thesis-4dof-nl", "2000");
}

#[test]
fn pace_without_paced_mode_is_a_warning_not_silence() {
    let j = run_ok("thesis-2dof-lin", &["--pace", "10"]);
    let w = j["warnings"].as_array().expect("a warnings list");
    assert!(w.iter().any(|w| w.as_str().unwrap().contains("--pace 10 is ignored")), "{w:?}");
    assert!(j["run_dir"].as_str().is_some_and(|d| Path::new(d).is_absolute()), "{}", j["run_dir"]);
}

#[test]
fn two_concurrent_runs_both_succeed() {
    let (d1, d2) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let (i1, i2) = (run_id(RUN_ID_TAG), run_id(RUN_ID_TAG));
    let args = ["run", "--scenario", "thesis-2dof-lin", "--wait", "event"];
    let c1 = command(i1, &args, d1.path()).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    let c2 = command(i2, &args, d2.path()).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    let (o1, o2) = (c1.wait_with_output().unwrap(), c2.wait_with_output().unwrap());
    for o in [&o1, &o2] {
        assert_finished(o, "a concurrent run");
    }
    assert_eq!(json(&o1)["drive_digest"], json(&o2)["drive_digest"]);
    assert_eq!(leftovers(i1, &default_ipc_root()), Vec::<String>::new());
    assert_eq!(leftovers(i2, &default_ipc_root()), Vec::<String>::new());
}

#[test]
fn sequence_gap_is_reported() {
    let dir = tempfile::tempdir().unwrap();
    let id = run_id(RUN_ID_TAG);
    let o = command(id, &["run", "--scenario", "thesis-2dof-lin", "--test-skip-sequence", "3"], dir.path())
        .output()
        .unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(3), "want exit 3, stderr: {err}");
    assert!(
        err.contains("sequence gap") && err.contains("expected block 3, got 4"),
        "stderr does not name the gap: {err}"
    );
    let j = json(&o);
    assert_eq!((j["status"].as_str(), j["exit_code"].as_u64()), (Some("error"), Some(3)), "--json failure: {j}");
    // the estimator saw the gap and left it typed; the supervisor reports it beside the sentence
    assert_eq!(j["lost_blocks"].as_u64(), Some(1), "the one block skipped is reported as lost: {j}");
    assert!(j["message"].as_str().unwrap().contains("expected block 3, got 4"), "{j}");
    assert_eq!(leftovers(id, &default_ipc_root()), Vec::<String>::new(), "shared memory left after the failed run");
}

/// Starts thesis-4dof-nl paced at `pace` times real time (20: long enough to be interrupted
/// mid-run) and returns once its plant runs and its shared memory exists, with the plant's pid.
fn start_slow_run(id: u64, out: &Path, pace: &str) -> (std::process::Child, u32) {
    let c = command(
        id,
        &["run", "--scenario", "thesis-4dof-nl", "--mode", "paced", "--pace", pace, "--wait", "event"],
        out,
    )
    .stdout(Stdio::piped())
    .stderr(Stdio::piped())
    .spawn()
    .unwrap();
    let plant = wait_for_some("the plant process", Duration::from_secs(30), || child_pid(c.id(), "rigloop-plant"));
    // The leftover checks after the run are not blind: while it is alive, the same helpers see
    // its shared memory under its prefix and its iceoryx2 directory (a wrong or unreadable
    // prefix would time out here), and nothing of a run id no run has.
    wait_for(&format!("shared memory of the live run {id:016x}"), Duration::from_secs(60), || !shm_of(id).is_empty());
    assert!(ipc_dir_of(id, &default_ipc_root()).is_dir(), "no iceoryx2 directory of the live run {id:016x}");
    // a moment for the campaign to get under way (a signal during the start-up is another case)
    std::thread::sleep(Duration::from_millis(300));
    let absent = absent_run_id(id);
    assert_eq!(leftovers(absent, &default_ipc_root()), Vec::<String>::new(), "the leftover check matches any run");
    (c, plant)
}

#[test]
fn a_plant_killed_from_outside_is_restarted_and_leaves_no_shared_memory() {
    let dir = tempfile::tempdir().unwrap();
    let id = run_id(RUN_ID_TAG);
    // the campaign is played to its end after the restart: faster than the interrupted runs
    let (c, plant) = start_slow_run(id, dir.path(), "100");
    signal(plant, libc::SIGKILL);
    let o = c.wait_with_output().unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(0), "want the campaign recovered, stderr: {err}");
    let j = json(&o);
    // a real (not injected) crash: noticed, the processes restarted from the checkpoint
    let faults = j["faults"].as_array().expect("faults");
    assert_eq!(faults.len(), 1, "{faults:?}");
    assert_eq!((faults[0]["process"].as_str(), faults[0]["kind"].as_str()), (Some("plant"), Some("killed")));
    assert_eq!((faults[0]["injected"].as_bool(), faults[0]["recovered"].as_bool()), (Some(false), Some(true)));
    assert_eq!(j["drive_digest"].as_str(), Some(solo_digest("thesis-4dof-nl").as_str()), "the recovered drive differs");
    assert_eq!(
        leftovers(id, &default_ipc_root()),
        Vec::<String>::new(),
        "shared memory left after the plant was killed"
    );
}

#[test]
fn sigint_stops_the_run_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let id = run_id(RUN_ID_TAG);
    let (c, _) = start_slow_run(id, dir.path(), "20");
    // SIGINT, as Ctrl-C sends it
    signal(c.id(), libc::SIGINT);
    let o = c.wait_with_output().unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(130), "want exit 130, stderr: {err}");
    assert!(err.contains("SIGINT"), "the message does not say it was interrupted: {err}");
    assert_eq!(json(&o)["status"], "interrupted", "the interrupted run's summary is printed");
    assert_eq!(leftovers(id, &default_ipc_root()), Vec::<String>::new(), "shared memory left after Ctrl-C");
    // No process of this run is left: none has the run directory on its command line.
    let left = survivors(&dir.path().to_string_lossy());
    assert!(left.is_empty(), "processes outlived the interrupted run: {left:?}");
}

#[test]
fn measured_target_run_equals_solo() {
    // A simulated campaign's target.rsp is the measured target of both a solo and a run.
    let src = tempfile::tempdir().unwrap();
    let o = command(0, &["solo", "--scenario", "thesis-2dof-nl"], src.path()).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let target = src.path().join("target.rsp");
    let target = target.to_str().unwrap();
    let solo = solo_json("thesis-2dof-nl", &["--target", target]);
    let run = run_ok("thesis-2dof-nl", &["--target", target]);
    assert_eq!(run["status"], "converged");
    assert!(run["force_error_pct"].is_null());
    assert_eq!(run["drive_digest"], solo["drive_digest"]);
}

#[test]
fn sensor_noise_on_every_response_is_the_same_in_three_processes() {
    let extra = ["--set", "target.noise.on=\"all\"", "--set", "iteration.max_iterations=4"];
    let solo = solo_json("thesis-2dof-nl-snr30", &extra);
    let run = run_ok("thesis-2dof-nl-snr30", &extra);
    assert_eq!(run["iterations"], 4);
    assert_eq!(run["drive_digest"], solo["drive_digest"]);
}

#[test]
fn diverging_campaign_reports_the_same_in_three_processes() {
    // The cubic 1-DOF chirp case blows up (a non-finite cycle): status diverged, exit 1, the
    // best drive kept, and the summary (with null errors for the blown-up cycle) still reads.
    let dir = tempfile::tempdir().unwrap();
    let o = command(0, &["solo", "--scenario", "thesis-1dof-nl-chirp"], dir.path()).output().unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let solo = json(&o);
    let run = run_ok("thesis-1dof-nl-chirp", &[]);
    assert_eq!(run["status"], "diverged");
    assert_eq!(run["drive_digest"], solo["drive_digest"]);
    assert_eq!(run["history"], solo["history"]);
    let last = run["history"].as_array().unwrap().last().unwrap().clone();
    assert!(last["united_error_pct"].is_null(), "the blown-up cycle's error should be null: {last}");
}

#[test]
fn long_campaign_loses_no_stats_and_equals_solo() {
    // 500 drive cycles: thousands of stats records reach the recorder; none may be dropped
    // (a dropped one is a sequence gap, which fails the run).
    let solo = solo_digest("thesis-2dof-nl-snr12-smallgain");
    for wait in ["spin", "event"] {
        let run = run_ok("thesis-2dof-nl-snr12-smallgain", &["--wait", wait]);
        assert_eq!(run["iterations"], 500);
        assert_eq!(run["drive_digest"], solo.as_str(), "{wait}");
        // One correction per drive: the first (H+ T) and one after each of the first 499 cycles.
        assert_eq!(run["timing"]["estimator_correction"]["count"], 500, "{wait}");
    }
}

#[test]
fn auto_law_run_equals_solo() {
    // The product default law (linear-convolution step, noise awareness, line search) on the
    // noisy quarter car: bit-identical drives in one and three processes.
    let extra = ["--unset", "iteration.law", "--unset", "iteration.gain"];
    let solo = solo_json("thesis-2dof-nl-snr12", &extra);
    assert_eq!(solo["law"], "auto");
    let run = run_ok("thesis-2dof-nl-snr12", &extra);
    assert_eq!(run["law"], "auto");
    assert_eq!(run["drive_digest"], solo["drive_digest"]);
    assert_eq!(run["history"], solo["history"]);
}

#[test]
fn auto_multisecant_run_equals_solo() {
    // The half car at 3.5x force (benches/laws/halfcar-3x.toml, seed 2, 0-20 Hz road) takes
    // `auto` four cycles, the later ones with the multisecant step learnt from the cycles played:
    // that state must give bit-identical drives in one and three processes.
    let config = concat!(env!("CARGO_MANIFEST_DIR"), "/benches/laws/halfcar-3x.toml");
    let force = r#"target.force=[{ kind = "random", amplitude = 35000.0, band = [0.0, 20.0] }]"#;
    let case = ["--config", config, "--set", "seed=2", "--set", force];
    let dir = tempfile::tempdir().unwrap();
    let mut args = vec!["solo"];
    args.extend_from_slice(&case);
    let solo = json(&command(0, &args, dir.path()).output().unwrap());
    assert_eq!(solo["law"], "auto");
    assert!(solo["history"].as_array().unwrap().len() >= 3, "too few cycles to use the multisecant: {solo}");
    args[0] = "run";
    let run = run_args_ok(&args);
    assert_eq!(run["drive_digest"], solo["drive_digest"]);
    assert_eq!(run["history"], solo["history"]);
}

#[test]
fn restoring_force_law_run_equals_solo() {
    let sets = ["--set", "iteration.law=\"restoring-force\"", "--set", "iteration.structure=\"sdof-cubic\""];
    let solo = solo_json("thesis-1dof-nl-cosine", &sets);
    assert_eq!(solo["status"], "converged");
    assert_eq!(solo["law"], "restoring-force");
    let run = run_ok("thesis-1dof-nl-cosine", &sets);
    assert_eq!(run["drive_digest"], solo["drive_digest"], "three processes drive differently from one");
    assert_eq!(run["iterations"], solo["iterations"]);
}
