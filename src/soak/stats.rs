//! The soak's figures, kept in constant memory however long it runs: least-squares slopes
//! accumulated point by point (resident memory and open files against time), and the drive
//! latency of every campaign merged into one HdrHistogram from the campaigns' interval logs (its
//! percentiles are [`rigloop_rundir::TimingStats`], the one percentile type).

use hdrhistogram::serialization::interval_log::{IntervalLogIterator, LogEntry};
use hdrhistogram::serialization::Deserializer;
use hdrhistogram::Histogram;
use std::path::Path;

/// An ordinary least-squares line `y = a + b x` fitted to points added one at a time (sums
/// only, no points kept). x is shifted by the first point's x so the sums stay well conditioned.
#[derive(Debug, Clone, Default)]
pub struct Regression {
    n: f64,
    x0: Option<f64>,
    sx: f64,
    sy: f64,
    sxx: f64,
    sxy: f64,
}

impl Regression {
    /// Adds the point `(x, y)`.
    pub fn add(&mut self, x: f64, y: f64) {
        let x0 = *self.x0.get_or_insert(x);
        let x = x - x0;
        self.n += 1.0;
        self.sx += x;
        self.sy += y;
        self.sxx += x * x;
        self.sxy += x * y;
    }

    /// Points added.
    pub fn count(&self) -> u64 {
        self.n as u64
    }

    /// The slope `b`; `None` with fewer than two points or when every x is the same.
    pub fn slope(&self) -> Option<f64> {
        let d = self.n * self.sxx - self.sx * self.sx;
        if self.n < 2.0 || d.abs() <= f64::EPSILON * self.n * self.sxx.max(1.0) {
            return None;
        }
        Some((self.n * self.sxy - self.sx * self.sy) / d)
    }
}

/// A histogram with the recorder's range (1 ns to one hour, 3 significant digits), so the
/// campaigns' histograms add into it without resizing.
pub fn latency_histogram() -> Histogram<u64> {
    Histogram::new_with_bounds(1, 3_600_000_000_000, 3).expect("valid histogram bounds")
}

/// Adds every interval tagged `tag` of the interval log `path` (a campaign's
/// `histograms/timing.hlog`) into `into`; returns the number of values added. Errors name the
/// file.
pub fn add_hlog(path: &Path, tag: &str, into: &mut Histogram<u64>) -> Result<u64, String> {
    use base64::Engine as _;
    let bytes = std::fs::read(path).map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
    let mut de = Deserializer::new();
    let mut added = 0;
    for entry in IntervalLogIterator::new(&bytes) {
        let entry = entry.map_err(|e| format!("{}: not an interval log: {e:?}", path.display()))?;
        let LogEntry::Interval(iv) = entry else { continue };
        if iv.tag().map(|t| t.as_str()) != Some(tag) {
            continue;
        }
        let raw = base64::engine::general_purpose::STANDARD
            .decode(iv.encoded_histogram())
            .map_err(|e| format!("{}: an interval is not base64: {e}", path.display()))?;
        let h: Histogram<u64> = de
            .deserialize(&mut raw.as_slice())
            .map_err(|e| format!("{}: an interval histogram is malformed: {e:?}", path.display()))?;
        added += h.len();
        into.add(&h).map_err(|e| format!("{}: cannot add an interval: {e:?}", path.display()))?;
    }
    Ok(added)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rigloop_rundir::TimingStats;

    #[test]
    fn slope_of_a_line_and_of_noise() {
        let mut r = Regression::default();
        assert_eq!(r.slope(), None);
        for i in 0..100 {
            r.add(1000.0 + i as f64, 5.0 + 3.0 * i as f64);
        }
        assert!((r.slope().unwrap() - 3.0).abs() < 1e-9);
        // alternating around a constant: no trend
        let mut r = Regression::default();
        for i in 0..1000 {
            r.add(i as f64, if i % 2 == 0 { 10.0 } else { 12.0 });
        }
        assert!(r.slope().unwrap().abs() < 1e-2);
        // one x only: no slope
        let mut r = Regression::default();
        r.add(1.0, 1.0);
        r.add(1.0, 2.0);
        assert_eq!(r.slope(), None);
        assert_eq!(r.count(), 2);
    }

    #[test]
    fn percentiles() {
        let mut h = latency_histogram();
        assert_eq!(TimingStats::of_recorded(&h), None);
        for v in 1..=1000u64 {
            h.record(v * 1000).unwrap();
        }
        let l = TimingStats::of_recorded(&h).unwrap();
        assert_eq!(l.count, 1000);
        assert!((499_000..=501_000).contains(&l.p50_ns), "{l:?}");
        assert!(l.p999_ns <= l.max_ns && l.max_ns >= 999_000);
    }
}
