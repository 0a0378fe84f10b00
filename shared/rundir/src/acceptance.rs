//! Durability acceptance in the run directory (`docs/run-directory.md`, `docs/durability.md`):
//! `acceptance.csv`, one row per played cycle and response channel with the figures the criteria
//! hold (RMS error, damage ratio per slope, PSD error, peak ratio, correlation) and the verdict,
//! and the summary's `acceptance` object, the final drive's figures and verdicts. Plain data: the
//! estimator computes them (`rigloop_estimator::record`).

use crate::RunDir;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;

/// One criterion's outcome in the summary.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct CriterionOutcome {
    /// In words: `damage ratio m=5`, `RMS error`, `PSD error 0.5-20 Hz`, `peak ratio`.
    pub criterion: String,
    /// The measured value (null when not finite).
    #[serde(deserialize_with = "crate::summary::nan::scalar")]
    pub value: f64,
    /// Lower bound of the limit (bands only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min: Option<f64>,
    /// Upper bound of the limit.
    pub max: f64,
    /// Whether the value meets the limit.
    pub pass: bool,
}

/// One output channel's final figures and verdict in the summary.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct ChannelAcceptanceSummary {
    /// The output channel.
    pub channel: String,
    /// Every criterion passed.
    pub pass: bool,
    /// Each criterion held, in order: damage ratios, RMS error, PSD error, peak ratio.
    pub criteria: Vec<CriterionOutcome>,
    /// RMS error, %.
    #[serde(deserialize_with = "crate::summary::nan::scalar")]
    pub rms_error_pct: f64,
    /// Response over target pseudo-damage, per slope of `slopes`.
    #[serde(deserialize_with = "crate::summary::nan::vec")]
    pub damage_ratio: Vec<f64>,
    /// Target pseudo-damage per slope (sum of n_i range_i^m).
    #[serde(deserialize_with = "crate::summary::nan::vec")]
    pub target_damage: Vec<f64>,
    /// Max |PSD error| over `psd_range_hz`, dB.
    #[serde(deserialize_with = "crate::summary::nan::scalar")]
    pub psd_max_error_db: f64,
    /// Where the PSD error is worst, Hz.
    #[serde(deserialize_with = "crate::summary::nan::scalar")]
    pub psd_worst_hz: f64,
    /// Response peak over target peak.
    #[serde(deserialize_with = "crate::summary::nan::scalar")]
    pub peak_ratio: f64,
    /// Pearson correlation of response and target (null for a constant response).
    pub correlation: Option<f64>,
    /// Target and response RMS.
    pub rms: [f64; 2],
    /// Target and response crest factor (peak over RMS; null for a zero signal).
    pub crest_factor: [Option<f64>; 2],
}

/// The criterion that came within its limit last, when acceptance stopped the iteration.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct HeldLastSummary {
    /// The output channel.
    pub channel: String,
    /// The criterion, in words.
    pub criterion: String,
    /// The cycle from which it held.
    pub since_cycle: u32,
}

/// The summary's `acceptance` object: the final drive's durability figures and verdicts.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct AcceptanceSummary {
    /// True when the scenario has an `[acceptance]` table; false: the default damage band.
    pub configured: bool,
    /// The scenario asks to stop at the first cycle where every channel passes.
    pub stop: bool,
    /// Acceptance stopped the iteration.
    pub stopped: bool,
    /// Every channel of the final drive passed.
    pub pass: bool,
    /// The cycle the figures are of (the final drive's).
    pub cycle: u32,
    /// Basquin slopes of the damage ratios.
    pub slopes: Vec<f64>,
    /// Welch segment of the PSDs, samples.
    pub segment: usize,
    /// Range of the PSD error, Hz.
    pub psd_range_hz: [f64; 2],
    /// Per output channel.
    pub channels: Vec<ChannelAcceptanceSummary>,
    /// When acceptance stopped the iteration: the criterion that held last.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub held_last: Option<HeldLastSummary>,
}

/// One row of `acceptance.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct AcceptanceRow {
    /// Drive cycle.
    pub iteration: u32,
    /// Output channel.
    pub channel: String,
    /// RMS error, %.
    pub rms_error_pct: f64,
    /// Damage ratio per slope.
    pub damage_ratio: Vec<f64>,
    /// Max |PSD error|, dB.
    pub psd_max_error_db: f64,
    /// Where, Hz.
    pub psd_worst_hz: f64,
    /// Peak ratio.
    pub peak_ratio: f64,
    /// Correlation (NaN for a constant response).
    pub correlation: f64,
    /// Every criterion passed.
    pub pass: bool,
    /// The criteria that failed, in words.
    pub failed: Vec<String>,
}

/// `acceptance.csv`: every cycle's figures per channel.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct AcceptanceTable {
    /// Basquin slopes of the damage columns.
    pub slopes: Vec<f64>,
    /// Rows in cycle, then channel order.
    pub rows: Vec<AcceptanceRow>,
}

/// A CSV field, quoted when it holds a comma, a quote or a line break.
fn field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

impl AcceptanceTable {
    /// The header line: `iteration,channel,rms_error_pct,damage_ratio_m3,...,pass,failed`.
    pub fn header(&self) -> String {
        let mut h = String::from("iteration,channel,rms_error_pct");
        for m in &self.slopes {
            let _ = write!(h, ",damage_ratio_m{m}");
        }
        h.push_str(",psd_max_error_db,psd_worst_hz,peak_ratio,correlation,pass,failed");
        h
    }

    /// The CSV text; floats in Rust's shortest round-trip form; `failed` lists the failed
    /// criteria separated by `;`.
    pub fn to_csv(&self) -> String {
        let mut out = self.header();
        out.push('\n');
        for r in &self.rows {
            let _ = write!(out, "{},{},{}", r.iteration, field(&r.channel), r.rms_error_pct);
            for d in &r.damage_ratio {
                let _ = write!(out, ",{d}");
            }
            let _ = writeln!(
                out,
                ",{},{},{},{},{},{}",
                r.psd_max_error_db,
                r.psd_worst_hz,
                r.peak_ratio,
                r.correlation,
                r.pass,
                field(&r.failed.join(";"))
            );
        }
        out
    }
}

impl RunDir {
    /// `acceptance.csv`.
    pub fn acceptance_csv(&self) -> std::path::PathBuf {
        self.path().join("acceptance.csv")
    }

    /// Writes `acceptance.csv` whole.
    pub fn write_acceptance(&self, table: &AcceptanceTable) -> crate::Result<()> {
        crate::write_atomic(&self.acceptance_csv(), table.to_csv().as_bytes())
    }
}
