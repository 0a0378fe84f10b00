//! A polite stop: SIGINT/SIGTERM noted in a flag instead of killing the process, so a campaign
//! can end at the next block with everything it finished on disk (`docs/reliability.md`).
//!
//! [`install`] sets the handlers (the handler only stores to an atomic, which is
//! async-signal-safe); [`requested`] tells whether and which signal arrived. The estimator
//! process and `rigloop solo` poll it between blocks; the plant and the recorder call
//! [`ignore`] instead, because a terminal's Ctrl-C reaches the whole process group and they must
//! keep serving until the estimator has ended its streams.

use std::sync::atomic::{AtomicI32, Ordering};

static STOP: AtomicI32 = AtomicI32::new(0);

extern "C" fn on_stop(sig: libc::c_int) {
    // keep the first signal: it decides the exit code
    let _ = STOP.compare_exchange(0, sig, Ordering::SeqCst, Ordering::SeqCst);
}

fn set(sig: libc::c_int, handler: libc::sighandler_t, flags: libc::c_int) {
    // SAFETY: a zeroed sigaction is valid; every handler passed here only stores to an atomic,
    // which is async-signal-safe.
    unsafe {
        let mut sa: libc::sigaction = std::mem::zeroed();
        sa.sa_sigaction = handler;
        libc::sigemptyset(&mut sa.sa_mask);
        sa.sa_flags = flags;
        libc::sigaction(sig, &sa, std::ptr::null_mut());
    }
}

/// Sets `handler` for SIGINT and SIGTERM, without `SA_RESTART`, so that a blocking call the
/// signal interrupts returns `EINTR` and the caller looks at its own flag. The one place that
/// installs signal handlers for the supervisor, the benchmarks and the rig host; `handler` must
/// only store to an atomic.
pub fn on_stop_signals(handler: extern "C" fn(libc::c_int)) {
    for sig in [libc::SIGINT, libc::SIGTERM] {
        set(sig, handler as *const () as libc::sighandler_t, 0);
    }
}

static NOTED: AtomicI32 = AtomicI32::new(0);

extern "C" fn on_noted(sig: libc::c_int) {
    NOTED.store(sig, Ordering::SeqCst);
}

/// Notes SIGINT and SIGTERM in a flag of their own ([`noted`], [`take_noted`]), without
/// `SA_RESTART` (see [`on_stop_signals`]): for the supervisor and the rig host, which watch
/// the signals themselves rather than stop politely between blocks.
pub fn note_stop_signals() {
    on_stop_signals(on_noted);
}

/// The last signal [`note_stop_signals`] noted, if any.
pub fn noted() -> Option<i32> {
    Some(NOTED.load(Ordering::SeqCst)).filter(|&s| s != 0)
}

/// The last signal [`note_stop_signals`] noted, if any, clearing the note.
pub fn take_noted() -> Option<i32> {
    Some(NOTED.swap(0, Ordering::SeqCst)).filter(|&s| s != 0)
}

/// Notes SIGINT and SIGTERM in the stop flag instead of dying of them.
pub fn install() {
    for sig in [libc::SIGINT, libc::SIGTERM] {
        set(sig, on_stop as *const () as libc::sighandler_t, libc::SA_RESTART);
    }
}

/// Ignores SIGINT and SIGTERM (processes the supervisor stops by ending their input).
pub fn ignore() {
    for sig in [libc::SIGINT, libc::SIGTERM] {
        set(sig, libc::SIG_IGN, libc::SA_RESTART);
    }
}

/// The signal that asked this process to stop, if one did.
pub fn requested() -> Option<i32> {
    match STOP.load(Ordering::SeqCst) {
        0 => None,
        s => Some(s),
    }
}

/// Asks for a stop as if `sig` had arrived (tests, and callers that learn of a stop otherwise).
pub fn request(sig: i32) {
    on_stop(sig);
}

/// The conventional exit code of a process ended by `sig`: 128 + the signal number (130 for
/// SIGINT, 143 for SIGTERM).
pub fn exit_code(sig: i32) -> u8 {
    (128 + sig.clamp(0, 127)) as u8
}

/// The signal's name for messages.
pub fn signal_name(sig: i32) -> &'static str {
    match sig {
        libc::SIGINT => "SIGINT",
        libc::SIGTERM => "SIGTERM",
        _ => "a signal",
    }
}
