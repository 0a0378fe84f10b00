//! The timing histograms the recorder keeps (contract names, `docs/run-directory.md`), which of
//! them a mode fills, and their percentile distribution text.

use hdrhistogram::Histogram;
use rigloop_launch::Mode;
use std::fmt::Write as _;

/// The timing histograms (contract names), in index order.
pub const HISTOGRAMS: [&str; 5] =
    ["drive_latency", "response_latency", "plant_block_compute", "estimator_correction", "paced_lateness"];
pub const DRIVE: usize = 0;
pub const RESPONSE: usize = 1;
pub const COMPUTE: usize = 2;
pub const CORRECTION: usize = 3;
pub const LATENESS: usize = 4;

/// Largest value a histogram tracks (ns); larger values are clamped to it.
pub const HIGHEST_NS: u64 = 3_600_000_000_000;

/// A fresh histogram: 1 ns .. [`HIGHEST_NS`], 3 significant digits, fully preallocated.
pub fn new_histogram() -> Histogram<u64> {
    Histogram::new_with_bounds(1, HIGHEST_NS, 3).expect("valid histogram bounds")
}

/// HdrHistogram's percentile distribution text (as Java's `outputPercentileDistribution` with 5
/// ticks per half distance and a value scale of 1: values in ns).
pub fn percentile_text(h: &Histogram<u64>) -> String {
    let mut s = String::from("       Value     Percentile TotalCount 1/(1-Percentile)\n\n");
    let mut total = 0u64;
    if h.is_empty() {
        return s;
    }
    for v in h.iter_quantiles(5) {
        total += v.count_since_last_iteration();
        let q = v.quantile_iterated_to();
        let value = v.value_iterated_to() as f64;
        if q < 1.0 {
            let _ = writeln!(s, "{value:12.3} {q:2.12} {total:10} {:14.2}", 1.0 / (1.0 - q));
        } else {
            let _ = writeln!(s, "{value:12.3} {q:2.12} {total:10}");
        }
    }
    let _ = writeln!(s, "#[Mean    = {:12.3}, StdDeviation   = {:12.3}]", h.mean(), h.stdev());
    let _ = writeln!(s, "#[Max     = {:12.3}, Total count    = {:12}]", h.max() as f64, h.len());
    let _ = writeln!(s, "#[Buckets = {:12}, SubBuckets     = {:12}]", h.buckets(), h.distinct_values());
    s
}

/// The histograms a mode fills (indices into [`HISTOGRAMS`]).
pub fn used(mode: Mode) -> &'static [usize] {
    match mode {
        Mode::Free => &[DRIVE, RESPONSE, COMPUTE, CORRECTION],
        Mode::Paced => &[DRIVE, RESPONSE, COMPUTE, CORRECTION, LATENESS],
    }
}
