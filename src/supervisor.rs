//! `rigloop run`: the campaign as three supervised processes over iceoryx2.
//!
//! The supervisor loads the scenario exactly as `solo` does, writes the resolved scenario (and a
//! measured target) into the run directory, cleans stale runs, starts `rigloop-recorder`,
//! `rigloop-plant` and `rigloop-estimator` from the directory of its own executable, and then
//! blocks in `waitpid` (never spins). SIGINT/SIGTERM are forwarded to the children. When a child
//! dies, fails or stalls (its heartbeat stops, [`stall_deadline`]), the others are killed, the
//! run's shared memory removed and all three started again from the estimator's checkpoint, up to
//! [`MAX_RESTARTS`] times per process; then, or for bad input, the run fails (exit 3, or 2).
//! Whatever happens, the run's shared memory and iceoryx2 root path are removed at the end. On success it
//! merges the estimator's results and the recorder's timing into `summary.json`.

use crate::error::CliError;
use crate::load::{load, ScenarioArgs};
use crate::prepare::prepare;
use rigloop_launch::{FaultAction, FaultSpec, Mode, ProcessArgs, Role, WaitMode};
use rigloop_rundir::{FaultRecord, Summary};
use rigloop_runtime::heartbeat::{BeatWatch, Heartbeat};
use rigloop_runtime::{cleanup, cleanup_stale_runs, RunIpc};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicI32, Ordering};
use std::time::{Duration, Instant};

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
    /// Real-time hardening: plant and estimator lock their memory, pre-fault and ask for
    /// SCHED_FIFO (a warning and normal scheduling when not permitted); also `[realtime]`.
    #[arg(long)]
    pub rt: bool,
    /// SCHED_FIFO priority with --rt (1-99; default the scenario's realtime.priority, 80).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(i32).range(1..=99))]
    pub rt_priority: Option<i32>,
    /// Diagnostics: use this run id (16 hex digits) instead of a fresh one, so the run's
    /// shared-memory prefix is known in advance.
    #[arg(long, hide = true, value_name = "HEX")]
    pub run_id: Option<String>,
    /// Continue the campaign in RUN_DIR whose supervisor died, from the estimator's last
    /// checkpoint (the scenario options are then taken from RUN_DIR and ignored here).
    #[arg(long, value_name = "RUN_DIR")]
    pub resume: Option<PathBuf>,
    /// Fault injection: kill-<process>@cycle=N[,block=M] (SIGKILL) or stall-<process>@...
    /// (SIGSTOP), process plant, estimator or recorder; cycle=0 is identification, block=M the
    /// M-th drive block of that cycle (default its first). Repeatable; each fires once. A dead
    /// process is noticed at once, a stalled one when its heartbeat stops for 5 s (paced mode:
    /// max(5 s, 10 block periods of block * dt / pace)); the processes are then restarted from
    /// the estimator's checkpoint (at most 3 restarts per process), also after faults that were
    /// not injected.
    #[arg(long, value_name = "SPEC", value_parser = parse_fault)]
    pub inject: Vec<FaultSpec>,
    /// Fault injection for tests: the plant skips this response sequence number, which the
    /// estimator must report as lost blocks.
    #[arg(long, hide = true, value_name = "N")]
    pub test_skip_sequence: Option<u64>,
    /// Run the plant on the rig host listening at LOCATOR (`tcp/ADDR:PORT` or `tls/ADDR:PORT`,
    /// see `rigloop rig-host`); the estimator and recorder stay here. A lost connection or dead
    /// rig host is reported within 5 s (exit 3).
    #[arg(long, value_name = "LOCATOR")]
    pub rig: Option<String>,
    /// With --rig: credentials for the rig host (TOML: user, password, optional TLS paths;
    /// docs/remote.md).
    #[arg(long, value_name = "FILE")]
    pub auth: Option<PathBuf>,
}

fn parse_fault(s: &str) -> Result<FaultSpec, String> {
    s.parse::<FaultSpec>().map_err(|e| e.to_string())
}

/// The pipeline binaries, in start order (the recorder first: the others wait for it).
pub const PROCESSES: [&str; 3] = ["rigloop-recorder", "rigloop-plant", "rigloop-estimator"];

/// How long the processes may take to wind down after SIGINT/SIGTERM before they are killed.
const STOP_GRACE: Duration = Duration::from_secs(20);

/// Restarts allowed per process after faults; one more fault of that process ends the run.
pub const MAX_RESTARTS: u32 = 3;

pub use rigloop_runtime::heartbeat::{stall_deadline, STALL_FLOOR, STALL_PERIODS};

static SIGNAL: AtomicI32 = AtomicI32::new(0);

extern "C" fn on_signal(sig: libc::c_int) {
    SIGNAL.store(sig, Ordering::SeqCst);
}

/// Installs SIGINT/SIGTERM handlers that note the signal, for one that arrives before the
/// supervisor blocks them (see `supervise`).
fn install_signal_handlers() {
    rigloop_runtime::stop::on_stop_signals(on_signal);
}

/// The directory holding the pipeline binaries: that of the running executable.
pub fn binary_dir() -> Result<PathBuf, CliError> {
    rigloop_launch::binary_dir().map_err(|e| CliError::runtime(format!("cannot locate the rigloop executable: {e}")))
}

struct Child {
    name: &'static str,
    role: Role,
    pid: libc::pid_t,
    status: Option<libc::c_int>,
}

/// A process fault the supervisor saw: which child, and how it was noticed.
#[derive(Debug, Clone, Copy)]
struct Failure {
    index: usize,
    stalled: bool,
    /// For a stall: how long its heartbeat had not moved.
    silent: Duration,
    /// `CLOCK_MONOTONIC` when it was noticed.
    noticed_ns: u64,
}

/// Watches the heartbeats of the children for a stall.
struct StallWatch<'a> {
    heartbeat: &'a Heartbeat,
    deadline: Duration,
    last: [BeatWatch; 3],
    /// A role not watched (a remote plant's bridge).
    unwatched: Option<Role>,
}

impl StallWatch<'_> {
    /// The first child (index) whose heartbeat has not moved for the deadline (before its first
    /// beat: the start-up handshake's time on top), with how long it has been silent.
    fn stalled(&mut self, children: &[Child]) -> Option<(usize, Duration)> {
        let now = Instant::now();
        for (i, c) in children.iter().enumerate() {
            if Some(c.role) == self.unwatched {
                continue;
            }
            let silent = self.last[c.role.index()].stalled(self.heartbeat.beats(c.role), self.deadline, now);
            if let Some(silent) = silent.filter(|_| c.status.is_none()) {
                return Some((i, silent));
            }
        }
        None
    }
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
fn supervise(children: &mut [Child], watch: &mut StallWatch<'_>) -> (Option<Failure>, Option<i32>) {
    let mut failed: Option<Failure> = None;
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
    // A first SIGINT/SIGTERM asks the estimator to stop politely (it ends the streams, so the
    // plant and the recorder finish and everything done is written); a second one, or a stop
    // that takes longer than STOP_GRACE, kills every child.
    let mut stop_deadline: Option<Instant> = None;
    let forward = |children: &[Child], sig: i32, interrupted: &mut Option<i32>, stop_deadline: &mut Option<Instant>| {
        if interrupted.is_some() {
            kill_all(children, libc::SIGKILL);
            return;
        }
        *interrupted = Some(sig);
        rigloop_runtime::stop::request(sig);
        *stop_deadline = Some(Instant::now() + STOP_GRACE);
        for c in children.iter().filter(|c| c.status.is_none() && c.name == "rigloop-estimator") {
            // SAFETY: kill has no memory-safety preconditions; the pid is our unreaped child.
            unsafe {
                libc::kill(c.pid, libc::SIGTERM);
            }
        }
        if children.iter().all(|c| c.name != "rigloop-estimator" || c.status.is_some()) {
            kill_all(children, libc::SIGKILL);
        }
    };
    while children.iter().any(|c| c.status.is_none()) {
        // A signal caught by the handler before the mask took effect.
        let early = SIGNAL.swap(0, Ordering::SeqCst);
        if early != 0 {
            forward(children, early, &mut interrupted, &mut stop_deadline);
        }
        // Reap whatever has exited. Of the children that failed in one pass, one killed by a
        // signal is the cause (the others noticed a dead peer and gave up), so the others are
        // killed only after the pass.
        let mut failed_now: Option<usize> = None;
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
                    let better = match failed_now {
                        None => true,
                        Some(j) => {
                            libc::WIFSIGNALED(status) && !children[j].status.is_some_and(|s| libc::WIFSIGNALED(s))
                        }
                    };
                    if better {
                        failed_now = Some(i);
                    }
                }
            }
        }
        if let Some(index) = failed_now {
            failed = Some(Failure {
                index,
                stalled: false,
                silent: Duration::ZERO,
                noticed_ns: rigloop_runtime::monotonic_ns(),
            });
            kill_all(children, libc::SIGKILL);
        }
        if failed.is_none() && interrupted.is_none() {
            if let Some((index, silent)) = watch.stalled(children) {
                let noticed_ns = rigloop_runtime::monotonic_ns();
                failed = Some(Failure { index, stalled: true, silent, noticed_ns });
                kill_all(children, libc::SIGKILL);
            }
        }
        if children.iter().all(|c| c.status.is_some()) {
            break;
        }
        let timeout = libc::timespec { tv_sec: 0, tv_nsec: 200_000_000 };
        // SAFETY: set and timeout are valid; a null info pointer is allowed.
        let sig = unsafe { libc::sigtimedwait(&set, std::ptr::null_mut(), &timeout) };
        if sig == libc::SIGINT || sig == libc::SIGTERM {
            forward(children, sig, &mut interrupted, &mut stop_deadline);
        }
        if stop_deadline.is_some_and(|d| Instant::now() > d) {
            kill_all(children, libc::SIGKILL);
        }
    }
    // SAFETY: restores the mask set above.
    unsafe {
        libc::pthread_sigmask(libc::SIG_UNBLOCK, &set, std::ptr::null_mut());
    }
    (failed, interrupted)
}

/// One generation of the three processes: starts them, supervises them until every one has
/// exited (or a fault or signal had them killed) and returns them with what happened.
fn generation(
    bins: &[PathBuf],
    args: &[String],
    plant_side: &crate::remote::PlantSide,
    heartbeat: &Heartbeat,
    deadline: Duration,
) -> (Vec<Child>, Option<CliError>, Option<Failure>, Option<i32>) {
    let mut children = Vec::new();
    let mut spawn_error = None;
    let processes = plant_side.processes(PROCESSES);
    for ((name, role), bin) in processes.iter().zip([Role::Recorder, Role::Plant, Role::Estimator]).zip(bins) {
        match std::process::Command::new(bin)
            .args(plant_side.args_for(name))
            .args(args)
            .stdin(std::process::Stdio::null())
            .stdout(std::process::Stdio::null())
            .spawn()
        {
            Ok(c) => children.push(Child { name, role, pid: c.id() as libc::pid_t, status: None }),
            Err(e) => {
                spawn_error = Some(CliError::runtime(format!("cannot start {}: {e}", bin.display())));
                kill_all(&children, libc::SIGKILL);
                break;
            }
        }
    }
    let now = Instant::now();
    // A remote plant's bridge keeps no heartbeat: its link has its own deadline (docs/remote.md).
    let unwatched = (*plant_side != crate::remote::PlantSide::Local).then_some(Role::Plant);
    let mut watch = StallWatch { heartbeat, deadline, last: [BeatWatch::new(now); 3], unwatched };
    let (failed, interrupted) = supervise(&mut children, &mut watch);
    (children, spawn_error, failed, interrupted)
}

/// The summary's record of fault `f` of child `c`: injected when a marker of a spec aimed at
/// that process was left by this generation (`markers`: the run directory and the generation's
/// start; the point then comes from the marker), else placed at the estimator's current cycle.
fn fault_record(
    c: &Child,
    f: &Failure,
    status: libc::c_int,
    heartbeat: &Heartbeat,
    markers: (&Path, u64),
    specs: &[FaultSpec],
    accounted: &mut [bool],
) -> FaultRecord {
    let (run_dir, since_ns) = markers;
    let kind = if f.stalled {
        "stalled"
    } else if libc::WIFSIGNALED(status) {
        "killed"
    } else {
        "exited"
    };
    let marker = rigloop_runtime::inject::fired(run_dir, specs.len())
        .into_iter()
        .find(|m| !accounted[m.index] && m.at_ns >= since_ns && specs[m.index].target == c.role);
    let mut record = FaultRecord {
        process: c.role.as_str().to_string(),
        kind: kind.to_string(),
        cycle: 0,
        block: None,
        injected: false,
        recovered: false,
        detected_after_ms: f.silent.as_secs_f64() * 1e3,
    };
    match marker {
        Some(m) => {
            accounted[m.index] = true;
            record.cycle = m.cycle;
            record.block = Some(m.block);
            record.injected = true;
            record.detected_after_ms = f.noticed_ns.saturating_sub(m.at_ns) as f64 / 1e6;
        }
        None => {
            // identification counts as cycle 0
            record.cycle = match heartbeat.position(Role::Estimator) {
                Some((phase, cycle)) if phase == rigloop_rig::Phase::Iteration as u32 => cycle,
                _ => 0,
            };
        }
    }
    record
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
    let plant_side = crate::remote::PlantSide::new(pipeline.rig.as_deref(), pipeline.auth.as_deref())?;
    if plant_side != crate::remote::PlantSide::Local && !pipeline.inject.is_empty() {
        return Err(CliError::input(
            "--inject cannot be combined with --rig: faults are injected into local processes only",
        ));
    }
    let processes = plant_side.processes(PROCESSES);
    let bins: Vec<PathBuf> = processes.iter().map(|n| bin_dir.join(n)).collect();
    if let Some(missing) = bins.iter().find(|b| !b.is_file()) {
        return Err(CliError::runtime(format!(
            "{} is missing: build the pipeline binaries with `cargo build --release --workspace --bins`",
            missing.display()
        )));
    }
    let (dir, target_channels, mut warnings, rt_spec, (block, dt)) = match &pipeline.resume {
        Some(run_dir) => {
            let dir = crate::resume::check(run_dir)?;
            let path = dir.scenario_toml();
            let text = std::fs::read_to_string(&path)
                .map_err(|e| CliError::input(format!("{}: cannot read: {e}", path.display())))?;
            let resumed = rigloop_scenario::Scenario::from_toml_str(&text, &path.display().to_string(), &[])
                .map_err(|e| CliError::input(e.to_string()))?;
            let shape = (resumed.block, resumed.dt());
            (dir, None, Vec::new(), resumed.realtime, shape)
        }
        None => {
            let prepared = prepare(load(scenario)?)?;
            let name = prepared.setup.scenario.name.clone();
            let dir = crate::outdir::choose(scenario.out.as_deref(), scenario.force, &name)?;
            dir.create().map_err(CliError::runtime)?;
            let pdir = dir.pipeline_dir();
            let _ = std::fs::remove_dir_all(&pdir);
            std::fs::create_dir_all(&pdir)
                .map_err(|e| CliError::runtime(format!("{}: cannot create: {e}", pdir.display())))?;
            dir.write_scenario(&prepared.setup.scenario).map_err(CliError::runtime)?;
            dir.write_handover(&prepared.handover()).map_err(CliError::runtime)?;
            let rt = prepared.setup.scenario.realtime.clone();
            let shape = (prepared.setup.scenario.block, prepared.setup.scenario.dt());
            (dir, prepared.target_channels.clone(), prepared.warnings.clone(), rt, shape)
        }
    };
    let rt_priority = (pipeline.rt || rt_spec.enabled).then(|| pipeline.rt_priority.unwrap_or(rt_spec.priority));
    if mode == Mode::Free && pipeline.pace != 1.0 {
        let w = format!("--pace {} is ignored: it applies only with --mode paced", pipeline.pace);
        eprintln!("warning: {w}");
        warnings.push(w);
    }
    let pdir = dir.pipeline_dir();
    if let Err(e) = cleanup_stale_runs() {
        eprintln!("warning: stale runs not cleaned: {e}");
    }
    let run_id = match &pipeline.run_id {
        Some(v) => u64::from_str_radix(v.trim(), 16)
            .map_err(|_| CliError::input(format!("--run-id {v} is not a hexadecimal run id")))?,
        None => RunIpc::fresh_run_id(),
    };
    // The run is ours while this process lives (`rigloop clean` and stale-run clean-up of
    // other runs leave it alone); the claim is dropped, and its file removed, on return.
    let _owner = rigloop_runtime::owner::RunOwner::claim(run_id, dir.path()).map_err(CliError::runtime)?;
    let args = ProcessArgs {
        run_id,
        run_dir: dir.path().to_path_buf(),
        mode,
        pace: pipeline.pace,
        wait,
        quiet: scenario.quiet,
        skip_sequence: pipeline.test_skip_sequence,
        rt_priority,
        inject: pipeline.inject.clone(),
    }
    .to_args();
    // Markers of faults fired by an earlier run on this directory (`--resume`) do not count.
    rigloop_runtime::inject::clear(dir.path(), pipeline.inject.len());
    let deadline = stall_deadline(block, dt, (mode == Mode::Paced).then_some(pipeline.pace));
    install_signal_handlers();
    let mut faults: Vec<FaultRecord> = Vec::new();
    let mut restarts = [0u32; 3];
    let mut accounted = vec![false; pipeline.inject.len()];
    let mut lost_timing = 0u64;
    let interrupted = loop {
        let heartbeat = Heartbeat::create(run_id).map_err(CliError::runtime)?;
        let started_ns = rigloop_runtime::monotonic_ns();
        let (children, spawn_error, failed, interrupted) = generation(&bins, &args, &plant_side, &heartbeat, deadline);
        let cleaned = cleanup(run_id);
        if let Some(e) = spawn_error {
            return Err(e);
        }
        if let Some(sig) = interrupted {
            // The estimator wound down and wrote what it finished: merge it like a finished run.
            let estimator_ok = children.iter().any(|c| c.name == "rigloop-estimator" && c.status.is_some_and(ok));
            if !(estimator_ok && dir.estimator_summary().is_file()) {
                let name = rigloop_runtime::stop::signal_name(sig);
                return Err(CliError {
                    code: rigloop_runtime::stop::exit_code(sig),
                    message: format!(
                        "rigloop run was interrupted by {name} before it could save its results; its processes were stopped and its shared memory removed"
                    ),
                });
            }
        }
        let Some(f) = failed.filter(|_| interrupted.is_none()) else {
            if let Err(e) = cleaned {
                eprintln!("warning: shared memory of run {run_id:016x} not fully removed: {e}");
            }
            break interrupted;
        };
        let c = &children[f.index];
        let status = c.status.unwrap_or(0);
        let detail = dir.read_process_error(c.role.as_str());
        let bad_input = !f.stalled && libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 2;
        let mut fault =
            fault_record(c, &f, status, &heartbeat, (dir.path(), started_ns), &pipeline.inject, &mut accounted);
        lost_timing += heartbeat.records(Role::Plant) + heartbeat.records(Role::Estimator);
        drop(heartbeat);
        let restarted = &mut restarts[c.role.index()];
        *restarted += 1;
        // A remote campaign is not restarted: its failures are mostly the link's, which a
        // restart would meet again; `--resume` goes on once the rig host is back.
        let remote = plant_side != crate::remote::PlantSide::Local;
        if bad_input || remote || *restarted > MAX_RESTARTS {
            let what = if f.stalled { "stopped answering".to_string() } else { describe(status) };
            let message = match (bad_input, detail) {
                (true, Some(d)) => format!("the {} process failed: {d}", c.name),
                (true, None) => format!("the {} process {what}; the run was stopped", c.name),
                (false, d) if remote => format!(
                    "the {} process {what} at cycle {}{}; the run was stopped (`rigloop run --resume {}` goes on from the last checkpoint)",
                    c.name,
                    fault.cycle,
                    d.map(|d| format!(" ({d})")).unwrap_or_default(),
                    dir.path().display()
                ),
                (false, d) => format!(
                    "the {} process {what} at cycle {} after {MAX_RESTARTS} restarts{}; the run was stopped (`rigloop run --resume {}` goes on from the last checkpoint)",
                    c.name,
                    fault.cycle,
                    d.map(|d| format!(" ({d})")).unwrap_or_default(),
                    dir.path().display()
                ),
            };
            return Err(CliError { code: if bad_input { 2 } else { 3 }, message });
        }
        fault.recovered = true;
        if !scenario.quiet {
            eprintln!(
                "rigloop: the {} process {} at cycle {}; restarting the processes from the last checkpoint",
                c.name,
                if f.stalled { "stopped answering".to_string() } else { describe(status) },
                fault.cycle
            );
        }
        faults.push(fault);
        // Faults injected in this generation that had not shown yet (a recorder stalled shortly
        // before the estimator was killed): the restart ended them too, so they count as seen
        // and recovered, at the moment the generation's failure was noticed.
        for m in rigloop_runtime::inject::fired(dir.path(), pipeline.inject.len()) {
            if accounted[m.index] || m.at_ns < started_ns {
                continue;
            }
            accounted[m.index] = true;
            let spec = &pipeline.inject[m.index];
            restarts[spec.target.index()] += 1;
            faults.push(FaultRecord {
                process: spec.target.as_str().to_string(),
                kind: match spec.action {
                    FaultAction::Kill => "killed",
                    FaultAction::Stall => "stalled",
                }
                .to_string(),
                cycle: m.cycle,
                block: Some(m.block),
                injected: true,
                recovered: true,
                detected_after_ms: f.noticed_ns.saturating_sub(m.at_ns) as f64 / 1e6,
            });
        }
        // What the stricken processes left for their supervisor is stale now.
        for role in Role::ALL {
            let _ = std::fs::remove_file(dir.process_error(role.as_str()));
        }
        let _ = std::fs::remove_file(dir.estimator_summary());
        let _ = std::fs::remove_file(dir.timing_json());
    };
    let fired = rigloop_runtime::inject::fired(dir.path(), pipeline.inject.len());
    for (i, spec) in pipeline.inject.iter().enumerate() {
        if !fired.iter().any(|f| f.index == i) {
            let w = format!("--inject {spec} never fired: the campaign did not reach that point");
            eprintln!("warning: {w}");
            warnings.push(w);
        }
    }
    let mut summary: Summary = rigloop_rundir::read_json(&dir.estimator_summary()).map_err(CliError::runtime)?;
    let timing = match dir.read_timing() {
        Ok(t) => t,
        // a recorder that had to be killed after an interrupt leaves no timing: report none
        Err(_) if interrupted.is_some() => {
            rigloop_rundir::TimingReport { timing: Default::default(), deadline_misses: None }
        }
        Err(e) => return Err(CliError::runtime(e)),
    };
    summary.timing = Some(timing.timing);
    summary.deadline_misses = timing.deadline_misses;
    if let Some(p) = rt_priority {
        let grant = |role| dir.read_rt_grant(role).map_err(CliError::runtime);
        summary.rt = Some(rigloop_rundir::RtSummary::merge(p, grant("plant")?, grant("estimator")?));
    }
    plant_side.merge(&dir, &mut summary)?;
    summary.processes = 3;
    summary.run_dir = dir.path().display().to_string();
    summary.target_channels = target_channels;
    summary.warnings.extend(warnings);
    summary.wall_s = t0.elapsed().as_secs_f64();
    summary.faults = faults;
    summary.lost_timing_samples = Some(lost_timing);
    if pipeline.resume.is_some() || !summary.faults.is_empty() {
        crate::resume::rewrite_convergence(&dir, &summary)?;
    }
    dir.write_summary(&summary).map_err(CliError::runtime)?;
    let _ = std::fs::remove_dir_all(&pdir);
    crate::report::render_or_warn(dir.path());
    if let Some(sig) = interrupted {
        eprintln!(
            "rigloop: interrupted by {} after {} cycle(s); the results so far are in {}",
            rigloop_runtime::stop::signal_name(sig),
            summary.iterations,
            dir.path().display()
        );
    }
    Ok(summary)
}
