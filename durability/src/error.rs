//! The crate's one error type: every way a metric can refuse its input, with enough detail (the
//! signal's role, the offending index or value) to tell the user what to fix. No function of the
//! crate panics on bad data; they all return one of these.

use thiserror::Error;

/// Why a durability metric could not be computed.
#[derive(Debug, Clone, Error)]
pub enum DurabilityError {
    /// The signal (or another input sequence) has no samples.
    #[error("{what} is empty")]
    Empty {
        /// Which input: "signal", "target", "response", ...
        what: &'static str,
    },
    /// A sample is NaN or infinite.
    #[error("{what}: sample {index} is not finite ({value})")]
    NonFinite {
        /// Which input.
        what: &'static str,
        /// Index of the first non-finite sample.
        index: usize,
        /// Its value (NaN or ±inf).
        value: f64,
    },
    /// The input does not vary (or is zero) where the metric divides by its variation or size.
    #[error("{what} is constant (or zero): {metric} needs a signal that varies")]
    Constant {
        /// Which input.
        what: &'static str,
        /// The metric that needs variation.
        metric: &'static str,
    },
    /// The Welch segment is longer than the signal.
    #[error("segment of {segment} samples is longer than the signal ({len} samples)")]
    SegmentTooLong {
        /// Requested segment length.
        segment: usize,
        /// Signal length.
        len: usize,
    },
    /// Two inputs that must have the same length do not.
    #[error("{what}: lengths differ ({left} vs {right})")]
    LengthMismatch {
        /// Which pair of inputs.
        what: &'static str,
        /// Length of the first.
        left: usize,
        /// Length of the second.
        right: usize,
    },
    /// A scalar parameter is out of its domain.
    #[error("{name} = {value} is invalid: {reason}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// The value given.
        value: f64,
        /// What it must be.
        reason: &'static str,
    },
    /// Histogram bin edges or band edges are unusable.
    #[error("invalid {what}: {reason}")]
    InvalidEdges {
        /// Which edges ("bin edges", "band edges", "levels").
        what: &'static str,
        /// What is wrong with them.
        reason: &'static str,
    },
    /// Two PSDs compared line by line do not share a frequency grid.
    #[error("PSD frequency grids differ (target {target_lines} lines of {target_df} Hz, response {response_lines} lines of {response_df} Hz)")]
    GridMismatch {
        /// Target line count.
        target_lines: usize,
        /// Target resolution.
        target_df: f64,
        /// Response line count.
        response_lines: usize,
        /// Response resolution.
        response_df: f64,
    },
    /// A frequency band or range holds no PSD line.
    #[error("frequency band [{lo}, {hi}] Hz holds no PSD line")]
    EmptyBand {
        /// Lower edge, Hz.
        lo: f64,
        /// Upper edge, Hz.
        hi: f64,
    },
    /// The target PSD has no power where the response is compared with it.
    #[error("target PSD has no power in [{lo}, {hi}] Hz: a dB error against it is undefined")]
    ZeroTargetPower {
        /// Lower edge, Hz (equal to `hi` for a single line).
        lo: f64,
        /// Upper edge, Hz.
        hi: f64,
    },
}

/// Result alias of the crate.
pub type Result<T> = std::result::Result<T, DurabilityError>;

/// Checks that `x` is non-empty and finite everywhere; `what` names it in the error.
pub(crate) fn check_signal(x: &[f64], what: &'static str) -> Result<()> {
    if x.is_empty() {
        return Err(DurabilityError::Empty { what });
    }
    match x.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(DurabilityError::NonFinite { what, index, value: x[index] }),
        None => Ok(()),
    }
}

/// Checks that a scalar parameter is finite and satisfies `ok`.
pub(crate) fn check_param(name: &'static str, value: f64, ok: bool, reason: &'static str) -> Result<()> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(DurabilityError::InvalidParameter { name, value, reason })
    }
}
