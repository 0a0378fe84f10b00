//! The timing figures of a pipeline run: percentiles per histogram (the summary's `timing`
//! entries) and the recorder's report to the supervisor (`pipeline/timing.json`).

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Percentiles of one timing histogram, nanoseconds.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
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

impl TimingStats {
    /// The percentiles of a histogram of nanoseconds (the recorder's and the remote bridge's).
    pub fn of(h: &hdrhistogram::Histogram<u64>) -> TimingStats {
        TimingStats {
            count: h.len(),
            p50_ns: h.value_at_quantile(0.5),
            p99_ns: h.value_at_quantile(0.99),
            p999_ns: h.value_at_quantile(0.999),
            max_ns: h.max(),
        }
    }
}

/// What the recorder leaves for the supervisor in `pipeline/timing.json`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct TimingReport {
    /// Histograms of the run's mode by name.
    pub timing: BTreeMap<String, TimingStats>,
    /// Drive blocks late for the rig (paced mode only).
    pub deadline_misses: Option<u64>,
}

impl crate::RunDir {
    /// Writes the recorder's timing report.
    pub fn write_timing(&self, report: &TimingReport) -> crate::Result<()> {
        crate::write_json(&self.timing_json(), report)
    }

    /// Reads the recorder's timing report.
    pub fn read_timing(&self) -> crate::Result<TimingReport> {
        crate::read_json(&self.timing_json())
    }
}
