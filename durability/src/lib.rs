//! rigloop's durability metrics: how closely a replicated response reproduces its target in
//! terms of fatigue, not only waveform. Pure functions on sample slices: no IPC, no files, no
//! dependency on the rest of rigloop; every result type serialises to JSON.
//!
//! - [`rainflow`](mod@rainflow): turning points and ASTM E1049-85 rainflow counting, range and range-mean
//!   histograms;
//! - [`damage`]: Basquin pseudo-damage and damage ratios for several slopes;
//! - [`stats`]: level crossings, extremes, mean, RMS, crest factor, correlation;
//! - [`psd`]: Welch PSD and PSD errors in dB;
//! - [`fds`]: fatigue damage spectrum with an exact SDOF filter;
//! - [`assess`]: per-channel figures, acceptance criteria and verdicts.
//!
//! Bad data (empty, NaN, constant where a metric needs variation, a segment longer than the
//! signal, ...) gives a [`DurabilityError`], never a panic. The definitions are in
//! `docs/durability.md`.

pub mod assess;
pub mod damage;
pub mod error;
pub mod fds;
pub mod psd;
pub mod rainflow;
pub mod stats;

pub use assess::{
    channel_figures, evaluate, evaluate_key, AcceptanceCriteria, ChannelFigures, ChannelVerdict, Criterion,
    CriterionResult, FigureSettings, KeyFigures, Levels, Limit, SlopeBand, SlopeRatio, TargetFigures,
};
pub use damage::{damage_ratios, pseudo_damage, pseudo_damages, DamageRatio, DEFAULT_SLOPES};
pub use error::{DurabilityError, Result};
pub use fds::{fatigue_damage_spectrum, log_spaced_frequencies, Fds, SdofFilter, DEFAULT_Q};
pub use psd::{
    default_segment, max_abs_psd_error_db, psd_band_errors_db, target_band, welch_psd, BandError, Psd, WelchPlan,
    WorstLine, TARGET_BAND_DB,
};
pub use rainflow::{
    count_turning_points, rainflow, rainflow_with_gate, range_histogram, range_mean_histogram, turning_points, Bins,
    Cycle, Histogram, Histogram2d, TurningPoints,
};
pub use stats::{
    correlation, crest_factor, evenly_spaced_levels, level_crossings, mean, rms, signal_stats, SignalStats,
    DEFAULT_LEVEL_COUNT,
};
