//! The faults of a run as the summary records them (`faults` in `summary.json`), the restarts
//! they cost each process, and the sentence that ends a run when a fault is one too many.

use super::children::{describe, Child, Failure};
use crate::error::CliError;
use rigloop_launch::{FaultAction, FaultSpec, Role};
use rigloop_rundir::{FaultRecord, ProcessError, RunDir};
use rigloop_runtime::heartbeat::Heartbeat;

/// Restarts allowed per process after faults; one more fault of that process ends the run.
pub const MAX_RESTARTS: u32 = 3;

/// The faults seen so far and what they cost.
pub struct FaultLog<'a> {
    /// The `--inject` specs, in command-line order (the markers name them by index).
    specs: &'a [FaultSpec],
    /// The faults, in the order they were seen.
    pub faults: Vec<FaultRecord>,
    /// Restarts so far, per role.
    restarts: [u32; 3],
    /// Specs whose fault is in `faults` already.
    accounted: Vec<bool>,
    /// Timing records the stricken generations took with them.
    pub lost_timing: u64,
    /// No notice of restarts on stderr.
    quiet: bool,
    /// What `rigloop run --resume DIR` needs besides the directory to go on as the campaign was
    /// launched (` --rig LOCATOR --auth FILE`), for the advice of a stopped run.
    pub resume_options: String,
}

/// Where a failed generation leaves the run.
pub enum Verdict {
    /// Restart the processes from the estimator's checkpoint.
    Restart,
    /// Stop the run with this error.
    Stop(CliError),
}

impl<'a> FaultLog<'a> {
    /// No faults yet.
    pub fn new(specs: &'a [FaultSpec], quiet: bool) -> FaultLog<'a> {
        let accounted = vec![false; specs.len()];
        FaultLog {
            specs,
            faults: Vec::new(),
            restarts: [0; 3],
            accounted,
            lost_timing: 0,
            quiet,
            resume_options: String::new(),
        }
    }

    /// Books failure `f` of child `c` in the generation started at `since_ns` and decides:
    /// a process that failed on bad input (exit 2), a remote campaign (its failures are mostly
    /// the link's, which a restart would meet again; `--resume` goes on once the rig host is
    /// back) or a process past [`MAX_RESTARTS`] stops the run, with the sentence its failure
    /// left in the run directory (`error`) and the blocks a sequence gap lost; anything else
    /// restarts it.
    #[allow(clippy::too_many_arguments)]
    pub fn failed(
        &mut self,
        c: &Child,
        f: &Failure,
        heartbeat: &Heartbeat,
        dir: &RunDir,
        since_ns: u64,
        remote: bool,
        error: Option<ProcessError>,
    ) -> Verdict {
        let status = c.status.unwrap_or(0);
        let mut fault = self.record(c, f, status, heartbeat, dir, since_ns);
        self.lost_timing += heartbeat.records(Role::Plant) + heartbeat.records(Role::Estimator);
        let restarted = &mut self.restarts[c.role.index()];
        *restarted += 1;
        let bad_input = !f.stalled && libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 2;
        let what = if f.stalled { "stopped answering".to_string() } else { describe(status) };
        if bad_input || remote || *restarted > MAX_RESTARTS {
            let resume = format!(
                "`rigloop run --resume {}{}` goes on from the last checkpoint",
                dir.path().display(),
                self.resume_options
            );
            let name = c.name;
            let lost_blocks = error.as_ref().and_then(|e| e.lost_blocks);
            let message = match (bad_input, error.map(|e| e.message)) {
                (true, Some(e)) => format!("the {name} process failed: {e}"),
                (true, None) => format!("the {name} process {what}; the run was stopped"),
                (false, e) => {
                    let restarts = if remote { String::new() } else { format!(" after {MAX_RESTARTS} restarts") };
                    let e = e.map(|e| format!(" ({e})")).unwrap_or_default();
                    format!(
                        "the {name} process {what} at cycle {}{restarts}{e}; the run was stopped ({resume})",
                        fault.cycle
                    )
                }
            };
            return Verdict::Stop(CliError { lost_blocks, ..CliError::new(if bad_input { 2 } else { 3 }, message) });
        }
        fault.recovered = true;
        if !self.quiet {
            eprintln!(
                "rigloop: the {} process {what} at cycle {}; restarting the processes from the last checkpoint",
                c.name, fault.cycle
            );
        }
        self.faults.push(fault);
        self.restart_ended_pending(dir, since_ns, f.noticed_ns);
        Verdict::Restart
    }

    /// Faults injected in the generation started at `since_ns` that had not shown yet (a
    /// recorder stalled shortly before the estimator was killed): the restart ended them too, so
    /// they count as seen and recovered, at the moment the generation's failure was noticed.
    fn restart_ended_pending(&mut self, dir: &RunDir, since_ns: u64, noticed_ns: u64) {
        for m in rigloop_runtime::inject::fired(dir.path(), self.specs.len()) {
            if self.accounted[m.index] || m.at_ns < since_ns {
                continue;
            }
            self.accounted[m.index] = true;
            let spec = &self.specs[m.index];
            self.restarts[spec.target.index()] += 1;
            self.faults.push(FaultRecord {
                process: spec.target.as_str().to_string(),
                kind: match spec.action {
                    FaultAction::Kill => "killed",
                    FaultAction::Stall => "stalled",
                }
                .to_string(),
                cycle: m.cycle,
                block: Some(m.block),
                injected: true,
                recovered: true,
                detected_after_ms: noticed_ns.saturating_sub(m.at_ns) as f64 / 1e6,
            });
        }
    }

    /// The summary's record of fault `f` of child `c`: injected when a marker of a spec aimed
    /// at that process was left by the generation started at `since_ns` (the point then comes
    /// from the marker), else placed at the estimator's current cycle.
    fn record(
        &mut self,
        c: &Child,
        f: &Failure,
        status: libc::c_int,
        heartbeat: &Heartbeat,
        dir: &RunDir,
        since_ns: u64,
    ) -> FaultRecord {
        let kind = if f.stalled {
            "stalled"
        } else if libc::WIFSIGNALED(status) {
            "killed"
        } else {
            "exited"
        };
        let marker = rigloop_runtime::inject::fired(dir.path(), self.specs.len())
            .into_iter()
            .find(|m| !self.accounted[m.index] && m.at_ns >= since_ns && self.specs[m.index].target == c.role);
        let mut record = FaultRecord {
            process: c.role.as_str().to_string(),
            kind: kind.to_string(),
            cycle: 0,
            block: None,
            injected: false,
            recovered: false,
            detected_after_ms: f.silent.as_secs_f64() * 1e3,
        };
        match marker {
            Some(m) => {
                self.accounted[m.index] = true;
                record.cycle = m.cycle;
                record.block = Some(m.block);
                record.injected = true;
                record.detected_after_ms = f.noticed_ns.saturating_sub(m.at_ns) as f64 / 1e6;
            }
            None => {
                // identification counts as cycle 0
                record.cycle = match heartbeat.position(Role::Estimator) {
                    Some((phase, cycle)) if phase == rigloop_rig::Phase::Iteration as u32 => cycle,
                    _ => 0,
                };
            }
        }
        record
    }

    /// A warning for each `--inject` spec that never fired.
    pub fn never_fired(&self, dir: &RunDir) -> Vec<String> {
        let fired = rigloop_runtime::inject::fired(dir.path(), self.specs.len());
        self.specs
            .iter()
            .enumerate()
            .filter(|(i, _)| !fired.iter().any(|f| f.index == *i))
            .map(|(_, spec)| format!("--inject {spec} never fired: the campaign did not reach that point"))
            .collect()
    }
}
