//! What real-time hardening the plant and the estimator were granted (`rigloop run --rt`): each
//! process leaves `pipeline/rt-<role>.json`, the supervisor merges them into the summary's `rt`
//! object (`docs/cli.md`). How every run's loops waited and what scheduling the kernel gave them
//! (with or without `--rt`) is the summary's `scheduling` object ([`SchedulingSummary`]).

use crate::{read_json, write_json, Result, RunDir};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// What one process (or, merged, the run) was granted, as the kernel reported it.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
pub struct RtGrant {
    /// Memory locked (`mlockall`).
    pub mlockall: bool,
    /// Running under `SCHED_FIFO`.
    pub sched_fifo: bool,
    /// The `SCHED_FIFO` priority, `null` without it.
    pub priority: Option<i32>,
}

/// The summary's `rt` object: the run's grant (true only when both processes got it) and the
/// priority that was asked for, plus each process's own grant.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Eq)]
pub struct RtSummary {
    /// Both plant and estimator locked their memory.
    pub mlockall: bool,
    /// Both run under `SCHED_FIFO`.
    pub sched_fifo: bool,
    /// The priority both run at (`null` unless `sched_fifo`).
    pub priority: Option<i32>,
    /// The priority requested.
    pub requested_priority: i32,
    /// The plant's grant.
    pub plant: RtGrant,
    /// The estimator's grant.
    pub estimator: RtGrant,
    /// How the loops waited, the scheduling each process ran with (policy, priority, CPUs) and
    /// the kernel's real-time bandwidth; also in the run directory's `scheduling.json`, with or
    /// without `--rt` (absent when the supervisor had no report).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scheduling: Option<SchedulingSummary>,
}

impl RtSummary {
    /// Merges the two processes' grants.
    pub fn merge(requested_priority: i32, plant: RtGrant, estimator: RtGrant) -> RtSummary {
        let sched_fifo = plant.sched_fifo && estimator.sched_fifo;
        RtSummary {
            mlockall: plant.mlockall && estimator.mlockall,
            sched_fifo,
            priority: if sched_fifo && plant.priority == estimator.priority { plant.priority } else { None },
            requested_priority,
            plant,
            estimator,
            scheduling: None,
        }
    }
}

/// How one process's block loop was scheduled and waited, as it read back from the kernel when
/// the loop started (after any real-time hardening).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Eq)]
pub struct ProcessScheduling {
    /// The scheduling policy: `SCHED_FIFO`, `SCHED_OTHER`, ...
    pub policy: String,
    /// Its priority (1-99 under `SCHED_FIFO`, 0 under `SCHED_OTHER`).
    pub priority: i32,
    /// The CPUs the process may run on (its affinity; one CPU when pinned).
    pub cpus: Vec<usize>,
    /// How the paced loop waited for each block's slot, e.g. `sleep-then-spin, margin 50 µs`
    /// (`null` when the process does not pace: the estimator, free mode).
    pub deadline_wait: Option<String>,
    /// How it waited for the peer's blocks, e.g. `spin up to 20 µs, then block on the event`.
    pub receive_wait: Option<String>,
}

/// The summary's `scheduling` object (`rigloop run`): how the loops waited, what the kernel
/// granted each process and the kernel's real-time bandwidth, under which `SCHED_FIFO` tasks that
/// never sleep are stopped for the rest of each period.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Eq)]
pub struct SchedulingSummary {
    /// In one line, how the run's loops waited (the plant's deadline wait and both receives).
    pub wait: String,
    /// `/proc/sys/kernel/sched_rt_runtime_us` (`-1`: no throttling; `null` when unreadable).
    pub sched_rt_runtime_us: Option<i64>,
    /// `/proc/sys/kernel/sched_rt_period_us` (`null` when unreadable).
    pub sched_rt_period_us: Option<i64>,
    /// The plant's scheduling (`null` when it did not report, e.g. a remote plant).
    pub plant: Option<ProcessScheduling>,
    /// The estimator's scheduling (`null` when it did not report).
    pub estimator: Option<ProcessScheduling>,
}

impl ProcessScheduling {
    /// E.g. `SCHED_FIFO 80 on CPU 1` or `SCHED_OTHER on CPUs 0,1`.
    pub fn granted(&self) -> String {
        let cpus: Vec<String> = self.cpus.iter().map(|c| c.to_string()).collect();
        let on = match cpus.len() {
            0 => String::new(),
            1 => format!(" on CPU {}", cpus[0]),
            _ => format!(" on CPUs {}", cpus.join(",")),
        };
        if self.priority > 0 {
            format!("{} {}{on}", self.policy, self.priority)
        } else {
            format!("{}{on}", self.policy)
        }
    }
}

impl SchedulingSummary {
    /// The one-line `wait` of a run from its processes' reports.
    pub fn describe_wait(plant: Option<&ProcessScheduling>, estimator: Option<&ProcessScheduling>) -> String {
        let mut parts = Vec::new();
        if let Some(p) = plant {
            if let Some(d) = &p.deadline_wait {
                parts.push(format!("plant slots: {d}"));
            }
            if let Some(r) = &p.receive_wait {
                parts.push(format!("plant receive: {r}"));
            }
        }
        if let Some(r) = estimator.and_then(|e| e.receive_wait.as_ref()) {
            parts.push(format!("estimator receive: {r}"));
        }
        if parts.is_empty() {
            "not reported".into()
        } else {
            parts.join("; ")
        }
    }

    /// The text summary's lines (without a trailing newline): the wait, each process's grant and
    /// the real-time bandwidth.
    pub fn text(&self) -> String {
        let grant = |p: &Option<ProcessScheduling>| p.as_ref().map_or("not reported".into(), |p| p.granted());
        let bw = match (self.sched_rt_runtime_us, self.sched_rt_period_us) {
            (Some(-1), _) => "no real-time throttling (sched_rt_runtime_us -1)".to_string(),
            (Some(r), Some(p)) => {
                format!("real-time bandwidth {r} of {p} µs (sched_rt_runtime_us / sched_rt_period_us)")
            }
            _ => "real-time bandwidth unreadable".to_string(),
        };
        format!(
            "wait: {}
scheduling: plant {}, estimator {}; {bw}",
            self.wait,
            grant(&self.plant),
            grant(&self.estimator)
        )
    }
}

impl RunDir {
    /// `pipeline/rt-<role>.json`: what the process `role` was granted.
    pub fn rt_grant_json(&self, role: &str) -> PathBuf {
        self.pipeline_dir().join(format!("rt-{role}.json"))
    }

    /// `scheduling.json`: the run's [`SchedulingSummary`], written by `rigloop run` with or
    /// without `--rt`.
    pub fn scheduling_json(&self) -> PathBuf {
        self.path().join("scheduling.json")
    }

    /// Writes `scheduling.json`.
    pub fn write_scheduling(&self, s: &SchedulingSummary) -> Result<()> {
        write_json(&self.scheduling_json(), s)
    }

    /// Reads `scheduling.json`.
    pub fn read_scheduling(&self) -> Result<SchedulingSummary> {
        read_json(&self.scheduling_json())
    }

    /// Leaves the grant of process `role` for the supervisor.
    pub fn write_rt_grant(&self, role: &str, grant: &RtGrant) -> Result<()> {
        write_json(&self.rt_grant_json(role), grant)
    }

    /// Reads the grant process `role` left.
    pub fn read_rt_grant(&self, role: &str) -> Result<RtGrant> {
        read_json(&self.rt_grant_json(role))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn merge_requires_both() {
        let yes = RtGrant { mlockall: true, sched_fifo: true, priority: Some(80) };
        let no = RtGrant::default();
        let m = RtSummary::merge(80, yes, yes);
        assert!(m.mlockall && m.sched_fifo && m.priority == Some(80));
        let m = RtSummary::merge(80, yes, no);
        assert!(!m.mlockall && !m.sched_fifo && m.priority.is_none());
    }

    #[test]
    fn scheduling_reads_in_words() {
        let plant = ProcessScheduling {
            policy: "SCHED_FIFO".into(),
            priority: 80,
            cpus: vec![1],
            deadline_wait: Some("sleep-then-spin, margin 50 µs".into()),
            receive_wait: Some("spin up to 20 µs, then block on the event".into()),
        };
        let estimator = ProcessScheduling {
            policy: "SCHED_OTHER".into(),
            priority: 0,
            cpus: vec![0, 1],
            deadline_wait: None,
            receive_wait: Some("block on the event".into()),
        };
        assert_eq!(plant.granted(), "SCHED_FIFO 80 on CPU 1");
        assert_eq!(estimator.granted(), "SCHED_OTHER on CPUs 0,1");
        let wait = SchedulingSummary::describe_wait(Some(&plant), Some(&estimator));
        assert!(wait.starts_with("plant slots: sleep-then-spin, margin 50 µs; "), "{wait}");
        assert!(wait.ends_with("estimator receive: block on the event"), "{wait}");
        assert_eq!(SchedulingSummary::describe_wait(None, None), "not reported");
        let s = SchedulingSummary {
            wait,
            sched_rt_runtime_us: Some(950_000),
            sched_rt_period_us: Some(1_000_000),
            plant: Some(plant),
            estimator: None,
        };
        let text = s.text();
        assert!(text.contains("plant SCHED_FIFO 80 on CPU 1, estimator not reported"), "{text}");
        assert!(text.contains("950000 of 1000000 µs"), "{text}");
        let back: SchedulingSummary = serde_json::from_str(&serde_json::to_string(&s).unwrap()).unwrap();
        assert_eq!(back, s);
        let tmp = tempfile::tempdir().unwrap();
        let dir = RunDir::new(tmp.path());
        dir.write_scheduling(&s).unwrap();
        assert_eq!(dir.read_scheduling().unwrap(), s);
        let none = SchedulingSummary { sched_rt_runtime_us: None, sched_rt_period_us: None, ..s };
        assert!(none.text().contains("unreadable"));
    }

    #[test]
    fn grant_round_trips_through_the_run_dir() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = RunDir::new(tmp.path());
        std::fs::create_dir_all(dir.pipeline_dir()).unwrap();
        let g = RtGrant { mlockall: true, sched_fifo: false, priority: None };
        dir.write_rt_grant("plant", &g).unwrap();
        assert_eq!(dir.read_rt_grant("plant").unwrap(), g);
        assert!(dir.read_rt_grant("estimator").is_err());
    }
}
