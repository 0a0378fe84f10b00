//! `rigloop run --rt` and `[realtime]`: the summary's `rt` object states what the kernel granted
//! the plant and the estimator. The test works whether or not this machine permits real-time
//! scheduling and memory locking: it asks the kernel itself (same user and limits as the
//! children) and compares. Needs the pipeline binaries (`cargo build --release --workspace --bins`).

use std::path::Path;
use std::process::{Command, Output};

mod support;
use support::json;

/// `rigloop ARGS --json --quiet --out OUT` (a `run` needs the pipeline binaries beside it).
fn rigloop(args: &[&str], out: &Path) -> Output {
    Command::new(support::rigloop())
        .args(args)
        .args(["--json", "--quiet", "--out"])
        .arg(out)
        .output()
        .expect("rigloop runs")
}

/// Whether this process may take SCHED_FIFO at `priority` (probed on a scratch thread, then
/// undone).
fn fifo_permitted(priority: i32) -> bool {
    std::thread::spawn(move || {
        let p = libc::sched_param { sched_priority: priority };
        // SAFETY: scheduling calls on the calling thread with valid parameters.
        unsafe {
            let ok = libc::sched_setscheduler(0, libc::SCHED_FIFO, &p) == 0;
            let normal = libc::sched_param { sched_priority: 0 };
            libc::sched_setscheduler(0, libc::SCHED_OTHER, &normal);
            ok
        }
    })
    .join()
    .unwrap()
}

/// Whether this process may lock its current memory (probed, then unlocked).
fn mlock_permitted() -> bool {
    // SAFETY: mlockall/munlockall have no memory-safety preconditions.
    unsafe {
        let ok = libc::mlockall(libc::MCL_CURRENT) == 0;
        libc::munlockall();
        ok
    }
}

fn check_rt(j: &serde_json::Value, priority: i32) {
    let rt = &j["rt"];
    assert!(rt.is_object(), "summary lacks rt: {j}");
    let fifo = fifo_permitted(priority);
    let lock = mlock_permitted();
    assert_eq!(rt["sched_fifo"].as_bool(), Some(fifo), "{rt}");
    assert_eq!(rt["mlockall"].as_bool(), Some(lock), "{rt}");
    assert_eq!(rt["requested_priority"].as_i64(), Some(priority as i64), "{rt}");
    let want_priority = if fifo { serde_json::json!(priority) } else { serde_json::Value::Null };
    assert_eq!(rt["priority"], want_priority, "{rt}");
    for role in ["plant", "estimator"] {
        assert_eq!(rt[role]["sched_fifo"].as_bool(), Some(fifo), "{role}: {rt}");
        assert_eq!(rt[role]["mlockall"].as_bool(), Some(lock), "{role}: {rt}");
    }
    // How the loops waited and what the kernel granted, read back by each process.
    let s = &rt["scheduling"];
    check_scheduling(s, if fifo { "SCHED_FIFO" } else { "SCHED_OTHER" });
    if fifo {
        assert_eq!(s["plant"]["priority"].as_i64(), Some(priority as i64), "{s}");
    }
}

/// A `scheduling` object of a paced event-mode run whose processes run under `policy`.
fn check_scheduling(s: &serde_json::Value, policy: &str) {
    for role in ["plant", "estimator"] {
        assert_eq!(s[role]["policy"].as_str(), Some(policy), "{role}: {s}");
        assert!(s[role]["cpus"].as_array().is_some_and(|c| !c.is_empty()), "{role}: {s}");
        assert_eq!(s[role]["receive_wait"].as_str(), Some("block on the event"), "{role}: {s}");
    }
    // event mode: the paced plant sleeps to each slot (absolute clock_nanosleep); the estimator
    // does not pace
    assert_eq!(s["plant"]["deadline_wait"].as_str(), Some("sleep (clock_nanosleep, absolute)"), "{s}");
    assert!(s["estimator"]["deadline_wait"].is_null(), "{s}");
    assert!(s["wait"].as_str().is_some_and(|w| w.starts_with("plant slots: sleep")), "{s}");
    // read from /proc when it is there
    let proc_period = std::fs::read_to_string("/proc/sys/kernel/sched_rt_period_us").ok();
    assert_eq!(s["sched_rt_period_us"].as_i64(), proc_period.and_then(|t| t.trim().parse().ok()), "{s}");
}

#[test]
fn rt_run_reports_what_was_granted_and_keeps_the_digest() {
    let dir = tempfile::tempdir().unwrap();
    let solo = rigloop(&["solo", "--scenario", "thesis-2dof-lin"], &dir.path().join("solo"));
    let digest = json(&solo)["drive_digest"].clone();
    let args = ["run", "--scenario", "thesis-2dof-lin", "--mode", "paced", "--pace", "200", "--wait", "event"];
    let mut a = args.to_vec();
    a.extend(["--rt", "--rt-priority", "7"]);
    let o = rigloop(&a, &dir.path().join("rt"));
    assert!(o.status.code().is_some_and(|c| c <= 1), "{:?}: {}", o.status, String::from_utf8_lossy(&o.stderr));
    let j = json(&o);
    check_rt(&j, 7);
    assert_eq!(j["drive_digest"], digest, "--rt changed the drive");
    let stderr = String::from_utf8_lossy(&o.stderr);
    if !fifo_permitted(7) {
        assert!(stderr.contains("SCHED_FIFO") && stderr.contains("normal scheduling"), "no clear warning: {stderr}");
    }

    // The scenario key does the same; without either there is no rt object.
    let mut a = args.to_vec();
    a.extend(["--set", "realtime.enabled=true", "--set", "realtime.priority=9"]);
    let j = json(&rigloop(&a, &dir.path().join("key")));
    check_rt(&j, 9);
    let j = json(&rigloop(&args, &dir.path().join("plain")));
    assert!(j.get("rt").is_none(), "rt without --rt: {}", j["rt"]);
    // without --rt the run directory still says how the loops waited and ran
    let text = std::fs::read_to_string(dir.path().join("plain/scheduling.json")).expect("scheduling.json");
    check_scheduling(&serde_json::from_str(&text).unwrap(), "SCHED_OTHER");
}

#[test]
fn bad_rt_priority_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let o = rigloop(&["run", "--scenario", "thesis-2dof-lin", "--rt", "--rt-priority", "100"], dir.path());
    assert_eq!(o.status.code(), Some(2));
    let o = rigloop(&["run", "--scenario", "thesis-2dof-lin", "--set", "realtime.priority=0"], dir.path());
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("realtime.priority"), "{}", String::from_utf8_lossy(&o.stderr));
}
