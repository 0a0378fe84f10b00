//! The options of `rigloop run` that shape the pipeline (the scenario options are
//! [`ScenarioArgs`](crate::load::ScenarioArgs)).

use rigloop_launch::{FaultSpec, Mode, WaitMode};
use std::path::PathBuf;

/// Pipeline options of `rigloop run`.
#[derive(Debug, Clone, clap::Args)]
pub struct PipelineArgs {
    /// free: lock-step, one block in flight; paced: blocks on an absolute real-time schedule.
    #[arg(long, value_enum, default_value_t = Mode::Free)]
    pub mode: Mode,
    /// Paced mode: multiple of real time (block period = block * dt / pace).
    #[arg(long, default_value_t = 1.0)]
    pub pace: f64,
    /// spin: busy polling (plant and estimator only); event: iceoryx2 events and WaitSet.
    #[arg(long, value_enum, default_value_t = WaitMode::Spin)]
    pub wait: WaitMode,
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

/// `--inject SPEC`, its error the spec's own sentence.
pub fn parse_fault(s: &str) -> Result<FaultSpec, String> {
    s.parse::<FaultSpec>().map_err(|e| e.to_string())
}
