//! Time-domain statistics of a channel: level-crossing counts (how often the signal rises through
//! each of a set of levels, a damage-free picture of its amplitude distribution), the extremes,
//! mean, RMS and crest factor, and the Pearson correlation of a target with its response (their
//! waveform similarity regardless of gain).

use serde::Serialize;

use crate::error::{check_param, check_signal, DurabilityError, Result};

/// Number of levels suggested for level-crossing counts: 32 over the target's range.
pub const DEFAULT_LEVEL_COUNT: usize = 32;

/// `count` levels evenly over [min, max] of `signal`: the centres of `count` equal slices, so that
/// no level sits exactly on an extreme (a level at the minimum would never be up-crossed). Use the
/// target's levels for its response too, so the counts compare.
pub fn evenly_spaced_levels(signal: &[f64], count: usize) -> Result<Vec<f64>> {
    check_signal(signal, "signal")?;
    check_param("level count", count as f64, count > 0, "at least one level is needed")?;
    let (lo, hi) = min_max(signal);
    if hi <= lo {
        return Err(DurabilityError::Constant { what: "signal", metric: "levels over its range" });
    }
    let w = (hi - lo) / count as f64;
    Ok((0..count).map(|i| lo + (i as f64 + 0.5) * w).collect())
}

/// Up-crossing count of each level: the number of sample pairs (x\[k-1\], x\[k\]) with
/// x\[k-1\] < level <= x\[k\]. `levels` must be finite and non-decreasing; a signal of one sample
/// crosses nothing. O(n + crossings): each sample's level index is updated incrementally.
pub fn level_crossings(signal: &[f64], levels: &[f64]) -> Result<Vec<u64>> {
    check_signal(signal, "signal")?;
    if levels.iter().any(|l| !l.is_finite()) {
        return Err(DurabilityError::InvalidEdges { what: "levels", reason: "levels must be finite" });
    }
    if levels.windows(2).any(|w| w[1] < w[0]) {
        return Err(DurabilityError::InvalidEdges { what: "levels", reason: "levels must be sorted ascending" });
    }
    let nl = levels.len();
    // diff[j] - diff[j-1] accumulates crossings; level j's count is the prefix sum up to j.
    let mut diff = vec![0i64; nl + 1];
    // k = number of levels <= x (the index of the first level above x).
    let index = |x: f64, mut k: usize| {
        while k < nl && levels[k] <= x {
            k += 1;
        }
        while k > 0 && levels[k - 1] > x {
            k -= 1;
        }
        k
    };
    let mut k_prev = index(signal[0], 0);
    for &x in &signal[1..] {
        let k = index(x, k_prev);
        if k > k_prev {
            diff[k_prev] += 1;
            diff[k] -= 1;
        }
        k_prev = k;
    }
    let mut out = Vec::with_capacity(nl);
    let mut acc = 0i64;
    for d in &diff[..nl] {
        acc += d;
        out.push(acc as u64);
    }
    Ok(out)
}

/// One-pass summary statistics of a channel.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SignalStats {
    /// Number of samples.
    pub len: usize,
    /// Arithmetic mean.
    pub mean: f64,
    /// Root mean square of the raw samples (mean not removed).
    pub rms: f64,
    /// Population standard deviation (mean removed).
    pub std_dev: f64,
    /// Largest sample (peak).
    pub max: f64,
    /// Smallest sample (valley).
    pub min: f64,
    /// max - min.
    pub range: f64,
    /// Largest absolute sample, max(|max|, |min|).
    pub peak_abs: f64,
    /// peak_abs / rms; `None` for an all-zero signal (RMS 0).
    pub crest_factor: Option<f64>,
}

/// Mean, RMS, extremes, range and crest factor of `signal`.
pub fn signal_stats(signal: &[f64]) -> Result<SignalStats> {
    check_signal(signal, "signal")?;
    Ok(stats_unchecked(signal))
}

pub(crate) fn stats_unchecked(signal: &[f64]) -> SignalStats {
    let n = signal.len() as f64;
    let (mut sum, mut sum_sq, mut min, mut max) = (0.0, 0.0, f64::INFINITY, f64::NEG_INFINITY);
    for &x in signal {
        sum += x;
        sum_sq += x * x;
        min = min.min(x);
        max = max.max(x);
    }
    let mean = sum / n;
    // The variance about the mean in a second pass (no cancellation for large offsets).
    let var = signal.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / n;
    let rms = (sum_sq / n).sqrt();
    let peak_abs = max.abs().max(min.abs());
    SignalStats {
        len: signal.len(),
        mean,
        rms,
        std_dev: var.sqrt(),
        max,
        min,
        range: max - min,
        peak_abs,
        crest_factor: if rms > 0.0 { Some(peak_abs / rms) } else { None },
    }
}

/// Arithmetic mean of `signal`.
pub fn mean(signal: &[f64]) -> Result<f64> {
    check_signal(signal, "signal")?;
    Ok(signal.iter().sum::<f64>() / signal.len() as f64)
}

/// Root mean square of `signal` (mean not removed).
pub fn rms(signal: &[f64]) -> Result<f64> {
    check_signal(signal, "signal")?;
    Ok((signal.iter().map(|x| x * x).sum::<f64>() / signal.len() as f64).sqrt())
}

/// Crest factor peak |x| / RMS: how spiky a signal is (sqrt(2) for a sine, about 3-5 for
/// Gaussian noise). Errors on an all-zero signal.
pub fn crest_factor(signal: &[f64]) -> Result<f64> {
    signal_stats(signal)?.crest_factor.ok_or(DurabilityError::Constant { what: "signal", metric: "crest factor" })
}

/// Pearson correlation coefficient of two equal-length signals, in [-1, 1]. Errors if the
/// lengths differ or either signal is constant (zero variance).
pub fn correlation(a: &[f64], b: &[f64]) -> Result<f64> {
    check_signal(a, "first signal")?;
    check_signal(b, "second signal")?;
    correlation_unchecked(a, b, "first signal", "second signal")
}

pub(crate) fn correlation_unchecked(a: &[f64], b: &[f64], what_a: &'static str, what_b: &'static str) -> Result<f64> {
    if a.len() != b.len() {
        return Err(DurabilityError::LengthMismatch { what: "correlation", left: a.len(), right: b.len() });
    }
    let n = a.len() as f64;
    let ma = a.iter().sum::<f64>() / n;
    let mb = b.iter().sum::<f64>() / n;
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (&x, &y) in a.iter().zip(b) {
        let (dx, dy) = (x - ma, y - mb);
        sab += dx * dy;
        saa += dx * dx;
        sbb += dy * dy;
    }
    if saa <= 0.0 {
        return Err(DurabilityError::Constant { what: what_a, metric: "correlation" });
    }
    if sbb <= 0.0 {
        return Err(DurabilityError::Constant { what: what_b, metric: "correlation" });
    }
    Ok((sab / (saa.sqrt() * sbb.sqrt())).clamp(-1.0, 1.0))
}

pub(crate) fn min_max(x: &[f64]) -> (f64, f64) {
    x.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| (lo.min(v), hi.max(v)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crossings_by_hand() {
        let x = [0.0, 2.0, 0.0, 1.0, 1.0, 3.0, -1.0, 1.0];
        // level 1: 0->2, 0->1, -1->1 = 3; level 2: 0->2, 1->3 = 2; level 0.5: 0->2, 0->1, -1->1 = 3;
        // level 3: 1->3 = 1; level 4: never.
        assert_eq!(level_crossings(&x, &[0.5, 1.0, 2.0, 3.0, 4.0]).unwrap(), vec![3, 3, 2, 1, 0]);
        assert!(level_crossings(&x, &[1.0, 0.5]).is_err());
        assert_eq!(level_crossings(&[1.0], &[0.5]).unwrap(), vec![0]);
    }

    #[test]
    fn levels_are_slice_centres() {
        assert_eq!(evenly_spaced_levels(&[0.0, 4.0], 4).unwrap(), vec![0.5, 1.5, 2.5, 3.5]);
        assert!(matches!(evenly_spaced_levels(&[1.0, 1.0], 4), Err(DurabilityError::Constant { .. })));
    }

    #[test]
    fn stats_of_a_small_signal() {
        let s = signal_stats(&[1.0, -3.0, 2.0]).unwrap();
        assert_eq!((s.max, s.min, s.range, s.peak_abs), (2.0, -3.0, 5.0, 3.0));
        assert_eq!(s.mean, 0.0);
        assert!((s.rms - (14.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert!((s.crest_factor.unwrap() - 3.0 / (14.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert!(crest_factor(&[0.0, 0.0]).is_err());
        let sine: Vec<f64> = (0..1000).map(|k| (2.0 * std::f64::consts::PI * k as f64 / 100.0).sin()).collect();
        assert!((crest_factor(&sine).unwrap() - 2f64.sqrt()).abs() < 1e-3);
    }

    #[test]
    fn correlation_cases() {
        let a = [1.0, 2.0, 3.0, 4.0];
        assert!((correlation(&a, &[2.0, 4.0, 6.0, 8.0]).unwrap() - 1.0).abs() < 1e-15);
        assert!((correlation(&a, &[-1.0, -2.0, -3.0, -4.0]).unwrap() + 1.0).abs() < 1e-15);
        assert!(matches!(correlation(&a, &[1.0; 4]), Err(DurabilityError::Constant { .. })));
        assert!(matches!(correlation(&a, &[1.0; 3]), Err(DurabilityError::LengthMismatch { .. })));
    }
}
