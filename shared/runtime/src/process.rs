//! What every pipeline process does around its block loop: parse the supervisor's arguments, die
//! with the supervisor, pin a spinning process to its own CPU, wait for its peers (handshake),
//! tell a dead peer from a slow one, and let its last blocks be read before it leaves.

pub use crate::deadlines::{HANDSHAKE_TIMEOUT, LIVENESS_PERIOD};
use crate::{BlockPublisher, IpcError, RunIpc};
use rigloop_launch::ProcessArgs;
use std::time::{Duration, Instant};

/// Ties this process's life to its parent (Linux `PR_SET_PDEATHSIG`): when the supervisor dies,
/// even by SIGKILL, the kernel sends this process SIGKILL. Returns false when the parent had
/// already gone.
pub fn die_with_parent() -> bool {
    // SAFETY: getppid has no preconditions.
    let parent = unsafe { libc::getppid() };
    // SAFETY: prctl with PR_SET_PDEATHSIG takes a signal number; no pointers are involved.
    unsafe {
        libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL as libc::c_ulong);
    }
    // SAFETY: as above.
    parent != 1 && unsafe { libc::getppid() } == parent
}

/// Errors unless every peer of the run is alive and the supervisor is still our parent.
pub fn check_peers(run: &RunIpc, doing: &str) -> Result<(), IpcError> {
    let dead = run.dead_peers()?;
    if !dead.is_empty() {
        let who: Vec<String> = dead.iter().map(|p| format!("{} (pid {})", p.name, p.pid)).collect();
        return Err(IpcError::PeerDied { who: who.join(", "), doing: doing.to_string() });
    }
    // SAFETY: getppid has no preconditions.
    if unsafe { libc::getppid() } == 1 {
        return Err(IpcError::PeerDied { who: "supervisor".into(), doing: doing.to_string() });
    }
    Ok(())
}

/// Waits until `connect` succeeds, checking peer liveness meanwhile (start-up handshake).
/// `connect(timeout)` is one of the ports' `wait_for_peers`.
pub fn handshake(
    run: &RunIpc,
    service: &str,
    expected: usize,
    mut connect: impl FnMut(Duration) -> Result<(), IpcError>,
) -> Result<(), IpcError> {
    let start = Instant::now();
    loop {
        match connect(Duration::from_millis(200)) {
            Ok(()) => return Ok(()),
            Err(IpcError::HandshakeTimeout { found, .. }) => {
                crate::heartbeat::beat();
                check_peers(run, &format!("connecting to {service}"))?;
                if start.elapsed() > HANDSHAKE_TIMEOUT {
                    return Err(IpcError::HandshakeTimeout { service: service.to_string(), expected, found });
                }
            }
            Err(e) => return Err(e),
        }
    }
}

/// Waits (sleeping, up to `timeout`) until nobody subscribes to `publisher` any more, so the last
/// blocks are read before this process removes its ports.
pub fn wait_until_unsubscribed(publisher: &BlockPublisher, timeout: Duration) {
    let start = Instant::now();
    while publisher.subscriber_count() > 0 && start.elapsed() < timeout {
        crate::heartbeat::beat();
        std::thread::sleep(Duration::from_micros(500));
    }
}

/// Which spinning process asks for a core (see [`pin_for_spin`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SpinRole {
    /// The plant: the last allowed CPU.
    Plant,
    /// The estimator: the one before it (under `--rt`, every allowed CPU but the plant's).
    Estimator,
}

/// The CPUs `role` is pinned to, out of the `allowed` ones (ascending): the plant gets the last
/// one to itself; the estimator the one before it, or, for a real-time run, every allowed CPU
/// but the plant's (it does not spin without bound there, so it need not own a core, but it must
/// never share the plant's: the paced plant owns the deadlines). `None` with fewer than two
/// CPUs. Pure.
pub fn cpus_for(allowed: &[usize], role: SpinRole, realtime: bool) -> Option<Vec<usize>> {
    let n = allowed.len();
    if n < 2 {
        return None;
    }
    Some(match (role, realtime) {
        (SpinRole::Plant, _) => vec![allowed[n - 1]],
        (SpinRole::Estimator, false) => vec![allowed[n - 2]],
        (SpinRole::Estimator, true) => allowed[..n - 1].to_vec(),
    })
}

/// Pins the calling process to the CPUs [`cpus_for`] gives `role` within its current affinity.
/// Returns the CPUs set, `None` when nothing was pinned.
pub fn pin_for(role: SpinRole, realtime: bool) -> Option<Vec<usize>> {
    // SAFETY: cpu_set_t is plain data; sched_getaffinity/sched_setaffinity get its true size.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        if libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) != 0 {
            return None;
        }
        let allowed: Vec<usize> = (0..libc::CPU_SETSIZE as usize).filter(|&c| libc::CPU_ISSET(c, &set)).collect();
        let cpus = cpus_for(&allowed, role, realtime)?;
        let mut chosen: libc::cpu_set_t = std::mem::zeroed();
        for &c in &cpus {
            libc::CPU_SET(c, &mut chosen);
        }
        (libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &chosen) == 0).then_some(cpus)
    }
}

/// In spin mode, pins the plant and the estimator to two different CPUs of the allowed set.
///
/// Measured on the 2-core machine: unpinned, the scheduler often keeps both spinners on one core
/// for the first few hundred blocks, each spinning until its budget runs out before the other
/// can run, which put the median `drive_latency` of thesis-4dof-nl near 200 µs; pinned, the two
/// poll from separate cores. With fewer than two allowed CPUs nothing is pinned. Returns the CPU
/// chosen, if any.
pub fn pin_for_spin(role: SpinRole) -> Option<usize> {
    pin_for(role, false).and_then(|c| c.first().copied())
}

/// The first step of the plant's and the estimator's work. With `--rt` (`args.rt_priority`),
/// whatever the wait mode, the plant gets a CPU of its own and the estimator the others
/// ([`cpus_for`]), so no other real-time task ever runs on the CPU of the loop that owns the
/// deadlines; otherwise in spin mode (`--wait spin`) each gets a CPU of its own
/// ([`pin_for_spin`]), and with `--wait event` both are left to the scheduler. Returns the CPUs
/// chosen, if any.
pub fn pin_if_spinning(args: &ProcessArgs, role: SpinRole) -> Option<Vec<usize>> {
    if args.rt_priority.is_some() {
        pin_for(role, true)
    } else if args.wait == rigloop_launch::WaitMode::Spin {
        pin_for(role, false)
    } else {
        None
    }
}

/// The `main` of a pipeline process: parses its arguments (exit 2 on bad ones), ties its life to
/// the supervisor, runs `body`, and on failure prints one sentence, lets `report` leave it where
/// the supervisor reads it, with the blocks lost when a sequence gap ended it
/// ([`crate::lost_blocks`]), and exits with `exit_code(&error)`.
pub fn process_main<E: std::error::Error + 'static>(
    role: &str,
    body: impl FnOnce(&ProcessArgs) -> Result<(), E>,
    exit_code: impl FnOnce(&E) -> u8,
    report: impl FnOnce(&ProcessArgs, &str, Option<u64>),
) -> std::process::ExitCode {
    let argv: Vec<String> = std::env::args().skip(1).collect();
    let args = match ProcessArgs::parse(&argv) {
        Ok(a) => a,
        Err(e) => {
            eprintln!("rigloop-{role}: {e}");
            return std::process::ExitCode::from(2);
        }
    };
    die_with_parent();
    // The supervisor watches this process's heartbeat for stalls (without one, beats do
    // nothing, and the supervisor takes the silent process for stalled after its deadline).
    if let Some(r) = rigloop_launch::Role::from_name(role) {
        if let Err(e) = crate::heartbeat::attach(args.run_id, r) {
            eprintln!("rigloop-{role}: warning: no heartbeat: {e}");
        }
    }
    match body(&args) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            let message = e.to_string();
            eprintln!("rigloop-{role}: {message}");
            report(&args, &message, crate::lost_blocks(&e));
            std::process::ExitCode::from(exit_code(&e))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_plant_owns_a_cpu_and_a_realtime_estimator_gets_the_others() {
        assert_eq!(cpus_for(&[0], SpinRole::Plant, true), None);
        assert_eq!(cpus_for(&[], SpinRole::Estimator, false), None);
        assert_eq!(cpus_for(&[0, 1], SpinRole::Plant, false), Some(vec![1]));
        assert_eq!(cpus_for(&[0, 1], SpinRole::Estimator, false), Some(vec![0]));
        assert_eq!(cpus_for(&[0, 1], SpinRole::Plant, true), Some(vec![1]));
        assert_eq!(cpus_for(&[0, 1], SpinRole::Estimator, true), Some(vec![0]));
        assert_eq!(cpus_for(&[2, 3, 5, 7], SpinRole::Estimator, false), Some(vec![5]));
        assert_eq!(cpus_for(&[2, 3, 5, 7], SpinRole::Estimator, true), Some(vec![2, 3, 5]));
        for realtime in [false, true] {
            let plant = cpus_for(&[2, 3, 5, 7], SpinRole::Plant, realtime).unwrap();
            let est = cpus_for(&[2, 3, 5, 7], SpinRole::Estimator, realtime).unwrap();
            assert!(plant.iter().all(|c| !est.contains(c)), "never the plant's CPU");
        }
    }
}
