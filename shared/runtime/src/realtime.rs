//! Real-time hardening of a pipeline process (`rigloop run --rt`, `docs/cli.md`): lock memory,
//! pre-fault the stack, and ask for `SCHED_FIFO` at a chosen priority.
//!
//! Every step is a request the kernel may refuse (no `CAP_IPC_LOCK`/`CAP_SYS_NICE`, a small
//! `RLIMIT_MEMLOCK` or `RLIMIT_RTPRIO`, a container without real-time bandwidth). A refusal is
//! not an error: the process warns once and keeps normal scheduling. What was granted is read
//! back from the kernel ([`Granted::query`]), never assumed from a call's return value alone, so
//! the summary states what the process actually ran with.

/// Lowest and highest `SCHED_FIFO` priority Linux accepts.
pub const PRIORITY_RANGE: std::ops::RangeInclusive<i32> = 1..=99;

/// Default `SCHED_FIFO` priority: above kernel threads' usual 50, below watchdog/migration 99.
pub const DEFAULT_PRIORITY: i32 = 80;

/// Bytes of stack touched by [`prefault_stack`]: more than the block loops ever use.
pub const PREFAULT_STACK_BYTES: usize = 256 * 1024;

/// What a process runs with after [`harden`]; read back from the kernel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Granted {
    /// All current (and, when the memory lock limit allows, future) pages are locked in RAM:
    /// `VmLck` in `/proc/self/status` covers the process's resident memory.
    pub mlockall: bool,
    /// The calling thread's policy is `SCHED_FIFO`.
    pub sched_fifo: bool,
    /// Its `SCHED_FIFO` priority, when `sched_fifo`.
    pub priority: Option<i32>,
}

impl Granted {
    /// Reads the calling thread's scheduling policy and priority and whether memory is locked
    /// (`VmLck` > 0 in `/proc/self/status`).
    pub fn query() -> Granted {
        // SAFETY: sched_getscheduler/sched_getparam on the calling thread (pid 0) with a valid
        // out pointer.
        let (policy, prio) = unsafe {
            let policy = libc::sched_getscheduler(0);
            let mut p: libc::sched_param = std::mem::zeroed();
            let prio = if libc::sched_getparam(0, &mut p) == 0 { Some(p.sched_priority) } else { None };
            (policy, prio)
        };
        let sched_fifo = policy == libc::SCHED_FIFO;
        Granted { mlockall: locked_kib().is_some_and(|k| k > 0), sched_fifo, priority: prio.filter(|_| sched_fifo) }
    }
}

/// `VmLck` of this process in KiB, from `/proc/self/status`.
pub fn locked_kib() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmLck:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
}

/// Touches [`PREFAULT_STACK_BYTES`] of stack so the block loop never takes a page fault on it.
#[inline(never)]
pub fn prefault_stack() {
    let mut buf = [0u8; PREFAULT_STACK_BYTES];
    for i in (0..buf.len()).step_by(4096) {
        // SAFETY: i is in bounds; the volatile write keeps the loop from being optimised away.
        unsafe { std::ptr::write_volatile(buf.as_mut_ptr().add(i), 1) };
    }
    std::hint::black_box(&buf);
}

/// Whether future mappings can be locked too: a process may lock without bound when it is root
/// (or has `CAP_IPC_LOCK`; approximated by euid 0) or its memory lock limit is unlimited. With a
/// finite limit, `MCL_FUTURE` would make a later allocation past the limit fail, so only the
/// current mappings are locked.
fn may_lock_future() -> bool {
    // SAFETY: getrlimit with a valid out pointer; geteuid has no preconditions.
    unsafe {
        let mut r: libc::rlimit = std::mem::zeroed();
        libc::geteuid() == 0
            || (libc::getrlimit(libc::RLIMIT_MEMLOCK, &mut r) == 0 && r.rlim_cur == libc::RLIM_INFINITY)
    }
}

/// Hardens the calling process for hard timing. Call it after the process has set up its ports
/// and buffers (so they are locked and faulted in) and before its block loop:
///
/// 1. `mlockall(MCL_CURRENT [| MCL_FUTURE])`: every page now mapped (buffers, shared memory) is
///    faulted in and locked;
/// 2. touches [`PREFAULT_STACK_BYTES`] of stack;
/// 3. `sched_setscheduler(SCHED_FIFO, priority)`.
///
/// Returns what the kernel granted and one warning sentence per refused step (`role` names the
/// process in them). CPU pinning is separate ([`crate::process::pin_for_spin`]).
pub fn harden(role: &str, priority: i32) -> (Granted, Vec<String>) {
    let mut warnings = Vec::new();
    let flags = if may_lock_future() { libc::MCL_CURRENT | libc::MCL_FUTURE } else { libc::MCL_CURRENT };
    // SAFETY: mlockall has no memory-safety preconditions.
    if unsafe { libc::mlockall(flags) } != 0 {
        let e = std::io::Error::last_os_error();
        warnings.push(format!(
            "{role}: memory not locked (mlockall: {e}); raise the memory lock limit (ulimit -l) or grant CAP_IPC_LOCK"
        ));
    }
    prefault_stack();
    let priority = priority.clamp(*PRIORITY_RANGE.start(), *PRIORITY_RANGE.end());
    let param = libc::sched_param { sched_priority: priority };
    // SAFETY: sched_setscheduler on the calling thread with a valid parameter.
    if unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) } != 0 {
        let e = std::io::Error::last_os_error();
        warnings.push(format!(
            "{role}: SCHED_FIFO priority {priority} not granted ({e}); running with normal scheduling \
             (needs CAP_SYS_NICE or an RLIMIT_RTPRIO of at least {priority})"
        ));
    }
    let granted = Granted::query();
    if granted.sched_fifo && granted.priority != Some(priority) {
        warnings.push(format!("{role}: SCHED_FIFO granted at priority {:?}, not {priority}", granted.priority));
    }
    (granted, warnings)
}

/// [`harden`] for a pipeline process when `priority` is given (`--rt-priority`): prints each
/// warning on stderr as `rigloop-<role>: warning: ...` and returns what was granted.
pub fn harden_if_asked(role: &str, priority: Option<i32>) -> Option<Granted> {
    let priority = priority?;
    let (granted, warnings) = harden(role, priority);
    for w in warnings {
        eprintln!("rigloop-{role}: warning: {w}");
    }
    Some(granted)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn query_matches_the_kernel_on_a_thread() {
        // On a fresh thread: harden it, then check the report against what the kernel says.
        std::thread::spawn(|| {
            let before = Granted::query();
            assert!(!before.sched_fifo, "a test thread starts with normal scheduling");
            let (g, warnings) = harden("test", 10);
            // SAFETY: as in Granted::query.
            let policy = unsafe { libc::sched_getscheduler(0) };
            assert_eq!(g.sched_fifo, policy == libc::SCHED_FIFO);
            assert_eq!(g.sched_fifo, g.priority == Some(10));
            assert_eq!(g.sched_fifo, !warnings.iter().any(|w| w.contains("SCHED_FIFO")), "{warnings:?}");
            assert_eq!(g.mlockall, locked_kib().is_some_and(|k| k > 0));
            // Back to normal scheduling, so the test thread does not keep a real-time policy.
            let p = libc::sched_param { sched_priority: 0 };
            // SAFETY: as above.
            unsafe {
                libc::sched_setscheduler(0, libc::SCHED_OTHER, &p);
                libc::munlockall();
            }
            assert!(!Granted::query().sched_fifo);
        })
        .join()
        .unwrap();
    }
}
