//! Rainflow cycle counting per ASTM E1049-85, section 5.4.4 ("rainflow counting", for a load
//! history that may start anywhere, i.e. not rearranged to begin at its largest peak or valley).
//!
//! Two stages:
//!
//! 1. **Turning points** ([`turning_points`], [`TurningPoints`]): the first sample is kept as the
//!    starting point; repeated equal samples and samples that continue a rise or a fall are dropped,
//!    so only strict reversals remain; the last extreme reached is kept as the final point. An
//!    optional hysteresis gate `min_range` (default 0 = no gate) confirms a reversal only once the
//!    signal has come back from the candidate peak (or valley) by at least `min_range`, so every
//!    range between successive turning points is at least `min_range` and smaller wiggles vanish.
//! 2. **The standard's three-point rule** ([`count_turning_points`]), on a stack of the points not
//!    yet discarded. Let X be the range formed by the newest two points and Y the range formed by the
//!    two points before it (Y is adjacent to X). While at least three points are on the stack and
//!    |X| >= |Y|: if Y contains the starting point S (the oldest point still on the stack), Y is
//!    counted as **one half cycle**, its first point is discarded and S moves to Y's second point;
//!    otherwise Y is counted as **one cycle** and both of its points are discarded. When the data are
//!    exhausted, **every range left on the stack (the residue) counts as one half cycle**.
//!
//! Each point is pushed and popped at most once, so the count is O(n) in time with a `Vec` stack
//! whose size is the residue (small for random loading). A cycle's `range` is |a - b| and its
//! `mean` is (a + b) / 2 for its two points a and b.
//!
//! Invariant (checked by the tests): with N turning points, `2 * full + half == N - 1`, i.e. the
//! counts sum to (N - 1) / 2, because a full cycle discards two points, a half cycle of step 5
//! discards one, and the residue of r points yields r - 1 half cycles.

use serde::{Deserialize, Serialize};

use crate::error::{check_param, check_signal, DurabilityError, Result};

/// One counted cycle: its range (peak to valley), mean level, and count (0.5 for a half cycle,
/// 1.0 for a full cycle).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Cycle {
    /// |a - b|, same unit as the signal.
    pub range: f64,
    /// (a + b) / 2.
    pub mean: f64,
    /// 0.5 (half cycle) or 1.0 (full cycle).
    pub count: f64,
}

/// Streaming turning-point extraction over any sequence of samples (see the module doc for the
/// rule); used by [`rainflow`] and by the fatigue damage spectrum so that no intermediate buffer
/// of the signal's length is needed. Samples are assumed finite (the public functions check).
#[derive(Debug, Clone)]
pub struct TurningPoints<I> {
    iter: I,
    gate: f64,
    state: Tp,
}

#[derive(Debug, Clone, Copy)]
enum Tp {
    Start,
    Flat(f64),
    Up(f64),
    Down(f64),
    Done,
}

impl<I: Iterator<Item = f64>> TurningPoints<I> {
    /// Wraps `samples`; `min_range` is the hysteresis gate (0 = keep every strict reversal).
    /// A negative or NaN gate acts as 0.
    pub fn new(samples: I, min_range: f64) -> Self {
        let gate = if min_range > 0.0 { min_range } else { 0.0 };
        TurningPoints { iter: samples, gate, state: Tp::Start }
    }
}

impl<I: Iterator<Item = f64>> Iterator for TurningPoints<I> {
    type Item = f64;

    fn next(&mut self) -> Option<f64> {
        let gate = self.gate;
        loop {
            match self.state {
                Tp::Start => match self.iter.next() {
                    Some(x0) => {
                        self.state = Tp::Flat(x0);
                        return Some(x0);
                    }
                    None => {
                        self.state = Tp::Done;
                        return None;
                    }
                },
                Tp::Flat(origin) => loop {
                    match self.iter.next() {
                        Some(x) if x > origin && x - origin >= gate => {
                            self.state = Tp::Up(x);
                            break;
                        }
                        Some(x) if x < origin && origin - x >= gate => {
                            self.state = Tp::Down(x);
                            break;
                        }
                        Some(_) => {}
                        None => {
                            self.state = Tp::Done;
                            return None;
                        }
                    }
                },
                Tp::Up(mut cand) => {
                    for x in self.iter.by_ref() {
                        if x > cand {
                            cand = x;
                        } else if x < cand && cand - x >= gate {
                            self.state = Tp::Down(x);
                            return Some(cand);
                        }
                    }
                    self.state = Tp::Done;
                    return Some(cand);
                }
                Tp::Down(mut cand) => {
                    for x in self.iter.by_ref() {
                        if x < cand {
                            cand = x;
                        } else if x > cand && x - cand >= gate {
                            self.state = Tp::Up(x);
                            return Some(cand);
                        }
                    }
                    self.state = Tp::Done;
                    return Some(cand);
                }
                Tp::Done => return None,
            }
        }
    }
}

/// The turning points (peaks and valleys) of `signal`, first and last extreme included, with the
/// hysteresis gate `min_range` (0 = none). Errors on an empty or non-finite signal or a negative
/// or non-finite gate.
pub fn turning_points(signal: &[f64], min_range: f64) -> Result<Vec<f64>> {
    check_signal(signal, "signal")?;
    check_gate(min_range)?;
    Ok(TurningPoints::new(signal.iter().copied(), min_range).collect())
}

/// Rainflow count of `signal` (ASTM E1049-85 5.4.4, residue as half cycles), without gate.
pub fn rainflow(signal: &[f64]) -> Result<Vec<Cycle>> {
    rainflow_with_gate(signal, 0.0)
}

/// Rainflow count of `signal` after turning-point extraction with hysteresis gate `min_range`.
pub fn rainflow_with_gate(signal: &[f64], min_range: f64) -> Result<Vec<Cycle>> {
    check_signal(signal, "signal")?;
    check_gate(min_range)?;
    let mut cycles = Vec::new();
    let mut stack = Vec::new();
    count_cycles(TurningPoints::new(signal.iter().copied(), min_range), &mut stack, |range, mean, count| {
        cycles.push(Cycle { range, mean, count })
    });
    Ok(cycles)
}

/// The standard's three-point counting applied directly to a sequence of peaks and valleys
/// (e.g. from [`turning_points`]); the points are used as given, not filtered again.
pub fn count_turning_points(points: &[f64]) -> Result<Vec<Cycle>> {
    check_signal(points, "turning points")?;
    let mut cycles = Vec::new();
    let mut stack = Vec::new();
    count_cycles(points.iter().copied(), &mut stack, |range, mean, count| cycles.push(Cycle { range, mean, count }));
    Ok(cycles)
}

fn check_gate(min_range: f64) -> Result<()> {
    check_param("min_range", min_range, min_range >= 0.0, "the hysteresis gate must be finite and >= 0")
}

/// The stack algorithm of ASTM E1049-85 5.4.4 over `points`, calling `emit(range, mean, count)`
/// for each counted (half) cycle in the order the standard counts them. `stack` is working
/// memory (cleared first) so that repeated calls need not allocate.
pub(crate) fn count_cycles<I, F>(points: I, stack: &mut Vec<f64>, mut emit: F)
where
    I: Iterator<Item = f64>,
    F: FnMut(f64, f64, f64),
{
    stack.clear();
    for p in points {
        stack.push(p);
        // Step 2-5: compare X (newest range) with Y (the one before it).
        while stack.len() >= 3 {
            let n = stack.len();
            let (a, b, c) = (stack[n - 3], stack[n - 2], stack[n - 1]);
            let y = (a - b).abs();
            let x = (b - c).abs();
            if x < y {
                break;
            }
            if n == 3 {
                // Y = (stack[0], stack[1]) contains S, the oldest point still on the stack.
                emit(y, 0.5 * (a + b), 0.5);
                stack.remove(0);
            } else {
                emit(y, 0.5 * (a + b), 1.0);
                stack.truncate(n - 3);
                stack.push(c);
            }
        }
    }
    // Step 6: the residue's ranges are half cycles.
    for w in stack.windows(2) {
        emit((w[0] - w[1]).abs(), 0.5 * (w[0] + w[1]), 0.5);
    }
}

/// Bin specification for the histograms: `Count(n)` uniform bins over the data's span
/// ([0, max range] for ranges, [min mean, max mean] for means; a zero span becomes a span of 1
/// starting at its value), or explicit strictly increasing `Edges`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Bins {
    /// This many uniform bins over the data's span.
    Count(usize),
    /// Explicit edges, at least two, finite and strictly increasing.
    Edges(Vec<f64>),
}

/// A 1-D histogram of cycle counts: bin i is [edges\[i\], edges\[i+1\]) (the last bin also holds its
/// upper edge); `outside` sums the counts of cycles beyond the edges.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Histogram {
    /// Bin edges (bins + 1 values).
    pub edges: Vec<f64>,
    /// Summed cycle counts per bin.
    pub counts: Vec<f64>,
    /// Summed counts that fell outside the edges.
    pub outside: f64,
}

/// A range-mean matrix (2-D histogram) of cycle counts: `counts[i][j]` holds the cycles whose range
/// falls in range bin i and mean in mean bin j (bins as in [`Histogram`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Histogram2d {
    /// Range bin edges.
    pub range_edges: Vec<f64>,
    /// Mean bin edges.
    pub mean_edges: Vec<f64>,
    /// Summed counts, indexed `[range bin][mean bin]`.
    pub counts: Vec<Vec<f64>>,
    /// Summed counts that fell outside the edges in either direction.
    pub outside: f64,
}

/// Histogram of cycle ranges (count-weighted), the usual "range spectrum" of a rainflow count.
pub fn range_histogram(cycles: &[Cycle], bins: &Bins) -> Result<Histogram> {
    let edges = resolve_edges(bins, cycles.iter().map(|c| c.range), Some(0.0))?;
    let mut counts = vec![0.0; edges.len() - 1];
    let mut outside = 0.0;
    for c in cycles {
        match bin_index(&edges, c.range) {
            Some(i) => counts[i] += c.count,
            None => outside += c.count,
        }
    }
    Ok(Histogram { edges, counts, outside })
}

/// Range-mean matrix of the cycles (count-weighted), for mean-stress-aware damage models.
pub fn range_mean_histogram(cycles: &[Cycle], range_bins: &Bins, mean_bins: &Bins) -> Result<Histogram2d> {
    let range_edges = resolve_edges(range_bins, cycles.iter().map(|c| c.range), Some(0.0))?;
    let mean_edges = resolve_edges(mean_bins, cycles.iter().map(|c| c.mean), None)?;
    let mut counts = vec![vec![0.0; mean_edges.len() - 1]; range_edges.len() - 1];
    let mut outside = 0.0;
    for c in cycles {
        match (bin_index(&range_edges, c.range), bin_index(&mean_edges, c.mean)) {
            (Some(i), Some(j)) => counts[i][j] += c.count,
            _ => outside += c.count,
        }
    }
    Ok(Histogram2d { range_edges, mean_edges, counts, outside })
}

/// Edges for `bins` over the finite values of `data`; `lo` fixes the lower end (0 for ranges).
fn resolve_edges(bins: &Bins, data: impl Iterator<Item = f64>, lo: Option<f64>) -> Result<Vec<f64>> {
    match bins {
        Bins::Count(0) => Err(DurabilityError::InvalidEdges { what: "bins", reason: "at least one bin is needed" }),
        Bins::Count(n) => {
            let (mut min, mut max) = (f64::INFINITY, f64::NEG_INFINITY);
            for v in data.filter(|v| v.is_finite()) {
                min = min.min(v);
                max = max.max(v);
            }
            let lo = match lo {
                Some(lo) => lo,
                None if min.is_finite() => min,
                None => 0.0,
            };
            let hi = if max.is_finite() && max > lo { max } else { lo + 1.0 };
            let n = *n;
            let mut edges: Vec<f64> = (0..=n).map(|i| lo + (hi - lo) * i as f64 / n as f64).collect();
            edges[n] = hi;
            Ok(edges)
        }
        Bins::Edges(e) => {
            check_edges(e, "bin edges")?;
            Ok(e.clone())
        }
    }
}

/// Checks that `edges` has at least two finite, strictly increasing values.
pub(crate) fn check_edges(edges: &[f64], what: &'static str) -> Result<()> {
    if edges.len() < 2 {
        return Err(DurabilityError::InvalidEdges { what, reason: "at least two edges are needed" });
    }
    if edges.iter().any(|e| !e.is_finite()) {
        return Err(DurabilityError::InvalidEdges { what, reason: "edges must be finite" });
    }
    if edges.windows(2).any(|w| w[1] <= w[0]) {
        return Err(DurabilityError::InvalidEdges { what, reason: "edges must be strictly increasing" });
    }
    Ok(())
}

/// Bin of `v` in `edges` ([e_i, e_{i+1}), last bin closed), or None outside (or NaN).
fn bin_index(edges: &[f64], v: f64) -> Option<usize> {
    let last = *edges.last()?;
    if !(v >= edges[0] && v <= last) {
        return None;
    }
    let k = edges.partition_point(|&e| e <= v);
    Some(if k >= edges.len() { edges.len() - 2 } else { k - 1 })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn turning_points_drop_repeats_and_non_reversals() {
        let x = [0.0, 1.0, 2.0, 2.0, 1.0, 1.0, 3.0, 3.0];
        assert_eq!(turning_points(&x, 0.0).unwrap(), vec![0.0, 2.0, 1.0, 3.0]);
        assert_eq!(turning_points(&[4.0, 4.0, 4.0], 0.0).unwrap(), vec![4.0]);
    }

    #[test]
    fn gate_drops_small_reversals() {
        let x = [0.0, 5.0, 4.5, 6.0, 1.0, 1.2, 0.5, 3.0];
        assert_eq!(turning_points(&x, 1.0).unwrap(), vec![0.0, 6.0, 0.5, 3.0]);
        assert_eq!(turning_points(&x, 0.0).unwrap(), vec![0.0, 5.0, 4.5, 6.0, 1.0, 1.2, 0.5, 3.0]);
    }

    #[test]
    fn stack_algorithm_on_the_standard_example_in_counting_order() {
        // ASTM E1049-85 Fig. 6: A..I = -2, 1, -3, 5, -1, 3, -4, 4, -2 (see tests/rainflow.rs).
        let c = count_turning_points(&[-2.0, 1.0, -3.0, 5.0, -1.0, 3.0, -4.0, 4.0, -2.0]).unwrap();
        let got: Vec<(f64, f64)> = c.iter().map(|c| (c.range, c.count)).collect();
        let want = [(3.0, 0.5), (4.0, 0.5), (4.0, 1.0), (8.0, 0.5), (9.0, 0.5), (8.0, 0.5), (6.0, 0.5)];
        assert_eq!(got, want);
        assert_eq!(c[2].mean, 1.0); // E-F = -1..3
    }

    #[test]
    fn histograms() {
        let cycles = [
            Cycle { range: 1.0, mean: 0.0, count: 1.0 },
            Cycle { range: 2.0, mean: 1.0, count: 0.5 },
            Cycle { range: 4.0, mean: -1.0, count: 0.5 },
        ];
        let h = range_histogram(&cycles, &Bins::Count(4)).unwrap();
        assert_eq!(h.edges, vec![0.0, 1.0, 2.0, 3.0, 4.0]);
        assert_eq!(h.counts, vec![0.0, 1.0, 0.5, 0.5]);
        assert_eq!(h.outside, 0.0);
        let h = range_histogram(&cycles, &Bins::Edges(vec![0.0, 1.5, 3.0])).unwrap();
        assert_eq!(h.counts, vec![1.0, 0.5]);
        assert_eq!(h.outside, 0.5);
        let m = range_mean_histogram(&cycles, &Bins::Count(2), &Bins::Count(2)).unwrap();
        assert_eq!(m.mean_edges, vec![-1.0, 0.0, 1.0]);
        assert_eq!(m.counts, vec![vec![0.0, 1.0], vec![0.5, 0.5]]);
        assert!(range_histogram(&cycles, &Bins::Count(0)).is_err());
        assert!(range_histogram(&cycles, &Bins::Edges(vec![0.0, 0.0])).is_err());
        let empty = range_histogram(&[], &Bins::Count(2)).unwrap();
        assert_eq!(empty.edges, vec![0.0, 0.5, 1.0]);
    }
}
