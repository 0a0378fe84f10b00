//! Liveness beyond "the process exists": every pipeline process bumps a counter from its main
//! loop (each block, and at least every [`LIVENESS_PERIOD`](crate::deadlines::LIVENESS_PERIOD)
//! while it waits), in a small file shared by `mmap` in the run's root directory. The supervisor
//! reads the counters: a process whose counter stops moving is stalled (SIGSTOP, a hang), which
//! `waitpid` cannot tell.
//!
//! Layout: one slot of [`WORDS`] little-endian `u64` per role ([`Role::ALL`] order): beats,
//! timing records published, the phase + 1 and the cycle of the play in progress (estimator),
//! then what the process's block loop reported of its scheduling ([`report_sched`]: policy and
//! priority, CPU mask, deadline wait, receive wait), which the supervisor puts in the summary.
//! The words are atomics; a beat is one relaxed `fetch_add`, no system call, no allocation.

use crate::{root_dir_for, IpcError, Result};
use rigloop_launch::Role;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// `u64` words per role.
pub const WORDS: usize = 8;
const BEATS: usize = 0;
const RECORDS: usize = 1;
const PHASE: usize = 2;
const CYCLE: usize = 3;
const SCHED: usize = 4;
const CPUS: usize = 5;
const DEADLINE_WAIT: usize = 6;
const RECEIVE_WAIT: usize = 7;
const BYTES: usize = Role::ALL.len() * WORDS * 8;

/// The shortest stall deadline: a process whose heartbeat has not moved for this long (or
/// [`STALL_PERIODS`] block periods, if longer) is stalled.
pub const STALL_FLOOR: Duration = Duration::from_secs(5);

/// The stall deadline in block periods (`block * dt / pace`) of a paced run.
pub const STALL_PERIODS: f64 = 10.0;

/// The stall deadline of a run: in paced mode max([`STALL_FLOOR`], [`STALL_PERIODS`] block
/// periods), since a paced plant sleeps up to a block period between blocks; in free mode, where
/// nothing waits for the clock, [`STALL_FLOOR`] (`pace = None`).
pub fn stall_deadline(block: usize, dt: f64, pace: Option<f64>) -> Duration {
    let Some(pace) = pace else { return STALL_FLOOR };
    let period = block as f64 * dt / pace;
    let d = Duration::try_from_secs_f64(STALL_PERIODS * period).unwrap_or(STALL_FLOOR);
    d.max(STALL_FLOOR)
}

/// When one process's beat counter last moved, for telling a stalled process (one whose counter
/// has not moved for its deadline; before its first beat, the start-up handshake's time on top)
/// from a working one. The supervisor keeps one per child, the rig host one for its plant.
#[derive(Debug, Clone, Copy)]
pub struct BeatWatch {
    beats: u64,
    since: Instant,
}

impl BeatWatch {
    /// A watch that has seen no beat yet, from `now`.
    pub fn new(now: Instant) -> BeatWatch {
        BeatWatch { beats: 0, since: now }
    }

    /// Notes the counter `beats` read at `now`; when it has not moved for longer than `deadline`
    /// (plus [`HANDSHAKE_TIMEOUT`](crate::deadlines::HANDSHAKE_TIMEOUT) before the first beat),
    /// how long it has been silent.
    pub fn stalled(&mut self, beats: u64, deadline: Duration, now: Instant) -> Option<Duration> {
        if beats != self.beats {
            *self = BeatWatch { beats, since: now };
            return None;
        }
        let limit = if beats == 0 { deadline + crate::deadlines::HANDSHAKE_TIMEOUT } else { deadline };
        let silent = now.duration_since(self.since);
        (silent > limit).then_some(silent)
    }
}

/// The heartbeat file of run `run_id`: `<root>/heartbeat`.
pub fn path_for(run_id: u64) -> PathBuf {
    root_dir_for(run_id).join("heartbeat")
}

/// A mapping of a run's heartbeat file.
#[derive(Debug)]
pub struct Heartbeat {
    words: *mut AtomicU64,
}

// SAFETY: the mapping is shared memory accessed only through atomics; it lives until drop.
unsafe impl Send for Heartbeat {}
// SAFETY: as above.
unsafe impl Sync for Heartbeat {}

impl Heartbeat {
    /// Creates (or zeroes) the heartbeat file of `run_id` and maps it (the supervisor, before it
    /// starts the processes).
    pub fn create(run_id: u64) -> Result<Heartbeat> {
        Self::create_at(&path_for(run_id))
    }

    /// Creates (or zeroes) a heartbeat file at `path` and maps it.
    pub fn create_at(path: &std::path::Path) -> Result<Heartbeat> {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|source| IpcError::Io {
                op: "creating",
                path: dir.display().to_string(),
                source,
            })?;
        }
        let file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(true)
            .open(path)
            .map_err(|source| IpcError::Io { op: "creating", path: path.display().to_string(), source })?;
        file.set_len(BYTES as u64).map_err(|source| IpcError::Io {
            op: "sizing",
            path: path.display().to_string(),
            source,
        })?;
        Self::map(&file, path)
    }

    /// Maps the existing heartbeat file of `run_id` (a pipeline process).
    pub fn open(run_id: u64) -> Result<Heartbeat> {
        Self::open_at(&path_for(run_id))
    }

    /// Maps the existing heartbeat file at `path`.
    pub fn open_at(path: &std::path::Path) -> Result<Heartbeat> {
        let file = std::fs::OpenOptions::new().read(true).write(true).open(path).map_err(|source| IpcError::Io {
            op: "opening",
            path: path.display().to_string(),
            source,
        })?;
        let len = file.metadata().map(|m| m.len()).unwrap_or(0);
        if len < BYTES as u64 {
            return Err(IpcError::Io {
                op: "mapping",
                path: path.display().to_string(),
                source: std::io::Error::new(std::io::ErrorKind::InvalidData, "the heartbeat file is too short"),
            });
        }
        Self::map(&file, path)
    }

    fn map(file: &std::fs::File, path: &std::path::Path) -> Result<Heartbeat> {
        use std::os::fd::AsRawFd;
        // SAFETY: a fresh shared mapping of BYTES bytes of a file at least that long; the
        // result is checked before use.
        let p = unsafe {
            libc::mmap(
                std::ptr::null_mut(),
                BYTES,
                libc::PROT_READ | libc::PROT_WRITE,
                libc::MAP_SHARED,
                file.as_raw_fd(),
                0,
            )
        };
        if p == libc::MAP_FAILED {
            return Err(IpcError::Io {
                op: "mapping",
                path: path.display().to_string(),
                source: std::io::Error::last_os_error(),
            });
        }
        Ok(Heartbeat { words: p.cast() })
    }

    fn word(&self, role: Role, field: usize) -> &AtomicU64 {
        // SAFETY: role.index() < 3 and field < WORDS keep the index inside the BYTES mapping,
        // which is page-aligned (so every u64 is aligned) and lives as long as `self`.
        unsafe { &*self.words.add(role.index() * WORDS + field) }
    }

    /// How often `role` has beaten since the file was created.
    pub fn beats(&self, role: Role) -> u64 {
        self.word(role, BEATS).load(Ordering::Relaxed)
    }

    /// Timing records `role` has published (one per drive block served or response received).
    pub fn records(&self, role: Role) -> u64 {
        self.word(role, RECORDS).load(Ordering::Relaxed)
    }

    /// The phase (wire value) and cycle of the play `role` is at, if it said.
    pub fn position(&self, role: Role) -> Option<(u32, u32)> {
        let phase = self.word(role, PHASE).load(Ordering::Relaxed);
        (phase > 0).then(|| ((phase - 1) as u32, self.word(role, CYCLE).load(Ordering::Relaxed) as u32))
    }
}

/// What a process's block loop reported of its scheduling ([`report_sched`]), as read back from
/// the kernel when its loop started.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ReportedSched {
    /// The policy (`libc::SCHED_FIFO`, `libc::SCHED_OTHER`, ...).
    pub policy: i32,
    /// Its priority (0 under `SCHED_OTHER`).
    pub priority: i32,
    /// The CPUs it may run on (CPUs 0-63).
    pub cpus: Vec<usize>,
    /// How a paced loop waits for its slots; `None` when it does not pace.
    pub deadline_wait: Option<crate::wait::WaitMethod>,
    /// How it waits for its peer's blocks.
    pub receive_wait: crate::wait::WaitMethod,
}

impl Heartbeat {
    /// What `role` reported of its scheduling, if it did.
    pub fn sched(&self, role: Role) -> Option<ReportedSched> {
        let w = self.word(role, SCHED).load(Ordering::Relaxed);
        if w & 1 == 0 {
            return None;
        }
        let deadline = crate::wait::WaitMethod::from_word(self.word(role, DEADLINE_WAIT).load(Ordering::Relaxed));
        Some(ReportedSched {
            policy: ((w >> 8) & 0xff) as i32,
            priority: ((w >> 16) & 0xff) as i32,
            cpus: crate::wait::cpus_of_mask(self.word(role, CPUS).load(Ordering::Relaxed)),
            deadline_wait: (deadline.kind != crate::wait::WaitKind::None).then_some(deadline),
            receive_wait: crate::wait::WaitMethod::from_word(self.word(role, RECEIVE_WAIT).load(Ordering::Relaxed)),
        })
    }

    /// Writes a scheduling report into `role`'s slot (see [`report_sched`]).
    fn store_sched(
        &self,
        role: Role,
        state: &crate::wait::SchedState,
        deadline: Option<crate::wait::WaitMethod>,
        receive: crate::wait::WaitMethod,
    ) {
        let none = crate::wait::WaitMethod { kind: crate::wait::WaitKind::None, ns: 0 };
        self.word(role, CPUS).store(state.cpu_mask(), Ordering::Relaxed);
        self.word(role, DEADLINE_WAIT).store(deadline.unwrap_or(none).to_word(), Ordering::Relaxed);
        self.word(role, RECEIVE_WAIT).store(receive.to_word(), Ordering::Relaxed);
        let packed = 1 | ((state.policy as u64 & 0xff) << 8) | ((state.priority as u64 & 0xff) << 16);
        self.word(role, SCHED).store(packed, Ordering::Release);
    }
}

impl Drop for Heartbeat {
    fn drop(&mut self) {
        // SAFETY: unmaps exactly the mapping made in `map`.
        unsafe {
            libc::munmap(self.words.cast(), BYTES);
        }
    }
}

static ATTACHED: OnceLock<(Heartbeat, Role)> = OnceLock::new();

/// Makes this process beat in slot `role` of run `run_id`'s heartbeat. Without a heartbeat file
/// (a process started outside `rigloop run`, e.g. by a benchmark) beats do nothing; the error
/// says why.
pub fn attach(run_id: u64, role: Role) -> Result<()> {
    let h = Heartbeat::open(run_id)?;
    let _ = ATTACHED.set((h, role));
    beat();
    Ok(())
}

/// One beat of this process (see [`attach`]).
#[inline]
pub fn beat() {
    if let Some((h, role)) = ATTACHED.get() {
        h.word(*role, BEATS).fetch_add(1, Ordering::Relaxed);
    }
}

/// A beat that also counts `n` timing records published.
#[inline]
pub fn beat_records(n: u64) {
    if let Some((h, role)) = ATTACHED.get() {
        h.word(*role, BEATS).fetch_add(1, Ordering::Relaxed);
        h.word(*role, RECORDS).fetch_add(n, Ordering::Relaxed);
    }
}

/// Runs `work` (a long computation or file write between blocks: the correction, a checkpoint's
/// `fsync`, the results) while a helper thread beats every 200 ms, so a slow disk or a large
/// cycle is not taken for a stall. A frozen process (SIGSTOP) freezes the helper too, so it is
/// still noticed; a main loop that hangs inside `work` is not.
pub fn busy<T>(work: impl FnOnce() -> T) -> T {
    if ATTACHED.get().is_none() {
        return work();
    }
    let done = std::sync::atomic::AtomicBool::new(false);
    std::thread::scope(|s| {
        let helper = s.spawn(|| {
            while !done.load(Ordering::Acquire) {
                beat();
                std::thread::park_timeout(std::time::Duration::from_millis(200));
            }
        });
        let out = work();
        done.store(true, Ordering::Release);
        helper.thread().unpark();
        out
    })
}

/// Reports this process's scheduling, read back from the kernel now ([`SchedState::query`]:
/// policy, priority, CPUs), and how its block loop waits (`deadline`: the paced slot wait, if
/// any; `receive`: the wait for the peer's blocks), for the run's summary. Called by the block
/// loops when they start, after real-time hardening. Does nothing without a heartbeat.
///
/// [`SchedState::query`]: crate::wait::SchedState::query
pub fn report_sched(deadline: Option<crate::wait::WaitMethod>, receive: crate::wait::WaitMethod) {
    if let Some((h, role)) = ATTACHED.get() {
        if let Some(state) = crate::wait::SchedState::query() {
            h.store_sched(*role, &state, deadline, receive);
        }
    }
}

/// Notes the play this process is at (the estimator, so a fault can be placed in the campaign).
pub fn set_position(phase: u32, cycle: u32) {
    if let Some((h, role)) = ATTACHED.get() {
        h.word(*role, CYCLE).store(cycle as u64, Ordering::Relaxed);
        h.word(*role, PHASE).store(phase as u64 + 1, Ordering::Relaxed);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_watch_reports_a_counter_silent_past_its_deadline() {
        let t0 = Instant::now();
        let d = Duration::from_secs(5);
        let hs = crate::deadlines::HANDSHAKE_TIMEOUT;
        let mut w = BeatWatch::new(t0);
        // before the first beat the handshake's time is allowed on top
        assert_eq!(w.stalled(0, d, t0 + d + Duration::from_secs(1)), None);
        assert_eq!(w.stalled(0, d, t0 + d + hs + Duration::from_secs(1)), Some(d + hs + Duration::from_secs(1)));
        // a moving counter is never stalled; after it stops, the deadline alone counts
        let t1 = t0 + Duration::from_secs(100);
        assert_eq!(w.stalled(3, d, t1), None);
        assert_eq!(w.stalled(3, d, t1 + d), None);
        assert_eq!(w.stalled(3, d, t1 + d + Duration::from_millis(1)), Some(d + Duration::from_millis(1)));
    }

    #[test]
    fn two_mappings_see_each_others_beats() {
        let base = tempfile::tempdir().unwrap();
        let path = base.path().join("rl0000000000005eed/heartbeat");
        let a = Heartbeat::create_at(&path).unwrap();
        let b = Heartbeat::open_at(&path).unwrap();
        b.word(Role::Estimator, BEATS).fetch_add(3, Ordering::Relaxed);
        b.word(Role::Estimator, RECORDS).fetch_add(7, Ordering::Relaxed);
        b.word(Role::Estimator, CYCLE).store(4, Ordering::Relaxed);
        b.word(Role::Estimator, PHASE).store(3, Ordering::Relaxed);
        assert_eq!(a.beats(Role::Estimator), 3);
        assert_eq!(a.records(Role::Estimator), 7);
        assert_eq!(a.position(Role::Estimator), Some((2, 4)));
        assert_eq!(a.beats(Role::Plant), 0);
        assert_eq!(a.position(Role::Plant), None);
    }

    #[test]
    fn a_scheduling_report_reads_back_through_another_mapping() {
        use crate::wait::{SchedState, WaitMethod};
        let base = tempfile::tempdir().unwrap();
        let path = base.path().join("rl0000000000005eee/heartbeat");
        let a = Heartbeat::create_at(&path).unwrap();
        let b = Heartbeat::open_at(&path).unwrap();
        assert_eq!(a.sched(Role::Plant), None, "nothing reported yet");
        let state = SchedState { policy: libc::SCHED_FIFO, priority: 80, cpus: vec![1] };
        b.store_sched(
            Role::Plant,
            &state,
            Some(WaitMethod::deadline(true, true, 100_000)),
            WaitMethod::receive(true, true),
        );
        let got = a.sched(Role::Plant).unwrap();
        assert_eq!((got.policy, got.priority, got.cpus.clone()), (libc::SCHED_FIFO, 80, vec![1]));
        assert_eq!(got.deadline_wait, Some(WaitMethod::deadline(true, true, 100_000)));
        assert_eq!(got.receive_wait, WaitMethod::receive(true, true));
        let state = SchedState { policy: libc::SCHED_OTHER, priority: 0, cpus: vec![0, 1] };
        b.store_sched(Role::Estimator, &state, None, WaitMethod::receive(false, false));
        let got = a.sched(Role::Estimator).unwrap();
        assert_eq!((got.policy, got.cpus, got.deadline_wait), (libc::SCHED_OTHER, vec![0, 1], None));
        assert_eq!(a.sched(Role::Recorder), None);
    }
}
