//! Acceptance of one replicated channel: [`ChannelFigures`] gathers every durability figure of a
//! target/response pair, [`AcceptanceCriteria`] says which of them must lie within which limits,
//! and [`evaluate`] turns the two into a [`ChannelVerdict`] that records each criterion's value,
//! limit and outcome, so a report can say why a channel failed and not only that it did.
//!
//! A target that is constant (or zero) makes several figures undefined and is an error; a response
//! that is constant is not (a dead channel must fail its criteria, not abort the assessment): its
//! damage and peak ratios are 0, its PSD errors -inf dB and its correlation `None`.

use serde::{Deserialize, Serialize};

use crate::damage::{damage_ratios, DamageRatio, DEFAULT_SLOPES};
use crate::error::{check_param, check_signal, DurabilityError, Result};
use crate::psd::{max_abs_psd_error_db, psd_band_errors_db, target_band, BandError, WelchPlan, WorstLine};
use crate::rainflow::rainflow_with_gate;
use crate::stats::{
    correlation_unchecked, evenly_spaced_levels, level_crossings, stats_unchecked, SignalStats, DEFAULT_LEVEL_COUNT,
};

/// Which levels the level-crossing counts use.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Levels {
    /// This many levels evenly over the target's range (see [`evenly_spaced_levels`]).
    Evenly(usize),
    /// These levels (finite, ascending).
    Given(Vec<f64>),
}

/// How the figures are computed: sample interval, Basquin slopes, rainflow gate, crossing
/// levels, Welch segment, PSD bands and the range of the line-by-line PSD error.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FigureSettings {
    /// Sample interval, s.
    pub dt: f64,
    /// Basquin slopes of the damage ratios.
    pub slopes: Vec<f64>,
    /// Rainflow hysteresis gate (0 = none), in signal units.
    pub min_range: f64,
    /// Level-crossing levels.
    pub levels: Levels,
    /// Welch segment length, samples.
    pub segment_len: usize,
    /// PSD band edges, Hz (empty: no band errors).
    pub band_edges: Vec<f64>,
    /// [lo, hi] Hz of the max line-by-line PSD error; `None`: the target's band
    /// ([`crate::psd::target_band`]: the lines within 30 dB of the target PSD's peak).
    pub psd_range: Option<[f64; 2]>,
}

impl FigureSettings {
    /// Defaults for samples every `dt` s: slopes 3, 5, 8, no gate, 32 levels over the target's
    /// range, 1024-sample segments, no bands, the PSD error over the target's band.
    pub fn new(dt: f64) -> Self {
        FigureSettings {
            dt,
            slopes: DEFAULT_SLOPES.to_vec(),
            min_range: 0.0,
            levels: Levels::Evenly(DEFAULT_LEVEL_COUNT),
            segment_len: 1024,
            band_edges: Vec::new(),
            psd_range: None,
        }
    }
}

/// Every durability figure of one target/response channel pair.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChannelFigures {
    /// Samples per signal.
    pub samples: usize,
    /// 100 ||target - response|| / ||target|| (Euclidean norms over all samples), %.
    pub rms_error_percent: f64,
    /// Rainflow pseudo-damage ratio response / target per slope.
    pub damage: Vec<DamageRatio>,
    /// PSD error per band (empty without band edges).
    pub psd_bands: Vec<BandError>,
    /// Range over which `psd_worst_line` was sought, Hz.
    pub psd_range: [f64; 2],
    /// Worst line-by-line PSD error over `psd_range`.
    pub psd_worst_line: WorstLine,
    /// |psd_worst_line.error_db|, dB.
    pub psd_max_abs_error_db: f64,
    /// Response peak |y| / target peak |t|.
    pub peak_ratio: f64,
    /// Target statistics (mean, RMS, extremes, crest factor).
    pub target: SignalStats,
    /// Response statistics.
    pub response: SignalStats,
    /// Pearson correlation of target and response; `None` for a constant response.
    pub correlation: Option<f64>,
    /// Levels of the crossing counts.
    pub levels: Vec<f64>,
    /// Target up-crossings per level.
    pub target_crossings: Vec<u64>,
    /// Response up-crossings per level.
    pub response_crossings: Vec<u64>,
}

/// A target and its response must be equally long.
fn check_pair_lengths(target: &[f64], response: &[f64]) -> Result<()> {
    if target.len() != response.len() {
        return Err(DurabilityError::LengthMismatch {
            what: "target and response",
            left: target.len(),
            right: response.len(),
        });
    }
    Ok(())
}

/// Computes every figure of `target` and its `response` (equal lengths) with `settings`.
pub fn channel_figures(target: &[f64], response: &[f64], settings: &FigureSettings) -> Result<ChannelFigures> {
    check_signal(target, "target")?;
    check_signal(response, "response")?;
    check_pair_lengths(target, response)?;
    check_param("dt", settings.dt, settings.dt > 0.0, "the sample interval must be finite and > 0")?;

    let ts = stats_unchecked(target);
    let rs = stats_unchecked(response);
    let t_norm2: f64 = target.iter().map(|t| t * t).sum();
    if t_norm2 <= 0.0 {
        return Err(DurabilityError::Constant { what: "target", metric: "rms error" });
    }
    let e_norm2: f64 = target.iter().zip(response).map(|(t, y)| (t - y) * (t - y)).sum();
    let rms_error_percent = 100.0 * (e_norm2 / t_norm2).sqrt();
    let peak_ratio = rs.peak_abs / ts.peak_abs;

    let tc = rainflow_with_gate(target, settings.min_range)?;
    let rc = rainflow_with_gate(response, settings.min_range)?;
    let damage = damage_ratios(&tc, &rc, &settings.slopes)?;

    let mut plan = WelchPlan::new(settings.segment_len, settings.dt)?;
    let tp = plan.psd_named(target, "target")?;
    let rp = plan.psd_named(response, "response")?;
    let psd_bands =
        if settings.band_edges.is_empty() { Vec::new() } else { psd_band_errors_db(&tp, &rp, &settings.band_edges)? };
    let psd_range = settings.psd_range.unwrap_or_else(|| target_band(&tp));
    let psd_worst_line = max_abs_psd_error_db(&tp, &rp, psd_range[0], psd_range[1])?;

    let correlation = match correlation_unchecked(target, response, "target", "response") {
        Ok(c) => Some(c),
        Err(DurabilityError::Constant { what: "response", .. }) => None,
        Err(e) => return Err(e),
    };

    let levels = match &settings.levels {
        Levels::Evenly(n) => evenly_spaced_levels(target, *n).map_err(|e| match e {
            DurabilityError::Constant { .. } => DurabilityError::Constant { what: "target", metric: "crossing levels" },
            e => e,
        })?,
        Levels::Given(l) => l.clone(),
    };
    let target_crossings = level_crossings(target, &levels)?;
    let response_crossings = level_crossings(response, &levels)?;

    Ok(ChannelFigures {
        samples: target.len(),
        rms_error_percent,
        damage,
        psd_bands,
        psd_range,
        psd_max_abs_error_db: psd_worst_line.error_db.abs(),
        psd_worst_line,
        peak_ratio,
        target: ts,
        response: rs,
        correlation,
        levels,
        target_crossings,
        response_crossings,
    })
}

/// Limits a channel must meet; `None` switches a criterion off.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AcceptanceCriteria {
    /// [lo, hi] for the damage ratio, applied to every slope of the figures that
    /// `slope_bands` does not name.
    pub damage_ratio: Option<[f64; 2]>,
    /// [lo, hi] for the damage ratio of one slope, replacing `damage_ratio` for it.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub slope_bands: Vec<SlopeBand>,
    /// Largest allowed rms error, %.
    pub max_rms_error_percent: Option<f64>,
    /// Largest allowed |PSD error| in dB over the figures' `psd_range` (line by line).
    pub max_psd_error_db: Option<f64>,
    /// [lo, hi] for the peak ratio.
    pub peak_ratio: Option<[f64; 2]>,
}

impl Default for AcceptanceCriteria {
    /// Damage ratio within [0.8, 1.25] for every slope; the other criteria off.
    fn default() -> Self {
        AcceptanceCriteria {
            damage_ratio: Some([0.8, 1.25]),
            slope_bands: Vec::new(),
            max_rms_error_percent: None,
            max_psd_error_db: None,
            peak_ratio: None,
        }
    }
}

/// The damage-ratio band of one Basquin slope.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SlopeBand {
    /// The slope m.
    pub slope: f64,
    /// [lo, hi] for its damage ratio.
    pub band: [f64; 2],
}

impl AcceptanceCriteria {
    /// The damage-ratio band of `slope`: its own, else the shared one.
    pub fn damage_band(&self, slope: f64) -> Option<[f64; 2]> {
        self.slope_bands.iter().find(|b| b.slope == slope).map(|b| b.band).or(self.damage_ratio)
    }

    /// Checks that bands are finite with lo <= hi and maxima finite and >= 0 (an invalid
    /// criterion would otherwise simply fail every channel).
    pub fn check(&self) -> Result<()> {
        let bands = [("damage_ratio", self.damage_ratio), ("peak_ratio", self.peak_ratio)]
            .into_iter()
            .chain(self.slope_bands.iter().map(|b| ("slope_bands", Some(b.band))));
        for (name, band) in bands {
            if let Some([lo, hi]) = band {
                check_param(name, lo, lo.is_finite() && hi.is_finite() && lo <= hi, "a band needs finite lo <= hi")?;
            }
        }
        for (name, max) in
            [("max_rms_error_percent", self.max_rms_error_percent), ("max_psd_error_db", self.max_psd_error_db)]
        {
            if let Some(m) = max {
                check_param(name, m, m >= 0.0, "a maximum must be finite and >= 0")?;
            }
        }
        Ok(())
    }
}

/// What a criterion measured.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Criterion {
    /// Damage ratio for one Basquin slope.
    DamageRatio {
        /// The slope.
        slope: f64,
    },
    /// rms error, %.
    RmsErrorPercent,
    /// Max |PSD error| in dB over [lo, hi] Hz.
    PsdErrorDb {
        /// Lower end, Hz.
        lo: f64,
        /// Upper end, Hz.
        hi: f64,
    },
    /// Peak ratio.
    PeakRatio,
}

/// The limit a value was held to.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Limit {
    /// lo <= value <= hi.
    Within {
        /// Lower bound.
        lo: f64,
        /// Upper bound.
        hi: f64,
    },
    /// value <= max.
    AtMost {
        /// Upper bound.
        max: f64,
    },
}

impl Limit {
    /// Whether `value` meets the limit (a NaN value never does).
    pub fn holds(&self, value: f64) -> bool {
        match *self {
            Limit::Within { lo, hi } => value >= lo && value <= hi,
            Limit::AtMost { max } => value <= max,
        }
    }
}

/// One criterion's outcome.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CriterionResult {
    /// What was measured.
    pub criterion: Criterion,
    /// The measured value.
    pub value: f64,
    /// The limit applied.
    pub limit: Limit,
    /// Whether the value meets the limit.
    pub pass: bool,
}

/// A channel's verdict: `pass` is true when every active criterion passes (and so also when
/// none is active).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChannelVerdict {
    /// All criteria passed.
    pub pass: bool,
    /// Each active criterion in order: damage ratios (one per slope), rms error, PSD error, peak
    /// ratio.
    pub criteria: Vec<CriterionResult>,
}

impl ChannelVerdict {
    /// The criteria that failed.
    pub fn failures(&self) -> impl Iterator<Item = &CriterionResult> {
        self.criteria.iter().filter(|c| !c.pass)
    }
}

/// A Basquin slope's damage ratio, as the criteria hold it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SlopeRatio {
    /// The slope m.
    pub slope: f64,
    /// Response over target pseudo-damage.
    pub ratio: f64,
}

/// The figures the criteria hold a channel to: what a per-cycle table keeps of
/// [`ChannelFigures`], enough to evaluate the criteria again.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct KeyFigures {
    /// RMS error, %.
    pub rms_error_percent: f64,
    /// Damage ratio per slope.
    pub damage: Vec<SlopeRatio>,
    /// Range of the PSD error, Hz.
    pub psd_range: [f64; 2],
    /// Max |PSD error| over `psd_range`, dB.
    pub psd_max_abs_error_db: f64,
    /// Where that error is, Hz.
    pub psd_worst_hz: f64,
    /// Response peak over target peak.
    pub peak_ratio: f64,
    /// Pearson correlation; `None` for a constant response.
    pub correlation: Option<f64>,
}

impl ChannelFigures {
    /// The figures the criteria use.
    pub fn key(&self) -> KeyFigures {
        KeyFigures {
            rms_error_percent: self.rms_error_percent,
            damage: self.damage.iter().map(|d| SlopeRatio { slope: d.slope, ratio: d.ratio }).collect(),
            psd_range: self.psd_range,
            psd_max_abs_error_db: self.psd_max_abs_error_db,
            psd_worst_hz: self.psd_worst_line.frequency,
            peak_ratio: self.peak_ratio,
            correlation: self.correlation,
        }
    }
}

/// The target side of [`channel_figures`] computed once, so that many responses to one target
/// (one per drive cycle) are judged at the cost of the response side alone: its norm, peak,
/// pseudo-damage per slope and PSD. [`TargetFigures::key_figures`] gives exactly (bit for bit)
/// the key figures [`channel_figures`] would, without level crossings and full statistics.
#[derive(Debug, Clone)]
pub struct TargetFigures {
    slopes: Vec<f64>,
    min_range: f64,
    norm2: f64,
    peak_abs: f64,
    damage: Vec<f64>,
    psd: crate::psd::Psd,
    psd_range: [f64; 2],
}

impl TargetFigures {
    /// The target side of `target`'s figures under `settings`; `plan` is a Welch plan of
    /// `settings.segment_len` and `settings.dt` (shared by every channel and cycle).
    pub fn new(target: &[f64], settings: &FigureSettings, plan: &mut WelchPlan) -> Result<Self> {
        check_signal(target, "target")?;
        let ts = stats_unchecked(target);
        let norm2: f64 = target.iter().map(|t| t * t).sum();
        if norm2 <= 0.0 {
            return Err(DurabilityError::Constant { what: "target", metric: "rms error" });
        }
        let tc = rainflow_with_gate(target, settings.min_range)?;
        let damage = settings
            .slopes
            .iter()
            .map(|&m| {
                let d = crate::damage::pseudo_damage(&tc, m)?;
                if d <= 0.0 {
                    return Err(DurabilityError::Constant { what: "target", metric: "damage ratio" });
                }
                Ok(d)
            })
            .collect::<Result<Vec<f64>>>()?;
        let psd = plan.psd_named(target, "target")?;
        let psd_range = settings.psd_range.unwrap_or_else(|| target_band(&psd));
        Ok(TargetFigures {
            slopes: settings.slopes.clone(),
            min_range: settings.min_range,
            norm2,
            peak_abs: ts.peak_abs,
            damage,
            psd,
            psd_range,
        })
    }

    /// The target's pseudo-damage per slope.
    pub fn damage(&self) -> &[f64] {
        &self.damage
    }

    /// The key figures of `response` against `target` (the signal this was made of).
    pub fn key_figures(&self, target: &[f64], response: &[f64], plan: &mut WelchPlan) -> Result<KeyFigures> {
        check_signal(response, "response")?;
        check_pair_lengths(target, response)?;
        let e_norm2: f64 = target.iter().zip(response).map(|(t, y)| (t - y) * (t - y)).sum();
        let peak = response.iter().fold(0.0_f64, |m, y| m.max(y.abs()));
        // The response's pseudo-damage per slope summed as the rainflow count emits its cycles
        // (the order `pseudo_damage` sums them in), without storing the cycles.
        let mut sums = vec![-0.0_f64; self.slopes.len()];
        let mut stack = Vec::new();
        let points = crate::rainflow::TurningPoints::new(response.iter().copied(), self.min_range);
        crate::rainflow::count_cycles(points, &mut stack, |range, _mean, count| {
            for (sum, &m) in sums.iter_mut().zip(&self.slopes) {
                *sum += count * crate::damage::range_pow(range, m);
            }
        });
        let damage = self
            .slopes
            .iter()
            .zip(&self.damage)
            .zip(&sums)
            .map(|((&slope, &t), &r)| SlopeRatio { slope, ratio: r / t })
            .collect();
        let rp = plan.psd_named(response, "response")?;
        let worst = max_abs_psd_error_db(&self.psd, &rp, self.psd_range[0], self.psd_range[1])?;
        let correlation = match correlation_unchecked(target, response, "target", "response") {
            Ok(c) => Some(c),
            Err(DurabilityError::Constant { what: "response", .. }) => None,
            Err(e) => return Err(e),
        };
        Ok(KeyFigures {
            rms_error_percent: 100.0 * (e_norm2 / self.norm2).sqrt(),
            damage,
            psd_range: self.psd_range,
            psd_max_abs_error_db: worst.error_db.abs(),
            psd_worst_hz: worst.frequency,
            peak_ratio: peak / self.peak_abs,
            correlation,
        })
    }
}

/// Holds `figures` to `criteria`.
pub fn evaluate(criteria: &AcceptanceCriteria, figures: &ChannelFigures) -> ChannelVerdict {
    evaluate_key(criteria, &figures.key())
}

/// Holds the key figures `key` to `criteria` (the same verdict as [`evaluate`] on the figures
/// they came from).
pub fn evaluate_key(criteria: &AcceptanceCriteria, key: &KeyFigures) -> ChannelVerdict {
    let mut out = Vec::new();
    let mut push = |criterion, value, limit: Limit| {
        out.push(CriterionResult { criterion, value, limit, pass: limit.holds(value) });
    };
    for d in &key.damage {
        if let Some([lo, hi]) = criteria.damage_band(d.slope) {
            push(Criterion::DamageRatio { slope: d.slope }, d.ratio, Limit::Within { lo, hi });
        }
    }
    if let Some(max) = criteria.max_rms_error_percent {
        push(Criterion::RmsErrorPercent, key.rms_error_percent, Limit::AtMost { max });
    }
    if let Some(max) = criteria.max_psd_error_db {
        let [lo, hi] = key.psd_range;
        push(Criterion::PsdErrorDb { lo, hi }, key.psd_max_abs_error_db, Limit::AtMost { max });
    }
    if let Some([lo, hi]) = criteria.peak_ratio {
        push(Criterion::PeakRatio, key.peak_ratio, Limit::Within { lo, hi });
    }
    ChannelVerdict { pass: out.iter().all(|c| c.pass), criteria: out }
}
