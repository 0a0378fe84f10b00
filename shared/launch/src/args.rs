//! The command line the supervisor (`rigloop run`) gives every pipeline process:
//! `--run-id HEX --run-dir DIR --mode free|paced --pace X --wait spin|event [--quiet]
//! [--skip-sequence N] [--rt-priority P] [--inject SPEC]...`. One type writes it ([`ProcessArgs::to_args`]) and reads it
//! ([`ProcessArgs::parse`]), so the two sides cannot drift apart.

use std::path::PathBuf;

/// Scheduling mode of the pipeline (`docs/protocol.md`). Spelled `free` and `paced` on every
/// command line and in the rig host's campaign settings.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// Lock-step, one block in flight, as fast as blocks come.
    Free,
    /// Absolute schedule at `pace` times real time, the estimator a few blocks ahead.
    Paced,
}

impl Mode {
    /// Every mode, in the order the command line lists them.
    pub const ALL: [Mode; 2] = [Mode::Free, Mode::Paced];

    /// The command-line spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            Mode::Free => "free",
            Mode::Paced => "paced",
        }
    }

    /// The pace that sets the block schedule: `pace` in paced mode, none in free mode.
    pub fn pace(self, pace: f64) -> Option<f64> {
        (self == Mode::Paced).then_some(pace)
    }
}

/// How a receiver waits for the next block. Spelled `spin` and `event`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum WaitMode {
    /// Busy poll, yielding after a few µs and blocking on the service's event after 200 µs
    /// without a block: lowest latency while blocks flow. Only the plant and the estimator spin.
    Spin,
    /// Block on the iceoryx2 event the publisher raises after every block.
    Event,
}

impl WaitMode {
    /// Every wait, in the order the command line lists them.
    pub const ALL: [WaitMode; 2] = [WaitMode::Spin, WaitMode::Event];

    /// The command-line spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            WaitMode::Spin => "spin",
            WaitMode::Event => "event",
        }
    }
}

impl std::fmt::Display for Mode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::fmt::Display for WaitMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The value of `all` spelled `text`, if any.
fn spelled<T: Copy>(all: &[T], text: &str, spelling: impl Fn(T) -> &'static str) -> Option<T> {
    all.iter().copied().find(|v| spelling(*v) == text)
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
    /// Fault injection for tests: the publishers of this process skip this sequence number, so
    /// the receiver must report a gap.
    pub skip_sequence: Option<u64>,
    /// Real-time hardening (`rigloop run --rt`): the plant and the estimator lock their memory
    /// and ask for `SCHED_FIFO` at this priority.
    pub rt_priority: Option<i32>,
    /// Fault injection (`rigloop run --inject`): the specs in command-line order; spec `i` fires
    /// once per run, also across restarts (the estimator fires them, `rigloop_runtime::inject`).
    pub inject: Vec<crate::FaultSpec>,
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
            self.wait.as_str().into(),
        ];
        if self.quiet {
            v.push("--quiet".into());
        }
        if let Some(s) = self.skip_sequence {
            v.push("--skip-sequence".into());
            v.push(s.to_string());
        }
        if let Some(p) = self.rt_priority {
            v.push("--rt-priority".into());
            v.push(p.to_string());
        }
        for f in &self.inject {
            v.push("--inject".into());
            v.push(f.to_string());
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
        let mut skip_sequence = None;
        let mut rt_priority = None;
        let mut inject = Vec::new();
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
                    mode = spelled(&Mode::ALL, v, Mode::as_str)
                        .ok_or_else(|| bad(format!("--mode {v} is not free or paced")))?
                }
                "--pace" => {
                    pace = v
                        .parse()
                        .ok()
                        .filter(|p: &f64| p.is_finite() && *p > 0.0)
                        .ok_or_else(|| bad(format!("--pace {v} is not a positive number")))?
                }
                "--wait" => {
                    wait = spelled(&WaitMode::ALL, v, WaitMode::as_str)
                        .ok_or_else(|| bad(format!("--wait {v} is not spin or event")))?
                }
                "--skip-sequence" => {
                    skip_sequence =
                        Some(v.parse().map_err(|_| bad(format!("--skip-sequence {v} is not a block number")))?)
                }
                "--rt-priority" => {
                    rt_priority = Some(
                        v.parse()
                            .ok()
                            .filter(|p| (1..=99).contains(p))
                            .ok_or_else(|| bad(format!("--rt-priority {v} is not a priority from 1 to 99")))?,
                    )
                }
                "--inject" => inject.push(v.parse().map_err(|e: crate::FaultSpecError| bad(e.to_string()))?),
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
            skip_sequence,
            rt_priority,
            inject,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arguments_round_trip() {
        let a = ProcessArgs {
            run_id: 0xdead_beef_0000_0001,
            run_dir: PathBuf::from("/tmp/run dir"),
            mode: Mode::Paced,
            pace: 2.5,
            wait: WaitMode::Event,
            quiet: true,
            skip_sequence: Some(7),
            rt_priority: Some(80),
            inject: vec!["kill-plant@cycle=2,block=1".parse().unwrap(), "stall-recorder@cycle=0".parse().unwrap()],
        };
        assert_eq!(ProcessArgs::parse(&a.to_args()).unwrap(), a);
        assert!(ProcessArgs::parse(&["--run-id".into(), "xyz".into()]).is_err());
        assert!(ProcessArgs::parse(&["--run-dir".into(), "/x".into()]).is_err());
        let with = |opt: &str, v: &str| {
            let mut args = a.to_args();
            let i = args.iter().position(|x| x == opt).unwrap();
            args[i + 1] = v.into();
            ProcessArgs::parse(&args)
        };
        assert_eq!(with("--mode", "free").unwrap().mode, Mode::Free);
        assert_eq!(with("--wait", "spin").unwrap().wait, WaitMode::Spin);
        assert!(with("--mode", "fast").unwrap_err().to_string().contains("not free or paced"));
        assert!(with("--wait", "poll").unwrap_err().to_string().contains("not spin or event"));
    }

    #[test]
    fn modes_keep_their_spellings_in_settings() {
        assert_eq!(serde_json::to_string(&Mode::Paced).unwrap(), "\"paced\"");
        assert_eq!(serde_json::from_str::<WaitMode>("\"event\"").unwrap(), WaitMode::Event);
        assert_eq!(Mode::Paced.pace(2.0), Some(2.0));
        assert_eq!(Mode::Free.pace(2.0), None);
    }
}
