//! One-sided power spectral density by Welch's method, and the PSD error of a response against
//! its target in dB.
//!
//! Welch (1967): the signal is cut into segments of `segment_len` samples advanced by
//! `hop = segment_len / 2` (50 % overlap; rounded down for an odd length); each segment has its
//! own mean removed (constant detrend), is multiplied by a periodic Hann window
//! w\[k\] = 0.5 - 0.5 cos(2 pi k / L) and transformed; the squared magnitudes are averaged over the
//! K segments. With fs = 1/dt and S2 = sum(w\[k\]^2), line k (frequency k fs / L) is
//!
//! P\[k\] = c_k |X\[k\]|^2 / (fs S2), averaged over segments, with c_k = 2 except c_0 = 1 and
//! c_{L/2} = 1 (the Nyquist line, for even L),
//!
//! so that sum(P) * df, df = fs / L, equals the windowed mean square of the detrended segments: the
//! signal's variance (Parseval), for a stationary signal. Units: signal unit squared per Hz.
//! The real FFT is planned once per [`WelchPlan`] and its buffers are reused for every segment.

use std::sync::Arc;

use num_complex::Complex;
use realfft::{RealFftPlanner, RealToComplex};
use serde::Serialize;

use crate::error::{check_param, check_signal, DurabilityError, Result};
use crate::rainflow::check_edges;

/// A one-sided PSD: `values[k]` at `frequencies[k] = k * df`, k = 0..=segment_len / 2.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Psd {
    /// Line frequencies, Hz.
    pub frequencies: Vec<f64>,
    /// PSD per line, (signal unit)^2 / Hz.
    pub values: Vec<f64>,
    /// Line spacing fs / segment_len, Hz.
    pub df: f64,
    /// Samples per segment.
    pub segment_len: usize,
    /// Number of segments averaged.
    pub segments: usize,
}

/// A planned Welch estimator for one segment length and sample interval: the FFT plan, the
/// window and every buffer, reused by each [`WelchPlan::psd`] call and each segment in it.
pub struct WelchPlan {
    dt: f64,
    hop: usize,
    window: Vec<f64>,
    /// dt / S2: turns |X|^2 into a two-sided density.
    scale: f64,
    fft: Arc<dyn RealToComplex<f64>>,
    input: Vec<f64>,
    spectrum: Vec<Complex<f64>>,
    scratch: Vec<Complex<f64>>,
}

impl std::fmt::Debug for WelchPlan {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WelchPlan").field("segment_len", &self.window.len()).field("dt", &self.dt).finish()
    }
}

impl WelchPlan {
    /// Plans segments of `segment_len` samples (>= 2, any length, a power of two is fastest) for
    /// a sample interval `dt` seconds (> 0).
    pub fn new(segment_len: usize, dt: f64) -> Result<Self> {
        check_param("segment_len", segment_len as f64, segment_len >= 2, "a segment needs at least 2 samples")?;
        check_param("dt", dt, dt > 0.0, "the sample interval must be finite and > 0")?;
        let l = segment_len;
        let window: Vec<f64> =
            (0..l).map(|k| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * k as f64 / l as f64).cos()).collect();
        let s2: f64 = window.iter().map(|w| w * w).sum();
        let fft = RealFftPlanner::<f64>::new().plan_fft_forward(l);
        let input = fft.make_input_vec();
        let spectrum = fft.make_output_vec();
        let scratch = fft.make_scratch_vec();
        Ok(WelchPlan { dt, hop: (l / 2).max(1), window, scale: dt / s2, fft, input, spectrum, scratch })
    }

    /// Samples per segment.
    pub fn segment_len(&self) -> usize {
        self.window.len()
    }

    /// The line frequencies this plan produces, Hz.
    pub fn frequencies(&self) -> Vec<f64> {
        let df = self.df();
        (0..=self.window.len() / 2).map(|k| k as f64 * df).collect()
    }

    /// Line spacing, Hz.
    pub fn df(&self) -> f64 {
        1.0 / (self.window.len() as f64 * self.dt)
    }

    /// Welch PSD of `signal`. Errors on an empty or non-finite signal or one shorter than a
    /// segment.
    pub fn psd(&mut self, signal: &[f64]) -> Result<Psd> {
        self.psd_named(signal, "signal")
    }

    pub(crate) fn psd_named(&mut self, signal: &[f64], what: &'static str) -> Result<Psd> {
        check_signal(signal, what)?;
        let l = self.window.len();
        if l > signal.len() {
            return Err(DurabilityError::SegmentTooLong { segment: l, len: signal.len() });
        }
        let segments = (signal.len() - l) / self.hop + 1;
        let mut acc = vec![0.0; l / 2 + 1];
        for s in 0..segments {
            let seg = &signal[s * self.hop..s * self.hop + l];
            let m = seg.iter().sum::<f64>() / l as f64;
            for ((dst, &x), &w) in self.input.iter_mut().zip(seg).zip(&self.window) {
                *dst = (x - m) * w;
            }
            self.fft
                .process_with_scratch(&mut self.input, &mut self.spectrum, &mut self.scratch)
                .expect("buffers were made by the plan");
            for (a, c) in acc.iter_mut().zip(&self.spectrum) {
                *a += c.norm_sqr();
            }
        }
        let base = self.scale / segments as f64;
        let nyquist = if l.is_multiple_of(2) { Some(l / 2) } else { None };
        for (k, a) in acc.iter_mut().enumerate() {
            let c = if k == 0 || Some(k) == nyquist { 1.0 } else { 2.0 };
            *a *= c * base;
        }
        Ok(Psd { frequencies: self.frequencies(), values: acc, df: self.df(), segment_len: l, segments })
    }
}

/// Welch PSD of `signal` sampled every `dt` seconds with `segment_len`-sample Hann segments at
/// 50 % overlap (see the module doc for the scaling). Plans the FFT for this call only: use a
/// [`WelchPlan`] for many signals of one segment length.
pub fn welch_psd(signal: &[f64], dt: f64, segment_len: usize) -> Result<Psd> {
    WelchPlan::new(segment_len, dt)?.psd(signal)
}

/// Power of the response against the target in one frequency band.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BandError {
    /// Lower band edge, Hz (lines with `lo <= f`).
    pub lo: f64,
    /// Upper band edge, Hz (lines with `f < hi`; `f <= hi` for the last band).
    pub hi: f64,
    /// Number of PSD lines in the band.
    pub lines: usize,
    /// Sum of the target PSD over the band's lines.
    pub target_power: f64,
    /// Sum of the response PSD over the band's lines.
    pub response_power: f64,
    /// 10 log10(response_power / target_power), dB (-inf when the response has no power there,
    /// written as `null` in JSON).
    pub error_db: f64,
}

/// PSD error per band: for consecutive `band_edges` (Hz, at least two, strictly increasing),
/// 10 log10(sum response / sum target) over the lines of the band. The PSDs must share a
/// frequency grid; a band without lines or without target power is an error.
pub fn psd_band_errors_db(target: &Psd, response: &Psd, band_edges: &[f64]) -> Result<Vec<BandError>> {
    check_grid(target, response)?;
    check_edges(band_edges, "band edges")?;
    let nb = band_edges.len() - 1;
    (0..nb)
        .map(|b| {
            let (lo, hi) = (band_edges[b], band_edges[b + 1]);
            let last = b + 1 == nb;
            let (mut lines, mut t, mut r) = (0, 0.0, 0.0);
            for (k, &f) in target.frequencies.iter().enumerate() {
                if f >= lo && (f < hi || (last && f <= hi)) {
                    lines += 1;
                    t += target.values[k];
                    r += response.values[k];
                }
            }
            if lines == 0 {
                return Err(DurabilityError::EmptyBand { lo, hi });
            }
            if t <= 0.0 {
                return Err(DurabilityError::ZeroTargetPower { lo, hi });
            }
            Ok(BandError { lo, hi, lines, target_power: t, response_power: r, error_db: 10.0 * (r / t).log10() })
        })
        .collect()
}

/// The worst PSD line over a frequency range.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WorstLine {
    /// Frequency of the worst line, Hz.
    pub frequency: f64,
    /// Its signed error 10 log10(response / target), dB; the max abs error is `error_db.abs()`.
    pub error_db: f64,
}

/// Maximum absolute line-by-line PSD error 10 log10(response / target) over the lines with
/// `lo <= f <= hi` Hz. Errors if the range holds no line or a target line in it is zero (keep the
/// 0 Hz line, emptied by the mean removal, out of the range).
pub fn max_abs_psd_error_db(target: &Psd, response: &Psd, lo: f64, hi: f64) -> Result<WorstLine> {
    check_grid(target, response)?;
    if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
        return Err(DurabilityError::InvalidEdges { what: "frequency range", reason: "need finite lo <= hi" });
    }
    let mut worst: Option<WorstLine> = None;
    for (k, &f) in target.frequencies.iter().enumerate() {
        if f < lo || f > hi {
            continue;
        }
        let t = target.values[k];
        if t <= 0.0 {
            return Err(DurabilityError::ZeroTargetPower { lo: f, hi: f });
        }
        let e = 10.0 * (response.values[k] / t).log10();
        if worst.is_none_or(|w| e.abs() > w.error_db.abs()) {
            worst = Some(WorstLine { frequency: f, error_db: e });
        }
    }
    worst.ok_or(DurabilityError::EmptyBand { lo, hi })
}

fn check_grid(target: &Psd, response: &Psd) -> Result<()> {
    let same = target.values.len() == response.values.len()
        && target.frequencies.len() == target.values.len()
        && response.frequencies.len() == response.values.len()
        && (target.df - response.df).abs() <= 1e-12 * target.df.abs();
    if same {
        Ok(())
    } else {
        Err(DurabilityError::GridMismatch {
            target_lines: target.values.len(),
            target_df: target.df,
            response_lines: response.values.len(),
            response_df: response.df,
        })
    }
}

/// How far below its peak a target's PSD line may lie and still count as in the target's band
/// (the default range of the PSD error), dB.
pub const TARGET_BAND_DB: f64 = 30.0;

/// The target's band: from the first to the last line above 0 Hz whose PSD is within
/// [`TARGET_BAND_DB`] of the PSD's largest line. Lines far below the target's energy (a road
/// band-limited to 20 Hz, sampled at 100 Hz) hold ratios of two tiny numbers that would
/// otherwise dominate a worst-line PSD error.
pub fn target_band(target: &Psd) -> [f64; 2] {
    let v = &target.values;
    let peak = v.iter().skip(1).copied().fold(0.0_f64, f64::max);
    let floor = peak * 10f64.powf(-TARGET_BAND_DB / 10.0);
    let inside: Vec<usize> = (1..v.len()).filter(|&k| v[k] >= floor && v[k] > 0.0).collect();
    match (inside.first(), inside.last()) {
        (Some(&a), Some(&b)) => [target.frequencies[a], target.frequencies[b]],
        _ => [target.frequencies[1.min(v.len() - 1)], target.frequencies[v.len() - 1]],
    }
}

/// Default Welch segment: 1024 samples, or the largest power of two not above a shorter signal.
pub fn default_segment(samples: usize) -> usize {
    if samples >= 1024 {
        return 1024;
    }
    let mut s = 2;
    while s * 2 <= samples {
        s *= 2;
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn odd_segment_length_and_grid() {
        let x: Vec<f64> = (0..1000).map(|k| ((k * 7919) % 101) as f64 - 50.0).collect();
        let p = welch_psd(&x, 0.01, 99).unwrap();
        assert_eq!(p.values.len(), 50);
        assert_eq!(p.segments, (1000 - 99) / 49 + 1);
        assert!((p.df - 1.0 / 0.99).abs() < 1e-12);
        assert!(matches!(welch_psd(&x, 0.0, 64), Err(DurabilityError::InvalidParameter { .. })));
        assert!(matches!(welch_psd(&x, 0.01, 1), Err(DurabilityError::InvalidParameter { .. })));
    }

    #[test]
    fn band_errors_by_hand() {
        let t = Psd {
            frequencies: vec![0.0, 1.0, 2.0, 3.0],
            values: vec![1.0, 1.0, 2.0, 2.0],
            df: 1.0,
            segment_len: 6,
            segments: 1,
        };
        let r = Psd { values: vec![1.0, 2.0, 2.0, 0.2], ..t.clone() };
        let b = psd_band_errors_db(&t, &r, &[1.0, 2.0, 3.0]).unwrap();
        assert_eq!(b[0].lines, 1);
        assert!((b[0].error_db - 10.0 * 2f64.log10()).abs() < 1e-12);
        assert_eq!(b[1].lines, 2); // 2 and 3 Hz: the last band is closed
        assert!((b[1].error_db - 10.0 * (2.2f64 / 4.0).log10()).abs() < 1e-12);
        let w = max_abs_psd_error_db(&t, &r, 1.0, 3.0).unwrap();
        assert_eq!(w.frequency, 3.0);
        assert!((w.error_db + 10.0).abs() < 1e-12);
        assert!(matches!(psd_band_errors_db(&t, &r, &[1.2, 1.5]), Err(DurabilityError::EmptyBand { .. })));
        let short = Psd { frequencies: vec![0.0], values: vec![1.0], ..t.clone() };
        assert!(matches!(max_abs_psd_error_db(&t, &short, 0.0, 1.0), Err(DurabilityError::GridMismatch { .. })));
    }
}
