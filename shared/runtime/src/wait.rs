//! How a pipeline process waits, as a real-time controller does (`rigloop run --rt`,
//! `docs/cli.md`): the paced loop that owns the deadlines sleeps with
//! `clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)` until a margin before its deadline
//! ([`sleep_margin_ns`]) and spins only the last stretch ([`wait_until`]); a receiving side under `SCHED_FIFO` spins at most a
//! short budget, and only while its CPU share stays well below the kernel's real-time bandwidth
//! ([`DutyGuard`]), then blocks on the service's event.
//!
//! Why: Linux stops every `SCHED_FIFO` task of a CPU for the rest of a
//! `/proc/sys/kernel/sched_rt_period_us` period once they ran `sched_rt_runtime_us` of it
//! (950 000 of 1 000 000 by default: 50 ms every second). A loop that busy-polls at real-time
//! priority hits that throttle and is then 50 ms late; a loop that sleeps most of each period
//! never does.
//!
//! The decisions are pure functions ([`next_step`], [`duty_allows_spin`]), so they are tested
//! without a clock; [`SchedState::query`] and [`rt_throttling`] read what the kernel granted for
//! the run's summary.

use crate::monotonic_ns;

/// Shortest sleep margin of a deadline wait under `SCHED_FIFO`: sleep until
/// `deadline - margin`, spin the rest. The margin grows with the block period up to
/// [`RT_MAX_SLEEP_MARGIN_NS`] ([`sleep_margin_ns`]).
///
/// Chosen from this kernel's wake-up overshoot of an absolute `clock_nanosleep` at `SCHED_FIFO`
/// 80 on a pinned CPU, measured on the 2-core development machine while other builds ran
/// (20 000 wake-ups at 10 kHz): p50 7 µs, p99 11-22 µs, p99.9 30-42 µs, max about 200 µs. 50 µs
/// covers the p99.9 overshoot, and at 10 kHz (100 µs period) the loop still sleeps about half of
/// each period, far below the 95 % real-time bandwidth (`BENCHMARKS.md`).
pub const RT_SLEEP_MARGIN_NS: u64 = 50_000;

/// Longest sleep margin of a deadline wait under `SCHED_FIFO`. On a kernel without full
/// preemption (`PREEMPT_NONE`, as the development machine's) a wake-up can wait for another
/// task's kernel work, hundreds of µs under build load; a longer block period affords spinning
/// more of it: the margin is half the period, from [`RT_SLEEP_MARGIN_NS`] up to this, so the loop
/// always sleeps at least half of each period.
pub const RT_MAX_SLEEP_MARGIN_NS: u64 = 500_000;

/// Sleep margin of a deadline wait under normal scheduling in spin mode: a normal task's
/// sleep ends up to its timer slack (50 µs by default) late and is then subject to time
/// slices, so it spins a longer last stretch; a normal task is never throttled for spinning.
pub const NORMAL_SLEEP_MARGIN_NS: u64 = 200_000;

/// Longest a receive of a `SCHED_FIFO` process busy-polls before it blocks on the event.
///
/// Long enough to catch a peer that answers at once (free mode, a few µs per block), short
/// enough that waiting for a peer a whole block period away (paced mode) costs a small share of
/// the CPU.
pub const RT_SPIN_BUDGET_NS: u64 = 20_000;

/// Longest a receive of a normally scheduled process busy-polls before it blocks on the event.
pub const NORMAL_SPIN_BUDGET_NS: u64 = 200_000;

/// Largest share of its CPU a `SCHED_FIFO` receiver may have used over the last
/// [`DUTY_WINDOW_NS`] and still spin; above it the receiver blocks on the event until the share
/// has fallen. Well below the kernel's default 95 % real-time bandwidth.
pub const DUTY_LIMIT: f64 = 0.7;

/// The window over which [`DutyGuard`] measures a thread's CPU share.
pub const DUTY_WINDOW_NS: u64 = 20_000_000;

/// What a deadline wait does next.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WaitStep {
    /// The deadline has come: return.
    Done,
    /// Within the margin: busy-poll the clock.
    Spin,
    /// Sleep (absolute, monotonic) until `until_ns`, then decide again.
    Sleep {
        /// The wake-up time, `deadline - margin`.
        until_ns: u64,
    },
}

/// The decision of a deadline wait at `now_ns` for `deadline_ns` with a sleep margin of
/// `margin_ns`: done once the deadline has come, spin within the margin, else sleep until
/// `deadline - margin`. With a margin of 0 the wait only sleeps. Pure, so it is tested without a
/// clock.
pub fn next_step(now_ns: u64, deadline_ns: u64, margin_ns: u64) -> WaitStep {
    if now_ns >= deadline_ns {
        WaitStep::Done
    } else if deadline_ns - now_ns > margin_ns {
        WaitStep::Sleep { until_ns: deadline_ns - margin_ns }
    } else {
        WaitStep::Spin
    }
}

/// Sleeps until the monotonic time `t_ns` (`clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)`):
/// an absolute wake-up, so time spent before the call (preemption, the call itself) does not
/// add to the sleep. Returns early on a signal; the caller decides again.
pub fn sleep_until_ns(t_ns: u64) {
    let ts = libc::timespec { tv_sec: (t_ns / 1_000_000_000) as libc::time_t, tv_nsec: (t_ns % 1_000_000_000) as _ };
    // SAFETY: a valid timespec; the remaining-time pointer may be null with TIMER_ABSTIME.
    unsafe {
        libc::clock_nanosleep(libc::CLOCK_MONOTONIC, libc::TIMER_ABSTIME, &ts, std::ptr::null_mut());
    }
}

/// Waits until the monotonic time `deadline_ns` (the clock of [`monotonic_ns`]): sleeps until
/// `deadline - margin_ns`, then spins ([`next_step`]). Never returns before the deadline, also
/// when a signal cuts a sleep short; returns the time it read last (at or after the deadline).
pub fn wait_until(deadline_ns: u64, margin_ns: u64) -> u64 {
    loop {
        let now = monotonic_ns();
        match next_step(now, deadline_ns, margin_ns) {
            WaitStep::Done => return now,
            WaitStep::Spin => std::hint::spin_loop(),
            WaitStep::Sleep { until_ns } => sleep_until_ns(until_ns),
        }
    }
}

/// Whether a thread that used `cpu_ns` of CPU over `wall_ns` of wall time may keep spinning: its
/// share must stay at most `limit`. An empty window allows it. Pure.
pub fn duty_allows_spin(cpu_ns: u64, wall_ns: u64, limit: f64) -> bool {
    wall_ns == 0 || (cpu_ns as f64) <= limit * wall_ns as f64
}

/// CPU time of the calling thread (`CLOCK_THREAD_CPUTIME_ID`), ns; 0 when unreadable.
pub fn thread_cpu_ns() -> u64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: a valid, writable timespec.
    if unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) } != 0 {
        return 0;
    }
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// Keeps a spinning receiver's CPU share below [`DUTY_LIMIT`]: every [`DUTY_WINDOW_NS`] it reads
/// the thread's CPU time and, when the share over the window was above the limit, forbids
/// spinning for the next window (the receiver then blocks on its event, so the CPU idles while
/// the peer is silent). One `clock_gettime` per window, nothing per poll.
#[derive(Debug, Clone, Copy)]
pub struct DutyGuard {
    window_wall_ns: u64,
    window_cpu_ns: u64,
    allowed: bool,
}

impl Default for DutyGuard {
    fn default() -> Self {
        DutyGuard::new()
    }
}

impl DutyGuard {
    /// A guard whose first window starts now and allows spinning.
    pub fn new() -> DutyGuard {
        DutyGuard { window_wall_ns: monotonic_ns(), window_cpu_ns: thread_cpu_ns(), allowed: true }
    }

    /// Whether the thread may spin at `now_ns`: closes the window when it is over, and decides
    /// the next from its share.
    pub fn may_spin(&mut self, now_ns: u64) -> bool {
        let wall = now_ns.saturating_sub(self.window_wall_ns);
        if wall >= DUTY_WINDOW_NS {
            let cpu = thread_cpu_ns();
            self.allowed = duty_allows_spin(cpu.saturating_sub(self.window_cpu_ns), wall, DUTY_LIMIT);
            self.window_wall_ns = now_ns;
            self.window_cpu_ns = cpu;
        }
        self.allowed
    }
}

/// `true` when the calling thread runs under `SCHED_FIFO` (or `SCHED_RR`): it is then subject to
/// the real-time bandwidth and must not spin without bound.
pub fn running_realtime() -> bool {
    // SAFETY: sched_getscheduler on the calling thread has no preconditions.
    let policy = unsafe { libc::sched_getscheduler(0) };
    policy == libc::SCHED_FIFO || policy == libc::SCHED_RR
}

/// The sleep margin of a deadline wait for a block period of `period_ns`: in spin mode, under a
/// real-time policy half the period, at least [`RT_SLEEP_MARGIN_NS`] and at most
/// [`RT_MAX_SLEEP_MARGIN_NS`], and [`NORMAL_SLEEP_MARGIN_NS`] otherwise; event mode only sleeps
/// (0). Pure.
pub fn sleep_margin_ns(spin: bool, realtime: bool, period_ns: u64) -> u64 {
    match (spin, realtime) {
        (false, _) => 0,
        (true, true) => (period_ns / 2).clamp(RT_SLEEP_MARGIN_NS, RT_MAX_SLEEP_MARGIN_NS),
        (true, false) => NORMAL_SLEEP_MARGIN_NS,
    }
}

/// The spin budget of a receive in spin mode: [`RT_SPIN_BUDGET_NS`] under a real-time policy,
/// [`NORMAL_SPIN_BUDGET_NS`] otherwise.
pub fn spin_budget_ns(realtime: bool) -> u64 {
    if realtime {
        RT_SPIN_BUDGET_NS
    } else {
        NORMAL_SPIN_BUDGET_NS
    }
}

/// How a loop waits, as the process reports it for the summary.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WaitKind {
    /// Not reported.
    None,
    /// Sleeps only (`clock_nanosleep` absolute; event mode's deadline wait).
    Sleep,
    /// Sleeps until the margin, then spins (a paced deadline wait in spin mode).
    SleepThenSpin,
    /// Busy-polls up to a budget, then blocks on the event (a receive in spin mode).
    SpinThenEvent,
    /// Blocks on the event (a receive in event mode).
    Event,
}

/// One wait of a process: its kind and its margin (deadline wait) or spin budget (receive), ns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WaitMethod {
    /// How it waits.
    pub kind: WaitKind,
    /// The sleep margin or spin budget, ns.
    pub ns: u64,
}

impl WaitMethod {
    /// The deadline wait of a paced loop with a block period of `period_ns`.
    pub fn deadline(spin: bool, realtime: bool, period_ns: u64) -> WaitMethod {
        let ns = sleep_margin_ns(spin, realtime, period_ns);
        WaitMethod { kind: if ns == 0 { WaitKind::Sleep } else { WaitKind::SleepThenSpin }, ns }
    }

    /// A receive's wait.
    pub fn receive(spin: bool, realtime: bool) -> WaitMethod {
        if spin {
            WaitMethod { kind: WaitKind::SpinThenEvent, ns: spin_budget_ns(realtime) }
        } else {
            WaitMethod { kind: WaitKind::Event, ns: 0 }
        }
    }

    /// Packs it in one `u64` (the heartbeat word): kind in the low byte, ns above.
    pub fn to_word(self) -> u64 {
        let k = match self.kind {
            WaitKind::None => 0,
            WaitKind::Sleep => 1,
            WaitKind::SleepThenSpin => 2,
            WaitKind::SpinThenEvent => 3,
            WaitKind::Event => 4,
        };
        k | (self.ns.min(u64::MAX >> 8) << 8)
    }

    /// Unpacks [`WaitMethod::to_word`]; an unknown kind reads as [`WaitKind::None`].
    pub fn from_word(w: u64) -> WaitMethod {
        let kind = match w & 0xff {
            1 => WaitKind::Sleep,
            2 => WaitKind::SleepThenSpin,
            3 => WaitKind::SpinThenEvent,
            4 => WaitKind::Event,
            _ => WaitKind::None,
        };
        WaitMethod { kind, ns: w >> 8 }
    }

    /// In words, e.g. `sleep-then-spin, margin 50 µs`; `None` when not reported.
    pub fn describe(self) -> Option<String> {
        let us = |ns: u64| {
            let x = ns as f64 / 1000.0;
            if x.fract() == 0.0 {
                format!("{x:.0} µs")
            } else {
                format!("{x} µs")
            }
        };
        Some(match self.kind {
            WaitKind::None => return None,
            WaitKind::Sleep => "sleep (clock_nanosleep, absolute)".to_string(),
            WaitKind::SleepThenSpin => format!("sleep-then-spin, margin {}", us(self.ns)),
            WaitKind::SpinThenEvent => format!("spin up to {}, then block on the event", us(self.ns)),
            WaitKind::Event => "block on the event".to_string(),
        })
    }
}

/// A thread's scheduling as the kernel reports it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SchedState {
    /// The policy (`libc::SCHED_FIFO`, `libc::SCHED_OTHER`, ...).
    pub policy: i32,
    /// Its priority (`sched_priority`: 1-99 for `SCHED_FIFO`, 0 for `SCHED_OTHER`).
    pub priority: i32,
    /// The CPUs it may run on (`sched_getaffinity`).
    pub cpus: Vec<usize>,
}

impl SchedState {
    /// Reads the calling thread's policy, priority and CPU affinity from the kernel
    /// (`sched_getscheduler`, `sched_getparam`, `sched_getaffinity`); `None` when a call fails.
    pub fn query() -> Option<SchedState> {
        // SAFETY: calls on the calling thread (pid 0) with valid out pointers; cpu_set_t is plain
        // data and its true size is passed.
        unsafe {
            let policy = libc::sched_getscheduler(0);
            if policy < 0 {
                return None;
            }
            let mut p: libc::sched_param = std::mem::zeroed();
            if libc::sched_getparam(0, &mut p) != 0 {
                return None;
            }
            let mut set: libc::cpu_set_t = std::mem::zeroed();
            if libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) != 0 {
                return None;
            }
            let cpus = (0..libc::CPU_SETSIZE as usize).filter(|&c| libc::CPU_ISSET(c, &set)).collect();
            Some(SchedState { policy, priority: p.sched_priority, cpus })
        }
    }

    /// The CPUs as a bit mask (CPU `c` is bit `c`; CPUs from 64 on are left out).
    pub fn cpu_mask(&self) -> u64 {
        self.cpus.iter().filter(|&&c| c < 64).fold(0, |m, &c| m | 1 << c)
    }
}

/// The CPUs of a bit mask made by [`SchedState::cpu_mask`].
pub fn cpus_of_mask(mask: u64) -> Vec<usize> {
    (0..64).filter(|c| mask & (1 << c) != 0).collect()
}

/// The name of a scheduling policy: `SCHED_FIFO`, `SCHED_RR`, `SCHED_OTHER`, `SCHED_BATCH`,
/// `SCHED_IDLE` or `policy N`.
pub fn policy_name(policy: i32) -> String {
    match policy {
        libc::SCHED_FIFO => "SCHED_FIFO".into(),
        libc::SCHED_RR => "SCHED_RR".into(),
        libc::SCHED_OTHER => "SCHED_OTHER".into(),
        libc::SCHED_BATCH => "SCHED_BATCH".into(),
        libc::SCHED_IDLE => "SCHED_IDLE".into(),
        p => format!("policy {p}"),
    }
}

/// Parses one integer of a `/proc/sys` file (e.g. `950000\n`; `-1` means no throttling).
pub fn parse_proc_int(text: &str) -> Option<i64> {
    text.trim().parse().ok()
}

/// The kernel's real-time bandwidth: `(sched_rt_runtime_us, sched_rt_period_us)` read from
/// `/proc/sys/kernel/`, each `None` when unreadable.
pub fn rt_throttling() -> (Option<i64>, Option<i64>) {
    let read = |name: &str| {
        std::fs::read_to_string(format!("/proc/sys/kernel/{name}")).ok().as_deref().and_then(parse_proc_int)
    };
    (read("sched_rt_runtime_us"), read("sched_rt_period_us"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_wait_sleeps_far_from_the_deadline_and_spins_near_it() {
        let d = 1_000_000;
        let m = 50_000;
        assert_eq!(next_step(0, d, m), WaitStep::Sleep { until_ns: d - m });
        assert_eq!(next_step(d - m - 1, d, m), WaitStep::Sleep { until_ns: d - m });
        assert_eq!(next_step(d - m, d, m), WaitStep::Spin);
        assert_eq!(next_step(d - 1, d, m), WaitStep::Spin);
        assert_eq!(next_step(d, d, m), WaitStep::Done);
        assert_eq!(next_step(d + 5, d, m), WaitStep::Done);
        // a margin of 0 only sleeps, up to the deadline itself
        assert_eq!(next_step(d - 1, d, 0), WaitStep::Sleep { until_ns: d });
        // a margin longer than the whole wait spins all of it
        assert_eq!(next_step(0, 10, 1_000), WaitStep::Spin);
        // a deadline of 0 or in the past never waits
        assert_eq!(next_step(7, 0, m), WaitStep::Done);
    }

    #[test]
    fn every_decision_before_the_deadline_waits() {
        // For any now < deadline the step is not Done, a sleep ends after now and no later than
        // the deadline, and a spin happens only within the margin.
        for (now, deadline, margin) in
            [(0u64, 1u64, 0u64), (5, 100, 10), (95, 100, 10), (0, u64::MAX, u64::MAX), (10, 20, 30)]
        {
            match next_step(now, deadline, margin) {
                WaitStep::Done => panic!("returned before the deadline: {now} {deadline} {margin}"),
                WaitStep::Sleep { until_ns } => assert!(until_ns > now && until_ns <= deadline),
                WaitStep::Spin => assert!(deadline - now <= margin),
            }
        }
    }

    #[test]
    fn a_wait_never_returns_before_its_deadline() {
        // Behaviour, not speed: whatever the margin, the monotonic clock read after the wait is
        // at or past the deadline (including deadlines already passed and a pure sleep).
        for margin in [0, 20_000, RT_SLEEP_MARGIN_NS, NORMAL_SLEEP_MARGIN_NS, 10_000_000] {
            for ahead in [0u64, 1, 30_000, 300_000, 2_000_000] {
                let deadline = monotonic_ns() + ahead;
                let returned = wait_until(deadline, margin);
                let after = monotonic_ns();
                assert!(returned >= deadline, "margin {margin}, ahead {ahead}: returned at {returned} < {deadline}");
                assert!(after >= deadline);
            }
        }
    }

    #[test]
    fn the_duty_rule_allows_spinning_below_the_limit_only() {
        assert!(duty_allows_spin(0, 0, DUTY_LIMIT));
        assert!(duty_allows_spin(5, 10, 0.5));
        assert!(!duty_allows_spin(6, 10, 0.5));
        assert!(duty_allows_spin(690, 1000, DUTY_LIMIT));
        assert!(!duty_allows_spin(1000, 1000, DUTY_LIMIT));
        const { assert!(DUTY_LIMIT < 0.95, "below the kernel's default real-time bandwidth") };
    }

    #[test]
    fn a_guard_decides_once_per_window() {
        let mut g = DutyGuard { window_wall_ns: 1_000, window_cpu_ns: u64::MAX, allowed: false };
        // within the window the last decision holds, whatever the clock says
        assert!(!g.may_spin(1_000 + DUTY_WINDOW_NS - 1));
        // at the window's end it decides again from the thread's real CPU time (saturating to 0
        // here, a share of 0) and starts a new window
        assert!(g.may_spin(1_000 + DUTY_WINDOW_NS));
        assert_eq!(g.window_wall_ns, 1_000 + DUTY_WINDOW_NS);
    }

    #[test]
    fn margins_and_budgets_follow_the_policy() {
        let (p10k, p2k8) = (100_000, 4_000_000);
        assert_eq!(sleep_margin_ns(false, true, p10k), 0);
        assert_eq!(sleep_margin_ns(true, true, p10k), RT_SLEEP_MARGIN_NS);
        assert_eq!(sleep_margin_ns(true, true, 20_000), RT_SLEEP_MARGIN_NS);
        assert_eq!(sleep_margin_ns(true, true, 800_000), 400_000);
        assert_eq!(sleep_margin_ns(true, true, p2k8), RT_MAX_SLEEP_MARGIN_NS);
        assert_eq!(sleep_margin_ns(true, false, p2k8), NORMAL_SLEEP_MARGIN_NS);
        const { assert!(RT_SPIN_BUDGET_NS < NORMAL_SPIN_BUDGET_NS) };
        assert_eq!(WaitMethod::deadline(true, true, p10k).describe().as_deref(), Some("sleep-then-spin, margin 50 µs"));
        assert_eq!(WaitMethod::deadline(false, false, p10k).kind, WaitKind::Sleep);
        assert_eq!(WaitMethod::receive(false, true).kind, WaitKind::Event);
        for m in [
            WaitMethod::deadline(true, true, p2k8),
            WaitMethod::receive(true, false),
            WaitMethod::receive(false, false),
        ] {
            assert_eq!(WaitMethod::from_word(m.to_word()), m);
        }
        assert_eq!(WaitMethod::from_word(0).describe(), None);
        assert_eq!(WaitMethod::from_word(0xff).kind, WaitKind::None);
    }

    #[test]
    fn the_kernel_reports_a_thread_and_proc_text_parses() {
        let s = SchedState::query().expect("the calling thread's scheduling");
        assert!(!s.cpus.is_empty());
        assert_eq!(policy_name(s.policy), "SCHED_OTHER", "a test thread runs with normal scheduling");
        assert_eq!(cpus_of_mask(SchedState { policy: 0, priority: 0, cpus: vec![0, 3, 70] }.cpu_mask()), vec![0, 3]);
        assert_eq!(policy_name(libc::SCHED_FIFO), "SCHED_FIFO");
        assert_eq!(parse_proc_int("950000\n"), Some(950_000));
        assert_eq!(parse_proc_int("-1"), Some(-1));
        assert_eq!(parse_proc_int("garbage"), None);
        assert_eq!(parse_proc_int(""), None);
        let (runtime, period) = rt_throttling();
        // either unreadable (None) or a number; a period is positive
        assert!(period.is_none_or(|p| p > 0));
        let _ = runtime;
    }
}
