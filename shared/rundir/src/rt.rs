//! What real-time hardening the plant and the estimator were granted (`rigloop run --rt`): each
//! process leaves `pipeline/rt-<role>.json`, the supervisor merges them into the summary's `rt`
//! object (`docs/cli.md`).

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
        }
    }
}

impl RunDir {
    /// `pipeline/rt-<role>.json`: what the process `role` was granted.
    pub fn rt_grant_json(&self, role: &str) -> PathBuf {
        self.pipeline_dir().join(format!("rt-{role}.json"))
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
