//! One campaign of a soak: started as a child `rigloop run --json` in its own process group
//! ([`start`]), and judged when it ends from what it printed ([`CampaignOutput`], the run's
//! summary or its error object) into a [`CampaignEnd`]: its outcome, digest check, faults, lost
//! blocks, deadline misses and drive latency.

use super::reference::{last_line, Reference};
use super::SoakArgs;
use crate::error::CliError;
use rigloop_launch::FaultSpec;
use rigloop_rundir::TimingStats;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Instant;

/// The highest `VmHWM` and open-file count of one process name within a campaign.
#[derive(Debug, Clone, Copy, Default)]
pub struct Peak {
    /// Largest `VmHWM` seen, KiB.
    pub hwm_kib: u64,
    /// Most open files seen.
    pub open_files: u64,
}

/// A campaign that is running.
pub struct Running {
    /// Its number in the soak, from 0.
    pub index: u64,
    /// Its scenario's index in the soak's references.
    pub scenario: usize,
    /// Its run id (names its shared-memory files).
    pub run_id: u64,
    /// The `rigloop run` process (leader of its process group).
    pub child: Child,
    /// When it started, seconds after the soak's clock started.
    pub start_s: f64,
    /// When it started.
    pub started: Instant,
    /// Its run directory.
    pub run_dir: PathBuf,
    /// Its captured stdout (the `--json` object).
    pub stdout: PathBuf,
    /// Its captured stderr.
    pub stderr: PathBuf,
    /// The faults passed as `--inject`.
    pub faults: Vec<FaultSpec>,
    /// Per process name, its peaks while this campaign ran.
    pub peaks: BTreeMap<&'static str, Peak>,
    /// When it was asked to stop (signal forwarded or timed out), and whether by its timeout.
    pub stop_sent: Option<(Instant, bool)>,
    /// Whether its process group was killed.
    pub killed: bool,
}

/// Starts campaign `index` of scenario `r` (index `scenario` of the references) as
/// `rigloop run --json` in its own process group, its output under `campaigns_dir`; `start_s`
/// is the soak's clock now.
#[allow(clippy::too_many_arguments)]
pub fn start(
    exe: &Path,
    args: &SoakArgs,
    campaigns_dir: &Path,
    index: u64,
    scenario: usize,
    r: &Reference,
    faults: Vec<FaultSpec>,
    start_s: f64,
) -> Result<Running, CliError> {
    use std::os::unix::process::CommandExt as _;
    let run_id = rigloop_runtime::RunIpc::fresh_run_id();
    let stem = format!("{index:06}-{}", r.name);
    let run_dir = campaigns_dir.join(&stem);
    let stdout = campaigns_dir.join(format!("{stem}.json"));
    let stderr = campaigns_dir.join(format!("{stem}.stderr"));
    let file = |p: &Path| {
        std::fs::File::create(p).map_err(|e| CliError::runtime(format!("{}: cannot create: {e}", p.display())))
    };
    let mut cmd = Command::new(exe);
    cmd.args(["run", "--scenario", &r.name, "--json", "--quiet", "--mode", &args.mode, "--wait", &args.wait])
        .arg("--run-id")
        .arg(format!("{run_id:016x}"))
        .arg("--out")
        .arg(&run_dir);
    if let Some(p) = args.pace {
        cmd.arg("--pace").arg(p.to_string());
    }
    for f in &faults {
        cmd.arg("--inject").arg(f.to_string());
    }
    cmd.args(&args.run_arg);
    let child = cmd
        .stdin(Stdio::null())
        .stdout(file(&stdout)?)
        .stderr(file(&stderr)?)
        .process_group(0)
        .spawn()
        .map_err(|e| CliError::runtime(format!("cannot start {} run: {e}", exe.display())))?;
    Ok(Running {
        index,
        scenario,
        run_id,
        child,
        start_s,
        started: Instant::now(),
        run_dir,
        stdout,
        stderr,
        faults,
        peaks: BTreeMap::new(),
        stop_sent: None,
        killed: false,
    })
}

/// Sends `sig` to process `pid` (a campaign this soak started).
pub fn signal(pid: i32, sig: i32) {
    // SAFETY: kill(2) of a child process of this soak.
    unsafe {
        libc::kill(pid, sig);
    }
}

/// Kills the process group of a campaign (one this soak created).
pub fn kill_group(pid: i32) {
    // SAFETY: killpg of the process group this soak created for the campaign.
    unsafe {
        libc::killpg(pid, libc::SIGKILL);
    }
}

/// How a campaign ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// It finished (converged or not) with a summary.
    Ok,
    /// It failed, timed out or printed no summary.
    Failed,
    /// The soak's stop signal ended it.
    Interrupted,
}

impl Outcome {
    /// The `outcome` column's spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            Outcome::Ok => "ok",
            Outcome::Failed => "failed",
            Outcome::Interrupted => "interrupted",
        }
    }
}

/// One entry of a summary's `faults` list, the fields the soak counts.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(default)]
pub struct FaultEntry {
    /// The fault fired.
    pub injected: bool,
    /// The run recovered from it.
    pub recovered: bool,
    /// How long the supervisor took to notice it.
    pub detected_after_ms: Option<f64>,
}

/// What a campaign printed on stdout: the run's summary, or on failure its `--json` error
/// object (`status`, `exit_code`, `message`, and `lost_blocks` when a sequence gap ended it).
/// Only the fields the soak reads; anything else is ignored.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(default)]
pub struct CampaignOutput {
    /// The run's status (`converged`, `interrupted`, `error`...).
    pub status: Option<String>,
    /// The failure's sentence.
    pub message: Option<String>,
    /// The final drive's digest (summaries only).
    pub drive_digest: Option<String>,
    /// Iterations run.
    pub iterations: Option<u64>,
    /// Drive blocks late for the rig (paced runs).
    pub deadline_misses: Option<u64>,
    /// Blocks lost in transit (a sequence gap's `got - expected`).
    pub lost_blocks: Option<u64>,
    /// The faults that fired.
    pub faults: Vec<FaultEntry>,
    /// The run's timing percentiles by histogram name.
    pub timing: BTreeMap<String, TimingStats>,
}

impl CampaignOutput {
    /// Reads a captured stdout; a missing or unreadable one is an empty output.
    pub fn read(path: &Path) -> CampaignOutput {
        std::fs::read(path).ok().and_then(|b| serde_json::from_slice(&b).ok()).unwrap_or_default()
    }

    /// Blocks this campaign lost: the output's typed `lost_blocks` field (the error object of a
    /// run a sequence gap ended), 0 without one. The sentence is never parsed.
    pub fn lost_blocks(&self) -> u64 {
        self.lost_blocks.unwrap_or(0)
    }

    /// Faults injected and recovered, and the slowest detection.
    pub fn fault_counts(&self) -> FaultCounts {
        let mut c = FaultCounts::default();
        for f in &self.faults {
            if f.injected {
                c.injected += 1;
                c.recovered += u64::from(f.recovered);
            }
            if let Some(ms) = f.detected_after_ms {
                c.detected_after_ms_max = Some(c.detected_after_ms_max.map_or(ms, |m| m.max(ms)));
            }
        }
        c
    }
}

/// What a campaign's summary says about its faults.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FaultCounts {
    /// Entries of `faults` with `injected` true.
    pub injected: u64,
    /// Of those, entries with `recovered` true.
    pub recovered: u64,
    /// The largest `detected_after_ms` of any entry.
    pub detected_after_ms_max: Option<f64>,
}

/// How a campaign ended and what it measured.
#[derive(Debug, Clone)]
pub struct CampaignEnd {
    /// Ok, failed or interrupted.
    pub outcome: Outcome,
    /// Its status as it reported it (empty without output).
    pub status: String,
    /// Iterations run.
    pub iterations: Option<u64>,
    /// Whether its digest is the fault-free one (finished campaigns only).
    pub digest_ok: Option<bool>,
    /// Faults injected and recovered (finished campaigns only).
    pub faults: FaultCounts,
    /// Blocks lost.
    pub lost_blocks: u64,
    /// Deadline misses (finished campaigns only).
    pub deadline_misses: u64,
    /// Why it is not clean (empty when it is).
    pub error: String,
}

impl CampaignEnd {
    /// Judges a campaign that exited with `code` and printed `out`: `timed_out` it was stopped
    /// by its timeout, `stopping` the soak is stopping on a signal, `stderr` its captured stderr
    /// (the sentence of a failure without output), `reference` its scenario's fault-free run.
    pub fn judge(
        out: &CampaignOutput,
        code: i32,
        timed_out: bool,
        stopping: bool,
        stderr: &[u8],
        reference: &Reference,
    ) -> CampaignEnd {
        let status = out.status.clone().unwrap_or_default();
        let (outcome, error) = if timed_out {
            (Outcome::Failed, "timed out (--campaign-timeout)".to_string())
        } else if stopping && (matches!(code, 130 | 143) || status == "interrupted") {
            (Outcome::Interrupted, String::new())
        } else if out.drive_digest.is_some() && matches!(code, 0 | 1) {
            (Outcome::Ok, String::new())
        } else {
            (Outcome::Failed, out.message.clone().unwrap_or_else(|| last_line(stderr)))
        };
        let mut end = CampaignEnd {
            outcome,
            status,
            iterations: out.iterations,
            digest_ok: None,
            faults: FaultCounts::default(),
            lost_blocks: out.lost_blocks(),
            deadline_misses: 0,
            error,
        };
        if outcome == Outcome::Ok {
            let digest = out.drive_digest.as_deref().unwrap_or("");
            let ok = digest == reference.digest;
            end.digest_ok = Some(ok);
            if !ok {
                end.error = format!("drive digest {digest} differs from the fault-free {}", reference.digest);
            }
            end.deadline_misses = out.deadline_misses.unwrap_or(0);
            end.faults = out.fault_counts();
        }
        end
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn output(v: serde_json::Value) -> CampaignOutput {
        serde_json::from_value(v).expect("a campaign output")
    }

    fn reference() -> Reference {
        Reference { name: "s".into(), digest: "abc".into(), iterations: 3, blocks_per_cycle: 4 }
    }

    #[test]
    fn lost_blocks_come_from_the_typed_field_only() {
        let gap = "sequence gap on service rl00_resp: expected block 7, got 9";
        let failed = output(json!({"status": "error", "exit_code": 3, "message": gap, "lost_blocks": 2}));
        assert_eq!(failed.lost_blocks(), 2);
        // the field, not the sentence, is what counts: a sentence that names another gap does not
        assert_eq!(output(json!({"status": "error", "message": gap, "lost_blocks": 5})).lost_blocks(), 5);
        assert_eq!(output(json!({"status": "error", "message": gap})).lost_blocks(), 0, "no field, no parsing");
        assert_eq!(output(json!({"message": "the rigloop-plant process was killed by signal 9"})).lost_blocks(), 0);
        assert_eq!(output(json!({"status": "converged", "lost_blocks": 0})).lost_blocks(), 0);
        // judged like the soak judges it: a failed campaign keeps its lost blocks
        let e = CampaignEnd::judge(&failed, 3, false, false, b"", &reference());
        assert_eq!((e.outcome, e.lost_blocks, e.error.as_str()), (Outcome::Failed, 2, gap));
    }

    #[test]
    fn faults_of_a_summary() {
        assert_eq!(output(json!({"status": "converged"})).fault_counts(), FaultCounts::default());
        let s = output(json!({"faults": [
            {"process": "plant", "kind": "kill", "cycle": 0, "block": 1, "injected": true, "recovered": true, "detected_after_ms": 12.5},
            {"process": "estimator", "kind": "stall", "cycle": 2, "block": 0, "injected": true, "recovered": false, "detected_after_ms": 250},
            {"process": "recorder", "kind": "kill", "cycle": 9, "block": 0, "injected": false, "recovered": false, "detected_after_ms": null},
        ]}));
        assert_eq!(s.fault_counts(), FaultCounts { injected: 2, recovered: 1, detected_after_ms_max: Some(250.0) });
    }

    #[test]
    fn campaigns_are_judged_by_exit_code_output_and_digest() {
        let r = reference();
        let ok = output(json!({"status": "converged", "drive_digest": "abc", "iterations": 3}));
        let e = CampaignEnd::judge(&ok, 0, false, false, b"", &r);
        assert_eq!((e.outcome, e.digest_ok, e.error.as_str()), (Outcome::Ok, Some(true), ""));
        let other = output(json!({"status": "converged", "drive_digest": "abd"}));
        let e = CampaignEnd::judge(&other, 0, false, false, b"", &r);
        assert_eq!((e.outcome, e.digest_ok), (Outcome::Ok, Some(false)));
        assert!(e.error.contains("differs from the fault-free abc"), "{}", e.error);
        let e = CampaignEnd::judge(&ok, 0, true, false, b"", &r);
        assert_eq!((e.outcome, e.error.as_str()), (Outcome::Failed, "timed out (--campaign-timeout)"));
        let e = CampaignEnd::judge(&CampaignOutput::default(), 3, false, false, b"x\nit broke\n\n", &r);
        assert_eq!((e.outcome, e.error.as_str()), (Outcome::Failed, "it broke"));
        let e = CampaignEnd::judge(&CampaignOutput::default(), 143, false, true, b"", &r);
        assert_eq!(e.outcome, Outcome::Interrupted);
        // a stop signal does not excuse a campaign that failed on its own
        let e = CampaignEnd::judge(&CampaignOutput::default(), 3, false, true, b"boom", &r);
        assert_eq!(e.outcome, Outcome::Failed);
    }
}
