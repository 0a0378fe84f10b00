//! What one point or free-mode run measured, read from its run's summary JSON, and the report
//! of the whole sweep (the `--json` object).

use super::points::Point;
use rigloop_rundir::TimingStats;
use serde::Serialize;

/// The measured figures of one paced point.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct PointResult {
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// Block size, samples.
    pub block: u32,
    /// Block period, microseconds.
    pub period_us: f64,
    /// Run with `--rt`.
    pub rt: bool,
    /// What the kernel granted with `--rt` (the run summary's `rt` object; null without).
    pub rt_granted: serde_json::Value,
    /// How the point's loops waited, what scheduling the kernel granted (policy, priority,
    /// CPUs) and the real-time bandwidth: the run's `scheduling.json` (the summary's
    /// `rt.scheduling` with `--rt`); null when the run left none.
    pub scheduling: serde_json::Value,
    /// Samples per play.
    pub samples: u64,
    /// `paced_lateness`: processing start minus the block's slot.
    pub lateness: Option<TimingStats>,
    /// Drive blocks not queued at their slot.
    pub deadline_misses: Option<u64>,
    /// Misses over paced blocks (0 to 1).
    pub miss_ratio: Option<f64>,
    /// `drive_latency`: estimator publish to plant receipt (includes the time a block waits
    /// in the queue ahead of its slot, up to the estimator's lead of 4 blocks).
    pub drive_latency: Option<TimingStats>,
    /// The run's campaign status (`max-iterations` normally), `timed-out` or `failed`.
    pub status: String,
    /// The run's wall time, seconds.
    pub wall_s: f64,
}

/// The measured throughput of one free-mode run.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct FreeResult {
    /// Model preset.
    pub preset: String,
    /// Built-in scenario that ran it.
    pub scenario: String,
    /// The scenario's block size, samples.
    pub block: u32,
    /// Samples per play.
    pub samples: u64,
    /// Samples the plant integrated over all plays (drive blocks times block size).
    pub samples_played: u64,
    /// The run's wall time (process start, identification, corrections, run directory and
    /// plots included), seconds.
    pub wall_s: f64,
    /// `samples_played / wall_s`: what the whole loop sustains, setup and writing included.
    pub samples_per_s: f64,
    /// `drive_latency` of the run (pure transport in free mode).
    pub drive_latency: Option<TimingStats>,
    /// The run's campaign status.
    pub status: String,
}

/// Everything `bench pipeline` measured (the `--json` object).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct SweepReport {
    /// The sweep's scenario.
    pub scenario: String,
    /// Length of one play per paced point, seconds.
    pub duration_s: f64,
    /// The paced points.
    pub points: Vec<PointResult>,
    /// The free-mode throughput per preset.
    pub free: Vec<FreeResult>,
    /// The SVG plots written.
    pub plots: Vec<String>,
    /// Where the results were written.
    pub out: String,
}

fn stats(summary: &serde_json::Value, name: &str) -> Option<TimingStats> {
    serde_json::from_value(summary.get("timing")?.get(name)?.clone()).ok()
}

/// The figures of `point` from its run's summary JSON (`status` overrides the summary's, e.g.
/// `timed-out`).
pub fn point_from_summary(point: &Point, summary: &serde_json::Value, status: Option<&str>) -> PointResult {
    let lateness = stats(summary, "paced_lateness");
    let deadline_misses = summary.get("deadline_misses").and_then(|v| v.as_u64());
    let miss_ratio = match (&lateness, deadline_misses) {
        (Some(l), Some(m)) if l.count > 0 => Some(m as f64 / l.count as f64),
        _ => None,
    };
    PointResult {
        rate_hz: point.rate_hz,
        block: point.block,
        period_us: point.period_s() * 1e6,
        rt: point.rt,
        rt_granted: summary.get("rt").cloned().unwrap_or(serde_json::Value::Null),
        scheduling: summary.get("rt").and_then(|rt| rt.get("scheduling")).cloned().unwrap_or(serde_json::Value::Null),
        samples: point.samples,
        lateness,
        deadline_misses,
        miss_ratio,
        drive_latency: stats(summary, "drive_latency"),
        status: status
            .map(str::to_string)
            .or_else(|| summary.get("status").and_then(|s| s.as_str()).map(str::to_string))
            .unwrap_or_else(|| "failed".into()),
        wall_s: summary.get("wall_s").and_then(|v| v.as_f64()).unwrap_or(f64::NAN),
    }
}

/// The throughput of a free-mode run from its summary.
pub fn free_from_summary(preset: &str, scenario: &str, samples: u64, summary: &serde_json::Value) -> FreeResult {
    let drive_latency = stats(summary, "drive_latency");
    let block = summary_block(summary);
    let blocks = drive_latency.as_ref().map_or(0, |d| d.count);
    let samples_played = blocks * u64::from(block);
    let wall_s = summary.get("wall_s").and_then(|v| v.as_f64()).unwrap_or(f64::NAN);
    FreeResult {
        preset: preset.into(),
        scenario: scenario.into(),
        block,
        samples,
        samples_played,
        wall_s,
        samples_per_s: samples_played as f64 / wall_s,
        drive_latency,
        status: summary.get("status").and_then(|s| s.as_str()).unwrap_or("failed").into(),
    }
}

/// The block size a free-mode run used (the bench reads it back from the run directory's
/// scenario before the directory goes; 0 when unknown).
fn summary_block(summary: &serde_json::Value) -> u32 {
    summary.get("block").and_then(|b| b.as_u64()).unwrap_or(0) as u32
}
