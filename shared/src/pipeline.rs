//! What the supervisor (`rigloop run`) tells each pipeline process on its command line, and the
//! files it leaves for them in the run directory.
//!
//! Every process gets `--run-id HEX --run-dir DIR --mode free|paced --pace X --wait spin|event`
//! and optionally `--quiet`. The resolved scenario is `<run-dir>/scenario.toml`; a measured
//! target (if any) is `<run-dir>/pipeline/target.f64` (little-endian f64, model outputs
//! interleaved). Per-process results go to `<run-dir>/pipeline/`.

use crate::ipc::{BlockPublisher, IpcError, RunIpc, WaitMode};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// How long a receive waits before checking whether the peers are still alive.
pub const LIVENESS_PERIOD: Duration = Duration::from_millis(500);

/// How long the start-up handshake may take.
pub const HANDSHAKE_TIMEOUT: Duration = Duration::from_secs(20);

/// Blocks the estimator keeps in flight ahead of the plant in paced mode.
pub const PACED_AHEAD: usize = 4;

/// Scheduling mode of the pipeline (DESIGN 3).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Lock-step, one block in flight, as fast as blocks come.
    Free,
    /// Absolute schedule at `pace` times real time, the estimator a few blocks ahead.
    Paced,
}

impl Mode {
    /// The command-line spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            Mode::Free => "free",
            Mode::Paced => "paced",
        }
    }
}

/// Why a pipeline process's command line was refused.
#[derive(Debug, thiserror::Error)]
pub enum ArgsError {
    /// An option is unknown, lacks its value or has a bad value.
    #[error("bad command line for a pipeline process: {0} (these processes are started by `rigloop run`)")]
    Bad(String),
}

/// The options every pipeline process takes.
#[derive(Debug, Clone, PartialEq)]
pub struct ProcessArgs {
    /// The run's id (its iceoryx2 prefix and service names derive from it).
    pub run_id: u64,
    /// The run directory.
    pub run_dir: PathBuf,
    /// free or paced.
    pub mode: Mode,
    /// Paced mode: multiple of real time.
    pub pace: f64,
    /// How the plant and the estimator wait for blocks (the recorder always blocks).
    pub wait: WaitMode,
    /// No progress output.
    pub quiet: bool,
}

impl ProcessArgs {
    /// The command-line form, as [`ProcessArgs::parse`] reads it.
    pub fn to_args(&self) -> Vec<String> {
        let mut v = vec![
            "--run-id".into(),
            format!("{:016x}", self.run_id),
            "--run-dir".into(),
            self.run_dir.display().to_string(),
            "--mode".into(),
            self.mode.as_str().into(),
            "--pace".into(),
            format!("{}", self.pace),
            "--wait".into(),
            match self.wait {
                WaitMode::Spin => "spin".into(),
                WaitMode::Event => "event".into(),
            },
        ];
        if self.quiet {
            v.push("--quiet".into());
        }
        v
    }

    /// Parses the arguments after the program name.
    pub fn parse(args: &[String]) -> Result<Self, ArgsError> {
        let bad = |m: String| ArgsError::Bad(m);
        let mut run_id = None;
        let mut run_dir = None;
        let mut mode = Mode::Free;
        let mut pace = 1.0;
        let mut wait = WaitMode::Spin;
        let mut quiet = false;
        let mut it = args.iter();
        while let Some(a) = it.next() {
            if a == "--quiet" {
                quiet = true;
                continue;
            }
            let v = it.next().ok_or_else(|| bad(format!("{a} needs a value")))?;
            match a.as_str() {
                "--run-id" => {
                    run_id = Some(u64::from_str_radix(v, 16).map_err(|_| bad(format!("--run-id {v} is not hex")))?)
                }
                "--run-dir" => run_dir = Some(PathBuf::from(v)),
                "--mode" => {
                    mode = match v.as_str() {
                        "free" => Mode::Free,
                        "paced" => Mode::Paced,
                        _ => return Err(bad(format!("--mode {v} is not free or paced"))),
                    }
                }
                "--pace" => {
                    pace = v
                        .parse()
                        .ok()
                        .filter(|p: &f64| p.is_finite() && *p > 0.0)
                        .ok_or_else(|| bad(format!("--pace {v} is not a positive number")))?
                }
                "--wait" => {
                    wait = match v.as_str() {
                        "spin" => WaitMode::Spin,
                        "event" => WaitMode::Event,
                        _ => return Err(bad(format!("--wait {v} is not spin or event"))),
                    }
                }
                _ => return Err(bad(format!("unknown option {a}"))),
            }
        }
        Ok(Self {
            run_id: run_id.ok_or_else(|| bad("--run-id is missing".into()))?,
            run_dir: run_dir.ok_or_else(|| bad("--run-dir is missing".into()))?,
            mode,
            pace,
            wait,
            quiet,
        })
    }

    /// `<run-dir>/pipeline`, where the processes leave their results for the supervisor.
    pub fn pipeline_dir(&self) -> PathBuf {
        pipeline_dir(&self.run_dir)
    }
}

/// `<run_dir>/pipeline`.
pub fn pipeline_dir(run_dir: &Path) -> PathBuf {
    run_dir.join("pipeline")
}

/// The measured target file of a run directory.
pub fn target_file(run_dir: &Path) -> PathBuf {
    pipeline_dir(run_dir).join("target.f64")
}

/// Writes a measured target as little-endian f64.
pub fn write_f64_file(path: &Path, values: &[f64]) -> std::io::Result<()> {
    let mut bytes = Vec::with_capacity(values.len() * 8);
    for v in values {
        bytes.extend_from_slice(&v.to_le_bytes());
    }
    std::fs::write(path, bytes)
}

/// Reads a file written by [`write_f64_file`].
pub fn read_f64_file(path: &Path) -> std::io::Result<Vec<f64>> {
    let bytes = std::fs::read(path)?;
    if bytes.len() % 8 != 0 {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("{} bytes is not a whole number of f64 values", bytes.len()),
        ));
    }
    Ok(bytes.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes"))).collect())
}

/// Loads the resolved scenario and measured target a supervisor left in `run_dir`.
pub fn load_run_scenario(run_dir: &Path) -> Result<(crate::scenario::Scenario, Option<Vec<f64>>), String> {
    let path = run_dir.join("scenario.toml");
    let scenario = crate::scenario::Scenario::from_file(&path, &[]).map_err(|e| e.to_string())?;
    let tf = target_file(run_dir);
    let measured = if tf.exists() {
        Some(read_f64_file(&tf).map_err(|e| format!("{}: cannot read the measured target: {e}", tf.display()))?)
    } else {
        None
    };
    Ok((scenario, measured))
}

/// Ties this process's life to its parent (Linux `PR_SET_PDEATHSIG`): when the supervisor dies,
/// even by SIGKILL, the kernel sends this process SIGKILL. Returns false when the parent had
/// already gone.
pub fn die_with_parent() -> bool {
    let parent = unsafe { libc::getppid() };
    // SAFETY: prctl with PR_SET_PDEATHSIG takes a signal number; no pointers are involved.
    unsafe {
        libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL as libc::c_ulong);
    }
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

/// Waits until `count()` reaches `expected`, checking peer liveness meanwhile (start-up handshake).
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
        std::thread::sleep(Duration::from_micros(500));
    }
}

/// The sensor noise file of a run directory (standard deviation per output, written by the
/// estimator for `noise.on = "all"` before it opens any port, read by the plant).
pub fn sensor_noise_file(run_dir: &Path) -> PathBuf {
    pipeline_dir(run_dir).join("sensor_noise.f64")
}

/// Which spinning process asks for a core (see [`pin_for_spin`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SpinRole {
    /// The plant: the last allowed CPU.
    Plant,
    /// The estimator: the one before it.
    Estimator,
}

/// In spin mode, pins the plant and the estimator to two different CPUs of the allowed set.
///
/// Measured on the 2-core machine: unpinned, the scheduler often keeps both spinners on one core
/// for the first few hundred blocks, each spinning until its budget runs out before the other
/// can run, which put the median `drive_latency` of thesis-4dof-nl near 200 µs; pinned, the two
/// poll from separate cores. With fewer than two allowed CPUs nothing is pinned. Returns the CPU
/// chosen, if any.
pub fn pin_for_spin(role: SpinRole) -> Option<usize> {
    // SAFETY: cpu_set_t is plain data; sched_getaffinity/sched_setaffinity get its true size.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        if libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) != 0 {
            return None;
        }
        let allowed: Vec<usize> = (0..libc::CPU_SETSIZE as usize).filter(|&c| libc::CPU_ISSET(c, &set)).collect();
        if allowed.len() < 2 {
            return None;
        }
        let cpu = match role {
            SpinRole::Plant => allowed[allowed.len() - 1],
            SpinRole::Estimator => allowed[allowed.len() - 2],
        };
        let mut one: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(cpu, &mut one);
        (libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &one) == 0).then_some(cpu)
    }
}

/// Percentiles of one timing histogram, nanoseconds: the summary's `timing` entries, written by
/// the recorder and read by the supervisor.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize, PartialEq)]
pub struct TimingStats {
    /// Recorded values.
    pub count: u64,
    /// Median.
    pub p50_ns: u64,
    /// 99th percentile.
    pub p99_ns: u64,
    /// 99.9th percentile.
    pub p999_ns: u64,
    /// Largest value.
    pub max_ns: u64,
}

/// The `main` of a pipeline process: parses its arguments (exit 2 on bad ones), ties its life to
/// the supervisor, runs `body`, and on failure prints one sentence, leaves it in
/// `pipeline/<role>.error` for the supervisor to report, and exits with `exit_code(&error)`.
pub fn process_main<E: std::fmt::Display>(
    role: &str,
    body: impl FnOnce(&ProcessArgs) -> Result<(), E>,
    exit_code: impl FnOnce(&E) -> u8,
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
    match body(&args) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("rigloop-{role}: {e}");
            let _ = std::fs::write(args.pipeline_dir().join(format!("{role}.error")), e.to_string());
            std::process::ExitCode::from(exit_code(&e))
        }
    }
}
