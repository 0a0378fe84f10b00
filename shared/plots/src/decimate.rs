//! Min/max decimation: shrinks a long signal to about one point pair per pixel
//! column while keeping every visible peak, so signal SVGs stay small.

/// Number of min/max buckets used when decimating a long signal for drawing: about one
/// per horizontal pixel of a panel, so every peak that would be visible is kept.
pub const DECIMATION_BUCKETS: usize = 1000;

/// Decimates `samples` for drawing: splits them into `buckets` consecutive buckets and
/// keeps, per bucket, the minimum and the maximum (in sample order), so every peak
/// survives while the point count stays at most `2 * buckets`.
///
/// Returns `(sample index, value)` pairs. Signals of at most `2 * buckets` samples are
/// returned unchanged (non-finite values included, so they show as gaps). A bucket
/// with no finite sample yields one NaN point, keeping the gap visible.
pub fn decimate_min_max(samples: &[f64], buckets: usize) -> Vec<(usize, f64)> {
    let buckets = buckets.max(1);
    if samples.len() <= 2 * buckets {
        return samples.iter().copied().enumerate().collect();
    }
    let n = samples.len();
    let mut out = Vec::with_capacity(2 * buckets);
    for b in 0..buckets {
        let start = b * n / buckets;
        let end = ((b + 1) * n / buckets).min(n);
        let mut min: Option<(usize, f64)> = None;
        let mut max: Option<(usize, f64)> = None;
        for (i, &v) in samples[start..end].iter().enumerate() {
            if !v.is_finite() {
                continue;
            }
            if min.is_none_or(|(_, m)| v < m) {
                min = Some((start + i, v));
            }
            if max.is_none_or(|(_, m)| v > m) {
                max = Some((start + i, v));
            }
        }
        match (min, max) {
            (Some(lo), Some(hi)) if lo.0 == hi.0 => out.push(lo),
            (Some(lo), Some(hi)) if lo.0 < hi.0 => out.extend([lo, hi]),
            (Some(lo), Some(hi)) => out.extend([hi, lo]),
            _ => out.push((start, f64::NAN)),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The target signal of the figure tests: two sines, 512 samples per second.
    fn long_signal(n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| {
                let t = i as f64 / 512.0;
                (t * 3.1).sin() * 2.0 + (t * 17.0).sin() * 0.5
            })
            .collect()
    }

    #[test]
    fn decimation_keeps_global_extremes_and_bounds_size() {
        let mut signal = long_signal(65_536);
        signal[12_345] = 50.0;
        signal[54_321] = -40.0;
        signal[100] = f64::NAN;
        let d = decimate_min_max(&signal, 1000);
        assert!(d.len() <= 2000, "{} points", d.len());
        let max = d.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
        let min = d.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
        assert_eq!(max, 50.0);
        assert_eq!(min, -40.0);
        assert!(d.contains(&(12_345, 50.0)) && d.contains(&(54_321, -40.0)));
        assert!(d.windows(2).all(|w| w[0].0 < w[1].0), "indices in order");
        // Short signals pass through unchanged; all-NaN buckets become one gap point.
        assert_eq!(decimate_min_max(&[1.0, 2.0], 1000), vec![(0, 1.0), (1, 2.0)]);
        let nan = vec![f64::NAN; 10];
        let d = decimate_min_max(&nan, 2);
        assert_eq!(d.len(), 2);
        assert!(d.iter().all(|p| p.1.is_nan()));
        assert!(decimate_min_max(&[], 0).is_empty());
    }
}
