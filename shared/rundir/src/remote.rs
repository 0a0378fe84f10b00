//! What a campaign with its rig on another host (`rigloop run --rig`) adds to the run: the
//! bridge's report in `pipeline/remote.json`, merged by the supervisor into `summary.json`
//! (`remote` and the `network_latency` timing histogram).

use crate::timing::TimingStats;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// The rig host and the clocks of the two hosts, as `summary.json` states them.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct RemoteSummary {
    /// The rig host's Zenoh locator (`tcp/ADDR:PORT`).
    pub rig: String,
    /// Estimated offset of the rig host's monotonic clock from the workstation's, ns
    /// (`rig clock - workstation clock`), from the round trip with the smallest delay.
    pub clock_offset_ns: i64,
    /// Half that smallest round trip, ns: the offset is right to within this bound.
    pub clock_offset_uncertainty_ns: u64,
    /// Round trips the offset was estimated from.
    pub clock_samples: u32,
    /// Blocks carried each way over the network.
    pub blocks: u64,
}

/// What the bridge leaves for the supervisor in `pipeline/remote.json`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct RemoteReport {
    /// The rig host and the clock offset.
    pub remote: RemoteSummary,
    /// One-way network latency of drive and response blocks (sent on one host, received on the
    /// other, corrected by the clock offset).
    pub network_latency: TimingStats,
}

impl crate::RunDir {
    /// `pipeline/remote.json`.
    pub fn remote_json(&self) -> PathBuf {
        self.pipeline_dir().join("remote.json")
    }

    /// Writes the bridge's report.
    pub fn write_remote(&self, report: &RemoteReport) -> crate::Result<()> {
        crate::write_json(&self.remote_json(), report)
    }

    /// Reads the bridge's report.
    pub fn read_remote(&self) -> crate::Result<RemoteReport> {
        crate::read_json(&self.remote_json())
    }
}
