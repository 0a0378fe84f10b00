//! Unix manners and ownership of runs (`docs/reliability.md`): SIGINT/SIGTERM end `run` and
//! `solo` with 130/143 and everything finished on disk, a closed stdout ends quietly,
//! physically impossible bands are refused, and `rigloop clean` removes only dead runs of this
//! user. They start the real binaries (`cargo build --release --workspace --bins` first). No
//! assertion depends on wall-clock time; waits have generous "it did not hang" bounds.

use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

mod support;
use support::{
    assert_finished, convergence_rows, json, rigloop, run_id, shm_of, signal, signal_group, stderr, survivors, wait_for,
};

/// Top bits of this file's run ids (`support::run_id`).
const RUN_ID_TAG: u16 = 0x7e58;

const SIGINT: i32 = libc::SIGINT;
const SIGTERM: i32 = libc::SIGTERM;

/// A paced run of thesis-4dof-nl (4 outputs) slow enough to be stopped mid-campaign, its
/// iceoryx2 base directory `root` if given; stdout and stderr not yet redirected.
fn slow_run_command(id: u64, out: &Path, root: Option<&Path>) -> Command {
    let mut c = Command::new(rigloop());
    c.args(["run", "--scenario", "thesis-4dof-nl", "--mode", "paced", "--pace", "20", "--wait", "event"])
        .args(["--json", "--quiet", "--run-id", &format!("{id:016x}"), "--out"])
        .arg(out);
    if let Some(r) = root {
        c.env("RIGLOOP_IPC_ROOT", r);
    }
    c
}

/// [`slow_run_command`] started with its stdout and stderr piped to this test.
fn slow_run(id: u64, out: &Path, root: Option<&Path>) -> Child {
    slow_run_command(id, out, root).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap()
}

/// [`slow_run_command`] started silent in its own process group; returns once `cycles` cycles
/// of the run are recorded, then SIGKILLs the whole tree (supervisor, plant, estimator,
/// recorder) and waits until none of it is left.
fn kill_the_tree_after(id: u64, out: &Path, root: Option<&Path>, cycles: usize) {
    let mut c = slow_run_command(id, out, root);
    c.stdout(Stdio::null()).stderr(Stdio::null()).process_group(0);
    let mut child = c.spawn().unwrap();
    wait_for(&format!("{cycles} recorded cycles"), Duration::from_secs(240), || convergence_rows(out) >= 4 * cycles);
    signal_group(child.id(), libc::SIGKILL);
    child.wait().unwrap();
    let needle = out.to_string_lossy().into_owned();
    wait_for("the children to die", Duration::from_secs(30), || survivors(&needle).is_empty());
}

fn interrupted_run_keeps_its_cycles(sig: i32, code: i32) {
    let dir = tempfile::tempdir().unwrap();
    let id = run_id(RUN_ID_TAG);
    let c = slow_run(id, dir.path(), None);
    // two finished cycles of 4 channels on disk
    wait_for("two recorded cycles", Duration::from_secs(240), || convergence_rows(dir.path()) >= 8);
    signal(c.id(), sig);
    let o = c.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(code), "stderr: {}", stderr(&o));
    let j = json(&o);
    assert_eq!(j["status"], "interrupted");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["status"], "interrupted");
    let cycles = s["iterations"].as_u64().unwrap() as usize;
    assert!(cycles >= 2, "{cycles} cycles");
    // every finished cycle's record is in convergence.csv (the interrupted one is not finished)
    assert_eq!(s["history"].as_array().unwrap().len(), cycles);
    assert!(convergence_rows(dir.path()) >= 4 * cycles, "convergence.csv lacks finished cycles");
    assert!(dir.path().join("drive.drv").is_file(), "no best drive");
    assert!(dir.path().join("histograms/drive_latency.hgrm").is_file(), "no histograms");
    let r = Command::new(rigloop()).arg("report").arg(dir.path()).output().unwrap();
    assert!(r.status.success(), "report fails on the interrupted run: {}", stderr(&r));
    assert_eq!(shm_of(id), Vec::<String>::new(), "shared memory left");
}

#[test]
fn sigint_ends_a_run_with_130_and_its_finished_cycles() {
    interrupted_run_keeps_its_cycles(SIGINT, 130);
}

#[test]
fn sigterm_ends_a_run_with_143_and_its_finished_cycles() {
    interrupted_run_keeps_its_cycles(SIGTERM, 143);
}

#[test]
fn sigint_ends_solo_with_130_and_a_readable_run_directory() {
    let dir = tempfile::tempdir().unwrap();
    // Up to 100000 cycles of 65536 samples (minutes): stopped while it runs however fast the
    // machine. With the scenario's own 500 cycles the faster kernels once finished before the
    // signal came (exit 1, not 130).
    let c = Command::new(rigloop())
        .args(["solo", "--scenario", "thesis-2dof-nl-snr12-smallgain", "--json", "--quiet", "--out"])
        .arg(dir.path())
        .args(["--set", "samples=65536", "--set", "iteration.max_iterations=100000"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    signal(c.id(), SIGINT);
    let o = c.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(130), "stderr: {}", stderr(&o));
    let j = json(&o);
    assert_eq!(j["status"], "interrupted");
    assert!(j["iterations"].as_u64().unwrap() < 100000);
    assert!(dir.path().join("summary.json").is_file());
    let r = Command::new(rigloop()).arg("report").arg(dir.path()).output().unwrap();
    assert!(r.status.success(), "report fails on the interrupted solo: {}", stderr(&r));
}

/// A pipe whose reading end is already closed: whatever writes to the other end gets EPIPE
/// (and SIGPIPE) at its first write, however early.
fn pipe_without_reader() -> std::os::fd::OwnedFd {
    use std::os::fd::FromRawFd;
    let mut fds = [0; 2];
    // SAFETY: pipe2 writes two new descriptors into the array it is given.
    assert_eq!(unsafe { libc::pipe2(fds.as_mut_ptr(), libc::O_CLOEXEC) }, 0, "pipe2");
    // SAFETY: both descriptors were just created and are owned here alone.
    let (read, write) =
        unsafe { (std::os::fd::OwnedFd::from_raw_fd(fds[0]), std::os::fd::OwnedFd::from_raw_fd(fds[1])) };
    drop(read); // the reader went away (`| head -c 0`)
    write
}

#[test]
fn a_closed_stdout_ends_quietly() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("solo");
    let solo = ["solo", "--scenario", "thesis-2dof-lin", "--json", "--quiet", "--out", out.to_str().unwrap()];
    for cmd in [&["scenarios"][..], &solo[..]] {
        let o =
            Command::new(rigloop()).args(cmd).stdout(pipe_without_reader()).stderr(Stdio::piped()).output().unwrap();
        let err = stderr(&o);
        // Ended by SIGPIPE's default action, as `cat` or `seq` are: no exit code (not 0, not
        // the 101 of a panic, not an error exit), and nothing on stderr (no panic message, no
        // backtrace, no "Broken pipe" sentence).
        assert_eq!(o.status.signal(), Some(libc::SIGPIPE), "{cmd:?}: want death by SIGPIPE, got {:?}: {err}", o.status);
        assert_eq!(err, "", "{cmd:?}: a closed stdout is not quiet");
    }
    // Results are printed last: the run directory was complete when the write failed.
    assert!(
        out.join("summary.json").is_file() && out.join("drive.drv").is_file(),
        "the solo's run directory is incomplete"
    );
}

#[test]
fn bands_beyond_nyquist_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    for (key, value) in [
        ("identification.band", "[0.0, 80.0]"),
        ("target.force", "[{kind=\"random\", amplitude=5000.0, band=[0.0, 80.0]}]"),
        ("identification.band", "[10.001, 10.002]"),
    ] {
        let o = Command::new(rigloop())
            .args(["solo", "--scenario", "thesis-2dof-lin", "--quiet", "--out"])
            .arg(dir.path())
            .args(["--set", &format!("{key}={value}")])
            .output()
            .unwrap();
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{key}={value}: {err}");
        assert!(err.contains(".band"), "{key}={value}: the message does not name the key: {err}");
        assert_eq!(err.trim().lines().count(), 1, "one sentence: {err}");
    }
}

fn write_fake_run(base: &Path, id: u64, uid: u32) -> Vec<PathBuf> {
    std::fs::create_dir_all(base.join(format!("rl{id:016x}"))).unwrap();
    let owner = base.join(format!("rl{id:016x}.owner"));
    std::fs::write(&owner, format!("uid = {uid}\npid = 999999\nrun_dir = /nowhere\n")).unwrap();
    let shm = PathBuf::from(format!("/dev/shm/rl{id:016x}_fake.data"));
    std::fs::write(&shm, b"x").unwrap();
    vec![owner, shm, base.join(format!("rl{id:016x}"))]
}

#[test]
fn clean_removes_only_dead_runs_of_this_user() {
    let base = tempfile::tempdir().unwrap();
    let out = tempfile::tempdir().unwrap();
    // SAFETY: getuid has no preconditions.
    let me = unsafe { libc::getuid() };
    let (live, dead, other) = (run_id(RUN_ID_TAG), run_id(RUN_ID_TAG), run_id(RUN_ID_TAG));
    let c = slow_run(live, out.path(), Some(base.path()));
    wait_for("the live run's owner file", Duration::from_secs(60), || {
        base.path().join(format!("rl{live:016x}.owner")).is_file() && !shm_of(live).is_empty()
    });
    let dead_files = write_fake_run(base.path(), dead, me);
    let other_files = write_fake_run(base.path(), other, me.wrapping_add(1));
    let clean = |dry: bool| {
        let mut c = Command::new(rigloop());
        c.arg("clean").env("RIGLOOP_IPC_ROOT", base.path());
        if dry {
            c.arg("--dry-run");
        }
        let o = c.output().unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    let text = clean(true);
    assert!(text.contains(&format!("would remove run rl{dead:016x}")), "{text}");
    assert!(dead_files.iter().all(|f| f.exists()), "a dry run removed files");
    let text = clean(false);
    assert!(text.contains(&format!("removed run rl{dead:016x}")), "{text}");
    assert!(!text.contains(&format!("removed run rl{live:016x}")), "{text}");
    assert!(!text.contains(&format!("removed run rl{other:016x}")), "{text}");
    assert!(dead_files.iter().all(|f| !f.exists()), "the dead run was not removed");
    assert!(other_files.iter().all(|f| f.exists()), "another user's run was touched");
    assert!(!shm_of(live).is_empty(), "the live run's shared memory was removed");
    // the live run still finishes on its own
    let o = c.wait_with_output().unwrap();
    assert_finished(&o, "the live run");
    for f in &other_files {
        let _ = std::fs::remove_file(f);
        let _ = std::fs::remove_dir_all(f);
    }
}

#[test]
fn clean_removes_a_run_whose_whole_tree_was_killed() {
    let base = tempfile::tempdir().unwrap();
    let out = tempfile::tempdir().unwrap();
    let id = run_id(RUN_ID_TAG);
    kill_the_tree_after(id, out.path(), Some(base.path()), 1);
    assert!(!shm_of(id).is_empty(), "the killed run should have left shared memory to clean");
    let o = Command::new(rigloop()).arg("clean").env("RIGLOOP_IPC_ROOT", base.path()).output().unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains(&format!("removed run rl{id:016x}")), "{text} {}", stderr(&o));
    assert_eq!(shm_of(id), Vec::<String>::new(), "shared memory of the dead run left");
    assert!(!base.path().join(format!("rl{id:016x}")).exists());
    assert!(!base.path().join(format!("rl{id:016x}.owner")).exists());
}

#[test]
fn resume_finishes_a_campaign_whose_whole_tree_was_killed() {
    let out = tempfile::tempdir().unwrap();
    let solo_dir = tempfile::tempdir().unwrap();
    let solo = Command::new(rigloop())
        .args(["solo", "--scenario", "thesis-4dof-nl", "--json", "--quiet", "--out"])
        .arg(solo_dir.path())
        .output()
        .unwrap();
    let solo = json(&solo);
    let id = run_id(RUN_ID_TAG);
    kill_the_tree_after(id, out.path(), None, 2);
    assert!(out.path().join("pipeline/estimator.ckpt").is_file(), "no checkpoint after two cycles");
    let resumed_id = run_id(RUN_ID_TAG);
    let o = Command::new(rigloop())
        .args(["run", "--json", "--quiet", "--run-id", &format!("{resumed_id:016x}"), "--resume"])
        .arg(out.path())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let j = json(&o);
    assert_eq!(j["status"], "converged");
    assert_eq!(j["drive_digest"], solo["drive_digest"], "the resumed campaign's drive differs");
    assert_eq!(j["history"], solo["history"]);
    let n = j["iterations"].as_u64().unwrap() as usize;
    assert_eq!(convergence_rows(out.path()), 4 * n, "convergence.csv lacks cycles of the first part");
    assert_eq!(shm_of(id), Vec::<String>::new(), "/dev/shm holds files of the dead run");
    assert_eq!(shm_of(resumed_id), Vec::<String>::new(), "/dev/shm holds files of the resumed run");
    // a finished campaign is not resumed twice
    let again = Command::new(rigloop()).args(["run", "--quiet", "--resume"]).arg(out.path()).output().unwrap();
    assert_eq!(again.status.code(), Some(2), "{}", stderr(&again));
}
