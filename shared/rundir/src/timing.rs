//! The timing figures of a pipeline run: percentiles per histogram (the summary's `timing`
//! entries) and the recorder's report to the supervisor (`pipeline/timing.json`).
//!
//! [`TimingStats`] is rigloop's one percentile type: the summary's `timing` entries, the soak's
//! `drive_latency` and the rows of `bench latency` (flattened beside transport, touch and size)
//! are all this struct, so their field names (`count`, `p50_ns`, `p99_ns`, `p999_ns`, `max_ns`)
//! are one contract.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Percentiles of one timing histogram, nanoseconds.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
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

    /// The percentiles of a histogram that recorded anything; `None` for an empty one (whose
    /// percentiles would read as zeros).
    pub fn of_recorded(h: &hdrhistogram::Histogram<u64>) -> Option<TimingStats> {
        (!h.is_empty()).then(|| TimingStats::of(h))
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
