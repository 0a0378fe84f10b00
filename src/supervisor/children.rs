//! One generation of the pipeline: the three processes started, watched until every one has
//! exited, and killed together when one of them dies, fails or stalls. Signals are taken here:
//! a first SIGINT/SIGTERM asks the estimator to stop politely, a second one kills everything.

use crate::error::CliError;
use crate::remote::PlantSide;
use rigloop_launch::Role;
use rigloop_runtime::heartbeat::{BeatWatch, Heartbeat};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// The pipeline binaries, in start order (the recorder first: the others wait for it).
pub const PROCESSES: [&str; 3] = ["rigloop-recorder", "rigloop-plant", "rigloop-estimator"];

/// The roles of [`PROCESSES`], in the same order.
const ROLES: [Role; 3] = [Role::Recorder, Role::Plant, Role::Estimator];

/// How long the processes may take to wind down after SIGINT/SIGTERM before they are killed.
const STOP_GRACE: Duration = Duration::from_secs(20);

/// Installs SIGINT/SIGTERM handlers that note the signal, for one that arrives before the
/// supervisor blocks them (see `supervise`).
pub fn install_signal_handlers() {
    rigloop_runtime::stop::note_stop_signals();
}

/// A started pipeline process.
pub struct Child {
    /// Its binary's name.
    pub name: &'static str,
    /// The role it plays (the bridge plays the plant).
    pub role: Role,
    pid: libc::pid_t,
    /// Its wait status once reaped.
    pub status: Option<libc::c_int>,
}

impl Child {
    /// Whether it exited with code 0.
    pub fn succeeded(&self) -> bool {
        self.status.is_some_and(ok)
    }
}

/// A process fault the supervisor saw: which child, and how it was noticed.
#[derive(Debug, Clone, Copy)]
pub struct Failure {
    /// The child's index in [`Generation::children`].
    pub index: usize,
    /// Its heartbeat stopped (else it exited or was killed).
    pub stalled: bool,
    /// For a stall: how long its heartbeat had not moved.
    pub silent: Duration,
    /// `CLOCK_MONOTONIC` when it was noticed.
    pub noticed_ns: u64,
}

/// What one generation came to.
pub struct Generation {
    /// The processes started, in start order.
    pub children: Vec<Child>,
    /// A process that could not be started (the others were killed).
    pub spawn_error: Option<CliError>,
    /// The first process that failed.
    pub failed: Option<Failure>,
    /// The signal that interrupted the run, if any.
    pub interrupted: Option<i32>,
}

impl Generation {
    /// The failure that ends or restarts the run: one not caused by an interrupt.
    pub fn fault(&self) -> Option<(&Child, Failure)> {
        self.failed.filter(|_| self.interrupted.is_none()).map(|f| (&self.children[f.index], f))
    }

    /// Whether the estimator wound down cleanly (after an interrupt: it wrote what it finished).
    pub fn estimator_finished(&self) -> bool {
        self.children.iter().any(|c| c.role == Role::Estimator && c.succeeded())
    }
}

/// Starts the processes (`bins`, in [`PROCESSES`] order, with the plant side's binary in the
/// plant's place) with the common arguments `args`, and supervises them until every one has
/// exited (or a fault or signal had them killed).
pub fn generation(
    bins: &[PathBuf],
    args: &[String],
    plant_side: &PlantSide,
    heartbeat: &Heartbeat,
    deadline: Duration,
) -> Generation {
    let mut children = Vec::new();
    let mut spawn_error = None;
    let processes = plant_side.processes(PROCESSES);
    for ((name, role), bin) in processes.iter().zip(ROLES).zip(bins) {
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
    let unwatched = (*plant_side != PlantSide::Local).then_some(Role::Plant);
    let mut watch = StallWatch { heartbeat, deadline, last: [BeatWatch::new(now); 3], unwatched };
    let (failed, interrupted) = supervise(&mut children, &mut watch);
    Generation { children, spawn_error, failed, interrupted }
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

/// How a child ended, as the end of a sentence (`the plant process ...`).
pub fn describe(status: libc::c_int) -> String {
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
        for c in children.iter().filter(|c| c.status.is_none() && c.role == Role::Estimator) {
            // SAFETY: kill has no memory-safety preconditions; the pid is our unreaped child.
            unsafe {
                libc::kill(c.pid, libc::SIGTERM);
            }
        }
        if children.iter().all(|c| c.role != Role::Estimator || c.status.is_some()) {
            kill_all(children, libc::SIGKILL);
        }
    };
    while children.iter().any(|c| c.status.is_none()) {
        // A signal caught by the handler before the mask took effect.
        if let Some(early) = rigloop_runtime::stop::take_noted() {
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
