//! The summary object (contract, `docs/cli.md`): printed by `--json`, written as
//! `summary.json`, identical in shape for `solo` and `run`.

use crate::timing::TimingStats;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;

/// The schema version of the summary object this rigloop writes.
pub const SCHEMA: u32 = 1;

/// This rigloop's version, as the summary states it.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// One history entry.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct HistoryEntry {
    /// Drive cycle number.
    pub iteration: u32,
    /// Error per channel, percent.
    #[serde(deserialize_with = "nan::vec")]
    pub error_pct: Vec<f64>,
    /// United error, percent.
    #[serde(deserialize_with = "nan::scalar")]
    pub united_error_pct: f64,
}

/// The summary of one campaign.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    /// rigloop's version.
    pub rigloop_version: String,
    /// Schema version of this object.
    pub schema: u32,
    /// converged | max-iterations | diverged | aborted | interrupted.
    pub status: String,
    /// The correction law asked for (`iteration.law`).
    pub law: String,
    /// The law that ran: `auto` with a declared structure runs `restoring-force`; null when no
    /// law was built (identification diverged) or in a summary written before this field.
    #[serde(default)]
    pub law_ran: Option<String>,
    /// True when status is converged.
    pub converged: bool,
    /// Drive cycles played after identification.
    pub iterations: u32,
    /// Tolerance, percent.
    pub tolerance_pct: f64,
    /// The tolerance per output channel, percent (`iteration.channel_tolerance_pct`), which
    /// decides convergence in place of `tolerance_pct` when the scenario sets it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub channel_tolerance_pct: Option<Vec<f64>>,
    /// per-channel | united.
    pub criterion: String,
    /// Iteration of the final drive.
    pub best_iteration: u32,
    /// Final drive's error per output channel, percent.
    #[serde(deserialize_with = "nan::vec")]
    pub error_pct: Vec<f64>,
    /// Final drive's united error, percent.
    #[serde(deserialize_with = "nan::scalar")]
    pub united_error_pct: f64,
    /// Against the noise-free target (simulated targets only).
    #[serde(deserialize_with = "nan::opt_vec")]
    pub clean_error_pct: Option<Vec<f64>>,
    /// Final drive against the true force (simulated targets only).
    #[serde(deserialize_with = "nan::opt_vec")]
    pub force_error_pct: Option<Vec<f64>>,
    /// Peak of the final drive over the true force's peak per input (simulated targets).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drive_peak_ratio: Option<Vec<f64>>,
    /// The noise floor the law estimated and stopped at, per output, percent (noise-aware
    /// laws, when it matters).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise_floor_pct: Option<Vec<f64>>,
    /// Per-iteration errors.
    pub history: Vec<HistoryEntry>,
    /// SHA-256 of the final drive (time order, channels interleaved, f64 little-endian).
    pub drive_digest: String,
    /// Wall time of the command, seconds.
    pub wall_s: f64,
    /// Processes that ran the campaign (1 for solo, 3 for run).
    pub processes: u32,
    /// The run directory.
    pub run_dir: String,
    /// Timing histograms (run only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub timing: Option<BTreeMap<String, TimingStats>>,
    /// Drive blocks late for the rig (run, paced mode only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub deadline_misses: Option<u64>,
    /// Which file column fed which output (measured targets only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_channels: Option<TargetChannels>,
    /// Why the drive limit stopped the campaign (status `aborted` only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub abort: Option<AbortSummary>,
    /// Everything the command line or scenario asked for that was not applied as written.
    #[serde(default)]
    pub warnings: Vec<String>,
    /// Real-time hardening granted (run with `--rt` only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rt: Option<crate::RtSummary>,
    /// Process faults the run saw (crashed, stalled, failed), injected or not, and whether the
    /// campaign recovered from each (`docs/reliability.md`); empty when none.
    #[serde(default)]
    pub faults: Vec<FaultRecord>,
    /// Timing records (drive and response blocks) that are not in the timing histograms because
    /// the processes that measured them were restarted after a fault (run only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lost_timing_samples: Option<u64>,
    /// The rig host and the clock offset (run with `--rig` only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub remote: Option<crate::RemoteSummary>,
    /// The final drive's durability figures and verdicts per output (`docs/durability.md`);
    /// absent when no drive was played or the figures could not be computed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub acceptance: Option<crate::AcceptanceSummary>,
    /// Why the iteration stopped, in words, when it was not the tolerance, the cycle budget or a
    /// guard: `[acceptance] stop` held, or the error stagnated (`iteration.stagnation_cycles`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    /// The final drive per input (`drive.drv`): its peak and RMS, so the summary says what the
    /// drive asks of the rig before anyone plays it; empty in a summary written before this
    /// field.
    #[serde(default)]
    pub drive: Vec<DriveChannelSummary>,
    /// The rig time the campaign used (seconds played, lead-in included): the cost a lab pays;
    /// absent in a summary written before this field.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rig_time: Option<RigTimeSummary>,
    /// Where the final drive's error against the true force lies, per input and frequency band
    /// (simulated targets only): what part of the force the drive did not recover, and where.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub force_error_bands: Option<Vec<ForceBandsSummary>>,
}

/// One input's drive error against the true force, band by band.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct ForceBandsSummary {
    /// The input (drive channel) name.
    pub input: String,
    /// Its bands, lowest first.
    pub bands: Vec<ForceBandSummary>,
}

/// One band of [`ForceBandsSummary`].
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
pub struct ForceBandSummary {
    /// The band, Hz.
    pub band_hz: [f64; 2],
    /// Share of the true force's energy in the band, percent.
    pub force_energy_pct: f64,
    /// The drive's error in the band, percent of the true force's RMS (the bands' squares add
    /// up to the square of the input's `force_error_pct`).
    pub error_pct: f64,
}

/// Seconds the rig played for a campaign, identification and drive cycles apart.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
pub struct RigTimeSummary {
    /// Identification plays, s (zero when the FRF came from an earlier run).
    pub identification_s: f64,
    /// Drive cycles, s.
    pub cycles_s: f64,
    /// Both, s.
    pub total_s: f64,
}

/// One input of the final drive (`drive` of the summary).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct DriveChannelSummary {
    /// The input (drive channel) name.
    pub name: String,
    /// Its physical unit.
    pub unit: String,
    /// The largest magnitude of the drive, `max |x|`.
    pub peak: f64,
    /// The drive's RMS over the cycle.
    pub rms: f64,
    /// The input's `iteration.drive_limit`, when the scenario sets one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limit: Option<f64>,
    /// Samples of the drive held at the limit (`iteration.limit_action = "clip"`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clipped: Option<u64>,
}

impl DriveChannelSummary {
    /// The peak and RMS of channel `c` of `drive` (`channels` interleaved), named `name` in
    /// `unit`, under `limit`.
    pub fn of(drive: &[f64], channels: usize, c: usize, name: &str, unit: &str, limit: Option<f64>) -> Self {
        let (mut sq, mut peak, mut n) = (0.0, 0.0_f64, 0usize);
        for x in drive.iter().skip(c).step_by(channels.max(1)) {
            sq += x * x;
            peak = peak.max(x.abs());
            n += 1;
        }
        let rms = if n == 0 { 0.0 } else { (sq / n as f64).sqrt() };
        DriveChannelSummary { name: name.to_string(), unit: unit.to_string(), peak, rms, limit, clipped: None }
    }
}

/// One process fault of a `rigloop run` (`faults` of the summary).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct FaultRecord {
    /// plant | estimator | recorder.
    pub process: String,
    /// killed (by a signal) | stalled (stopped answering) | exited (with a failure code).
    pub kind: String,
    /// The cycle in progress: 0 during identification, N for drive cycle N.
    pub cycle: u32,
    /// The drive block of that cycle, when known (injected faults).
    pub block: Option<u32>,
    /// Whether `rigloop run --inject` caused it.
    pub injected: bool,
    /// Whether the campaign went on after it (the processes restarted from the checkpoint).
    pub recovered: bool,
    /// From the fault (injected: the moment it fired; stalled: the last heartbeat) to the
    /// supervisor noticing it, ms.
    pub detected_after_ms: f64,
}

/// How a measured target's columns were matched to the model's outputs (`docs/cli.md`).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct TargetChannels {
    /// `name` (every output named by a column) or `order` (no column names an output).
    pub mapped_by: String,
    /// The file column that is the target of each output, in output order.
    pub columns: Vec<String>,
    /// File columns no output uses.
    #[serde(default)]
    pub unused: Vec<String>,
}

/// The drive sample that stopped a campaign: even the smallest step would have driven `input`
/// to `peak` at `sample`, above its `limit`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct AbortSummary {
    /// The input (drive channel) name.
    pub input: String,
    /// Sample of the cycle (0-based) where the excess is largest.
    pub sample: usize,
    /// The drive value there (signed).
    pub peak: f64,
    /// The input's drive limit.
    pub limit: f64,
    /// The smallest gain tried.
    pub gain: f64,
}

/// Hex SHA-256 of a drive: samples in time order, channels interleaved, f64 little-endian.
pub fn drive_digest(drive: &[f64]) -> String {
    let mut h = Sha256::new();
    for x in drive {
        h.update(x.to_le_bytes());
    }
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

/// A number in words for people: four significant digits (`40411`, `0.01234`), exponent notation
/// outside `[1e-3, 1e6)`; zero is `0`.
pub fn significant(x: f64) -> String {
    if x == 0.0 {
        "0".to_string()
    } else if (1e-3..1e6).contains(&x.abs()) {
        let digits = (3 - x.abs().log10().floor() as i32).max(0) as usize;
        format!("{x:.digits$}")
    } else {
        format!("{x:.3e}")
    }
}

impl Summary {
    /// The exit code (`docs/cli.md`): 0 converged, 1 finished without converging.
    pub fn exit_code(&self) -> u8 {
        if self.converged {
            0
        } else {
            1
        }
    }

    /// The summary as pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_else(|_| "{}".into())
    }
}

/// Errors of a diverged cycle are NaN, which JSON writes as `null`; these read `null` back as NaN
/// so that a summary always round-trips.
pub(crate) mod nan {
    use serde::{Deserialize, Deserializer};

    pub fn scalar<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
    }

    pub fn vec<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        Ok(Vec::<Option<f64>>::deserialize(d)?.into_iter().map(|x| x.unwrap_or(f64::NAN)).collect())
    }

    pub fn opt_vec<'de, D: Deserializer<'de>>(d: D) -> Result<Option<Vec<f64>>, D::Error> {
        Ok(Option::<Vec<Option<f64>>>::deserialize(d)?.map(|v| v.into_iter().map(|x| x.unwrap_or(f64::NAN)).collect()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drive_figures_are_the_peak_magnitude_and_rms_of_one_channel() {
        // two channels interleaved: a = [3, -4, 0, 0], b = [1, 1, 1, -1]
        let drive = [3.0, 1.0, -4.0, 1.0, 0.0, 1.0, 0.0, -1.0];
        let a = DriveChannelSummary::of(&drive, 2, 0, "fa", "N", Some(10.0));
        assert_eq!((a.peak, a.rms, a.limit), (4.0, 2.5, Some(10.0)));
        let b = DriveChannelSummary::of(&drive, 2, 1, "fb", "N", None);
        assert_eq!((b.name.as_str(), b.unit.as_str(), b.peak, b.rms), ("fb", "N", 1.0, 1.0));
        assert_eq!(DriveChannelSummary::of(&[], 2, 0, "x", "N", None).rms, 0.0);
    }

    #[test]
    fn numbers_for_people_have_four_significant_digits() {
        assert_eq!(significant(40411.017668552064), "40411");
        assert_eq!(significant(2790.783177920608), "2791");
        assert_eq!(significant(12.3456), "12.35");
        assert_eq!(significant(0.0123456), "0.01235");
        assert_eq!(significant(0.0), "0");
        assert_eq!(significant(-1.5), "-1.500");
        assert_eq!(significant(1.5e7), "1.500e7");
    }
}
