//! The scenario's `[acceptance]` table (`docs/scenario.md`, `docs/durability.md`): the durability
//! criteria a lab signs a replicated load off with (pseudo-damage ratio per Basquin slope, RMS
//! error, PSD error over a frequency range, peak ratio), for every response channel or per
//! channel, and whether the iteration stops as soon as every channel passes them.
//!
//! Plain data: the figures themselves are computed by the durability library.

use serde::{Deserialize, Serialize};

/// Basquin slopes used when `slopes` is not given.
pub const DEFAULT_SLOPES: [f64; 3] = [3.0, 5.0, 8.0];

/// Damage-ratio band used when no criterion at all is given (the same as `rigloop assess`).
pub const DEFAULT_DAMAGE_BAND: [f64; 2] = [0.8, 1.25];

/// A damage-ratio limit: one band for every slope, or one band per slope of `slopes`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum DamageBands {
    /// `[lo, hi]` for every slope.
    All([f64; 2]),
    /// `[[lo, hi], ...]`, one per slope, in the order of `slopes`.
    PerSlope(Vec<[f64; 2]>),
}

impl DamageBands {
    /// The band of slope number `i`.
    pub fn band(&self, i: usize) -> Option<[f64; 2]> {
        match self {
            DamageBands::All(b) => Some(*b),
            DamageBands::PerSlope(v) => v.get(i).copied(),
        }
    }
}

/// One channel's own limits (`[[acceptance.channel]]`): each given key replaces the table's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChannelAcceptanceSpec {
    /// The response channel (output name).
    pub name: String,
    /// Damage-ratio band(s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damage_ratio: Option<DamageBands>,
    /// Largest RMS error, %.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_rms_error_pct: Option<f64>,
    /// Largest |PSD error| over `psd_range`, dB.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_psd_error_db: Option<f64>,
    /// Band of the response's peak over the target's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub peak_ratio: Option<[f64; 2]>,
}

/// `[acceptance]`: criteria every response channel is held to after each drive cycle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AcceptanceSpec {
    /// Stop the iteration at the first cycle where every channel passes (status `converged`,
    /// the summary's `reason` says acceptance stopped it).
    #[serde(default)]
    pub stop: bool,
    /// Basquin slopes of the pseudo-damage ratios.
    #[serde(default = "default_slopes")]
    pub slopes: Vec<f64>,
    /// Damage-ratio band(s) of response over target pseudo-damage.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damage_ratio: Option<DamageBands>,
    /// Largest RMS error, %.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_rms_error_pct: Option<f64>,
    /// Largest |PSD error| over `psd_range`, dB (line by line).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_psd_error_db: Option<f64>,
    /// `[lo, hi]` Hz of the PSD error; default from the first line above 0 Hz to Nyquist.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub psd_range: Option<[f64; 2]>,
    /// Band of the response's peak over the target's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub peak_ratio: Option<[f64; 2]>,
    /// Welch segment length, samples (default 1024, or the largest power of two not above a
    /// shorter cycle).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub segment: Option<usize>,
    /// Per-channel limits.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub channel: Vec<ChannelAcceptanceSpec>,
}

fn default_slopes() -> Vec<f64> {
    DEFAULT_SLOPES.to_vec()
}

impl Default for AcceptanceSpec {
    /// The figures without `[acceptance]`: default slopes, the damage band of `rigloop assess`, no stop.
    fn default() -> Self {
        AcceptanceSpec {
            stop: false,
            slopes: default_slopes(),
            damage_ratio: Some(DamageBands::All(DEFAULT_DAMAGE_BAND)),
            max_rms_error_pct: None,
            max_psd_error_db: None,
            psd_range: None,
            peak_ratio: None,
            segment: None,
            channel: Vec::new(),
        }
    }
}

/// The limits one channel is held to, after the per-channel table replaced the shared keys.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelLimits {
    /// Damage-ratio band(s).
    pub damage_ratio: Option<DamageBands>,
    /// Largest RMS error, %.
    pub max_rms_error_pct: Option<f64>,
    /// Largest |PSD error|, dB.
    pub max_psd_error_db: Option<f64>,
    /// Peak-ratio band.
    pub peak_ratio: Option<[f64; 2]>,
}

impl AcceptanceSpec {
    /// The limits of the channel named `name`.
    pub fn limits_of(&self, name: &str) -> ChannelLimits {
        let own = self.channel.iter().find(|c| c.name == name);
        ChannelLimits {
            damage_ratio: own.and_then(|c| c.damage_ratio.clone()).or_else(|| self.damage_ratio.clone()),
            max_rms_error_pct: own.and_then(|c| c.max_rms_error_pct).or(self.max_rms_error_pct),
            max_psd_error_db: own.and_then(|c| c.max_psd_error_db).or(self.max_psd_error_db),
            peak_ratio: own.and_then(|c| c.peak_ratio).or(self.peak_ratio),
        }
    }

    /// The first problem of the table as `(key, sentence)`; channel names are checked against
    /// the rig's outputs where those are known.
    pub fn problem(&self) -> Option<(String, String)> {
        let p = |key: &str, m: String| Some((format!("acceptance.{key}"), m));
        if self.slopes.is_empty() {
            return p("slopes", "needs at least one Basquin slope".into());
        }
        if let Some(m) = self.slopes.iter().find(|m| !(m.is_finite() && **m > 0.0)) {
            return p("slopes", format!("entries must be positive numbers, not {m}"));
        }
        if let Some(s) = self.segment {
            if s < 2 {
                return p("segment", format!("a Welch segment needs at least 2 samples, not {s}"));
            }
        }
        if let Some([lo, hi]) = self.psd_range {
            if !(lo.is_finite() && hi.is_finite() && lo >= 0.0 && lo < hi) {
                return p("psd_range", format!("must be [lo, hi] Hz with 0 <= lo < hi, not [{lo}, {hi}]"));
            }
        }
        let limits = |prefix: &str,
                      damage: &Option<DamageBands>,
                      rms: Option<f64>,
                      psd: Option<f64>,
                      peak: Option<[f64; 2]>|
         -> Option<(String, String)> {
            let key = |k: &str| format!("acceptance.{prefix}{k}");
            if let Some(d) = damage {
                if let DamageBands::PerSlope(v) = d {
                    if v.len() != self.slopes.len() {
                        return Some((
                            key("damage_ratio"),
                            format!(
                                "gives {} bands for {} slopes (one band per slope, or one [lo, hi] for all)",
                                v.len(),
                                self.slopes.len()
                            ),
                        ));
                    }
                }
                for i in 0..self.slopes.len() {
                    if let Some(b) = band_problem(d.band(i).expect("length checked")) {
                        return Some((key("damage_ratio"), b));
                    }
                }
            }
            if let Some(b) = peak.and_then(band_problem) {
                return Some((key("peak_ratio"), b));
            }
            for (k, v) in [("max_rms_error_pct", rms), ("max_psd_error_db", psd)] {
                if let Some(x) = v {
                    if !(x.is_finite() && x > 0.0) {
                        return Some((key(k), format!("must be a positive number, not {x}")));
                    }
                }
            }
            None
        };
        if let Some(e) = limits("", &self.damage_ratio, self.max_rms_error_pct, self.max_psd_error_db, self.peak_ratio)
        {
            return Some(e);
        }
        for (i, c) in self.channel.iter().enumerate() {
            if c.name.trim().is_empty() {
                return p(&format!("channel[{i}].name"), "must name a response channel".into());
            }
            if self.channel[..i].iter().any(|o| o.name == c.name) {
                return p(&format!("channel[{i}].name"), format!("'{}' is given twice", c.name));
            }
            let prefix = format!("channel[{i}].");
            if let Some(e) = limits(&prefix, &c.damage_ratio, c.max_rms_error_pct, c.max_psd_error_db, c.peak_ratio) {
                return Some(e);
            }
        }
        if self.stop && self.channel_count_of_criteria() == 0 {
            return p("stop", "needs at least one criterion to stop on".into());
        }
        None
    }

    /// How many criteria are set anywhere in the table.
    fn channel_count_of_criteria(&self) -> usize {
        let shared = [
            self.damage_ratio.is_some(),
            self.max_rms_error_pct.is_some(),
            self.max_psd_error_db.is_some(),
            self.peak_ratio.is_some(),
        ];
        let own = self.channel.iter().flat_map(|c| {
            [
                c.damage_ratio.is_some(),
                c.max_rms_error_pct.is_some(),
                c.max_psd_error_db.is_some(),
                c.peak_ratio.is_some(),
            ]
        });
        shared.into_iter().chain(own).filter(|x| *x).count()
    }
}

fn band_problem([lo, hi]: [f64; 2]) -> Option<String> {
    (!(lo.is_finite() && hi.is_finite() && lo >= 0.0 && lo <= hi))
        .then(|| format!("must be a band [lo, hi] with 0 <= lo <= hi, not [{lo}, {hi}]"))
}
