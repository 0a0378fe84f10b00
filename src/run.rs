//! `rigloop run`: the campaign as three supervised processes over iceoryx2.
//!
//! The supervisor loads the scenario exactly as `solo` does, writes the resolved scenario (and a
//! measured target) into the run directory, cleans stale runs, starts `rigloop-recorder`,
//! `rigloop-plant` and `rigloop-estimator` from the directory of its own executable, and then
//! blocks in `waitpid` (never spins). SIGINT/SIGTERM are forwarded to the children; when a child
//! fails or dies the others are killed and the run fails (exit 3, or 2 for bad input). Whatever
//! happens, the run's shared memory and iceoryx2 root path are removed at the end. On success it
//! merges the estimator's results and the recorder's timing into `summary.json`.

use crate::error::CliError;
use crate::load::{load, ScenarioArgs};
use crate::rundir;
use crate::summary::{Summary, TimingStats};
use rigloop_shared::ipc::{cleanup, cleanup_stale_runs, RunIpc, WaitMode};
use rigloop_shared::pipeline::{pipeline_dir, target_file, write_f64_file, Mode, ProcessArgs};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicI32, Ordering};
use std::time::Instant;

/// Pipeline options of `rigloop run`.
#[derive(Debug, Clone, clap::Args)]
pub struct PipelineArgs {
    /// free: lock-step, one block in flight; paced: blocks on an absolute real-time schedule.
    #[arg(long, default_value = "free", value_parser = ["free", "paced"])]
    pub mode: String,
    /// Paced mode: multiple of real time (block period = block * dt / pace).
    #[arg(long, default_value_t = 1.0)]
    pub pace: f64,
    /// spin: busy polling (plant and estimator only); event: iceoryx2 events and WaitSet.
    #[arg(long, default_value = "spin", value_parser = ["spin", "event"])]
    pub wait: String,
}

/// The pipeline binaries, in start order (the recorder first: the others wait for it).
pub const PROCESSES: [&str; 3] = ["rigloop-recorder", "rigloop-plant", "rigloop-estimator"];

/// Environment variable (test and diagnostic hook): when set to 16 hex digits, `rigloop run` uses
/// that run id instead of a fresh one, so a caller knows the run's `/dev/shm` prefix.
pub const RUN_ID_ENV: &str = "RIGLOOP_RUN_ID";

static SIGNAL: AtomicI32 = AtomicI32::new(0);

extern "C" fn on_signal(sig: libc::c_int) {
    SIGNAL.store(sig, Ordering::SeqCst);
}

/// Installs SIGINT/SIGTERM handlers that note the signal, for one that arrives before the
/// supervisor blocks them (see `supervise`).
fn install_signal_handlers() {
    for sig in [libc::SIGINT, libc::SIGTERM] {
        // SAFETY: a zeroed sigaction is valid; the handler only stores to an atomic, which is
        // async-signal-safe.
        unsafe {
            let mut sa: libc::sigaction = std::mem::zeroed();
            sa.sa_sigaction = on_signal as *const () as libc::sighandler_t;
            libc::sigemptyset(&mut sa.sa_mask);
            sa.sa_flags = 0;
            libc::sigaction(sig, &sa, std::ptr::null_mut());
        }
    }
}

/// The directory holding the pipeline binaries: that of the running executable.
pub fn binary_dir() -> Result<PathBuf, CliError> {
    let exe =
        std::env::current_exe().map_err(|e| CliError::runtime(format!("cannot locate the rigloop executable: {e}")))?;
    Ok(exe.parent().map(Path::to_path_buf).unwrap_or_default())
}

struct Child {
    name: &'static str,
    pid: libc::pid_t,
    status: Option<libc::c_int>,
}

fn describe(status: libc::c_int) -> String {
    if libc::WIFSIGNALED(status) {
        format!("was killed by signal {}", libc::WTERMSIG(status))
    } else {
        format!("exited with code {}", libc::WEXITSTATUS(status))
    }
}

fn ok(status: libc::c_int) -> bool {
    libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0
}

fn kill_all(children: &[Child], sig: libc::c_int) {
    for c in children.iter().filter(|c| c.status.is_none()) {
        // SAFETY: kill has no memory-safety preconditions; the pid is our unreaped child.
        unsafe {
            libc::kill(c.pid, sig);
        }
    }
}

/// Blocks until every child exited; forwards signals; kills the rest after a failure. Returns
/// the first failing child (index) and the signal that interrupted the run, if any.
///
/// SIGINT, SIGTERM and SIGCHLD are blocked and taken with `sigtimedwait`, so a signal that
/// arrives at any moment is seen (a plain blocking `waitpid` could miss one that lands just
/// before it is entered); the timeout only bounds how long a missed SIGCHLD could go unnoticed.
fn supervise(children: &mut [Child]) -> (Option<usize>, Option<i32>) {
    let mut failed = None;
    let mut interrupted = None;
    // SAFETY: plain signal-set manipulation on a zeroed sigset_t owned here.
    let set = unsafe {
        let mut set: libc::sigset_t = std::mem::zeroed();
        libc::sigemptyset(&mut set);
        for sig in [libc::SIGINT, libc::SIGTERM, libc::SIGCHLD] {
            libc::sigaddset(&mut set, sig);
        }
        libc::pthread_sigmask(libc::SIG_BLOCK, &set, std::ptr::null_mut());
        set
    };
    let forward = |children: &[Child], sig: i32, interrupted: &mut Option<i32>| {
        interrupted.get_or_insert(sig);
        kill_all(children, sig);
    };
    while children.iter().any(|c| c.status.is_none()) {
        // A signal caught by the handler before the mask took effect.
        let early = SIGNAL.swap(0, Ordering::SeqCst);
        if early != 0 {
            forward(children, early, &mut interrupted);
        }
        // Reap whatever has exited.
        loop {
            let mut status: libc::c_int = 0;
            // SAFETY: status is a valid out pointer; -1 with WNOHANG polls any child.
            let pid = unsafe { libc::waitpid(-1, &mut status, libc::WNOHANG) };
            if pid == 0 {
                break;
            }
            if pid < 0 {
                // ECHILD: nothing left to wait for.
                for c in children.iter_mut().filter(|c| c.status.is_none()) {
                    c.status = Some(0);
                }
                break;
            }
            if let Some(i) = children.iter().position(|c| c.pid == pid) {
                children[i].status = Some(status);
                if !ok(status) && failed.is_none() && interrupted.is_none() {
                    failed = Some(i);
                    kill_all(children, libc::SIGKILL);
                }
            }
        }
        if children.iter().all(|c| c.status.is_some()) {
            break;
        }
        let timeout = libc::timespec { tv_sec: 0, tv_nsec: 200_000_000 };
        // SAFETY: set and timeout are valid; a null info pointer is allowed.
        let sig = unsafe { libc::sigtimedwait(&set, std::ptr::null_mut(), &timeout) };
        if sig == libc::SIGINT || sig == libc::SIGTERM {
            forward(children, sig, &mut interrupted);
        }
    }
    // SAFETY: restores the mask set above.
    unsafe {
        libc::pthread_sigmask(libc::SIG_UNBLOCK, &set, std::ptr::null_mut());
    }
    (failed, interrupted)
}

fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, CliError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| CliError::runtime(format!("{}: cannot read: {e}", path.display())))?;
    serde_json::from_str(&text)
        .map_err(|e| CliError::runtime(format!("{}: not the expected JSON: {e}", path.display())))
}

#[derive(serde::Deserialize)]
struct TimingReport {
    timing: BTreeMap<String, TimingStats>,
    deadline_misses: Option<u64>,
}

/// Runs the campaign as three processes and returns the merged summary (also in `summary.json`).
pub fn run(scenario: &ScenarioArgs, pipeline: &PipelineArgs) -> Result<Summary, CliError> {
    let t0 = Instant::now();
    if !(pipeline.pace.is_finite() && pipeline.pace > 0.0) {
        return Err(CliError::input(format!("--pace {} is not a positive number", pipeline.pace)));
    }
    let mode = if pipeline.mode == "paced" { Mode::Paced } else { Mode::Free };
    let wait = if pipeline.wait == "event" { WaitMode::Event } else { WaitMode::Spin };
    let bin_dir = binary_dir()?;
    let bins: Vec<PathBuf> = PROCESSES.iter().map(|n| bin_dir.join(n)).collect();
    if let Some(missing) = bins.iter().find(|b| !b.is_file()) {
        return Err(CliError::runtime(format!(
            "{} is missing: build the pipeline binaries with `cargo build --release --workspace --bins`",
            missing.display()
        )));
    }
    let loaded = load(scenario)?;
    let dir: PathBuf = scenario.out.clone().unwrap_or_else(|| rundir::default_run_dir(&loaded.scenario.name));
    rundir::create(&dir)?;
    let pdir = pipeline_dir(&dir);
    let _ = std::fs::remove_dir_all(&pdir);
    std::fs::create_dir_all(&pdir).map_err(|e| CliError::runtime(format!("{}: cannot create: {e}", pdir.display())))?;
    rigloop_estimator::rundir::write_file(&dir.join("scenario.toml"), &loaded.scenario.to_toml())
        .map_err(CliError::runtime)?;
    if let Some(m) = &loaded.measured {
        let tf = target_file(&dir);
        write_f64_file(&tf, m).map_err(|e| CliError::runtime(format!("{}: cannot write: {e}", tf.display())))?;
    }
    if let Err(e) = cleanup_stale_runs() {
        eprintln!("warning: stale runs not cleaned: {e}");
    }
    let run_id = match std::env::var(RUN_ID_ENV) {
        Ok(v) if !v.is_empty() => u64::from_str_radix(v.trim(), 16)
            .map_err(|_| CliError::input(format!("{RUN_ID_ENV}={v} is not a hexadecimal run id")))?,
        _ => RunIpc::fresh_run_id(),
    };
    let args =
        ProcessArgs { run_id, run_dir: dir.clone(), mode, pace: pipeline.pace, wait, quiet: scenario.quiet }.to_args();
    install_signal_handlers();
    let mut children = Vec::new();
    let mut spawn_error = None;
    for (name, bin) in PROCESSES.iter().zip(&bins) {
        match std::process::Command::new(bin)
            .args(&args)
            .stdin(std::process::Stdio::null())
            .stdout(std::process::Stdio::null())
            .spawn()
        {
            Ok(c) => children.push(Child { name, pid: c.id() as libc::pid_t, status: None }),
            Err(e) => {
                spawn_error = Some(CliError::runtime(format!("cannot start {}: {e}", bin.display())));
                kill_all(&children, libc::SIGKILL);
                break;
            }
        }
    }
    let (failed, interrupted) = supervise(&mut children);
    let cleaned = cleanup(run_id);
    if let Some(e) = spawn_error {
        return Err(e);
    }
    if let Some(sig) = interrupted {
        let name = if sig == libc::SIGINT { "SIGINT" } else { "SIGTERM" };
        return Err(CliError::runtime(format!(
            "rigloop run was interrupted by {name}; its processes were stopped and its shared memory removed"
        )));
    }
    if let Some(i) = failed {
        let c = &children[i];
        let status = c.status.unwrap_or(0);
        let detail = std::fs::read_to_string(pdir.join(format!("{}.error", c.name.trim_start_matches("rigloop-"))))
            .ok()
            .map(|s| s.trim().to_string())
            .filter(|s| !s.is_empty());
        let code = if libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 2 { 2 } else { 3 };
        let message = match detail {
            Some(d) => format!("the {} process failed: {d}", c.name),
            None => format!("the {} process {}; the run was stopped", c.name, describe(status)),
        };
        return Err(CliError { code, message });
    }
    if let Err(e) = cleaned {
        eprintln!("warning: shared memory of run {run_id:016x} not fully removed: {e}");
    }
    let mut summary: Summary = read_json(&pdir.join("estimator.json"))?;
    let timing: TimingReport = read_json(&pdir.join("timing.json"))?;
    summary.timing = Some(timing.timing);
    summary.deadline_misses = timing.deadline_misses;
    summary.processes = 3;
    summary.run_dir = dir.display().to_string();
    summary.wall_s = t0.elapsed().as_secs_f64();
    rundir::write_summary(&dir, &summary)?;
    let _ = std::fs::remove_dir_all(&pdir);
    crate::report::render_or_warn(&dir);
    Ok(summary)
}
