//! Rainflow counting: the ASTM E1049-85 worked example, slow reference counters, the counting
//! invariant, time reversal, the hysteresis gate and the histograms.

mod common;

use std::collections::BTreeMap;

use proptest::prelude::*;
use rigloop_durability::{
    count_turning_points, rainflow, rainflow_with_gate, range_histogram, range_mean_histogram, turning_points, Bins,
    Cycle, DurabilityError,
};

/// Total count per range, keyed by the range's bit pattern (ranges are compared exactly).
fn totals_by_range(cycles: &[Cycle]) -> BTreeMap<u64, f64> {
    let mut m = BTreeMap::new();
    for c in cycles {
        *m.entry(c.range.to_bits()).or_insert(0.0) += c.count;
    }
    m
}

/// Total count per (range, mean).
fn totals_by_range_mean(cycles: &[(f64, f64, f64)]) -> BTreeMap<(u64, u64), f64> {
    let mut m = BTreeMap::new();
    for &(range, mean, count) in cycles {
        *m.entry((range.to_bits(), mean.to_bits())).or_insert(0.0) += count;
    }
    m
}

fn triples(cycles: &[Cycle]) -> Vec<(f64, f64, f64)> {
    cycles.iter().map(|c| (c.range, c.mean, c.count)).collect()
}

/// ASTM E1049-85, Fig. 6 and Table 4 (rainflow counting, 5.4.4). The history
/// A..I = -2, 1, -3, 5, -1, 3, -4, 4, -2 counted by hand with the standard's steps (X = newest
/// range, Y = the previous one, S = starting point):
///   read A, B: fewer than three points.
///   read C: Y = |A-B| = 3, X = |B-C| = 4 >= Y, Y contains S = A: half cycle of 3, discard A, S = B.
///   read D: Y = |B-C| = 4, X = |C-D| = 8 >= Y, Y contains S = B: half cycle of 4, discard B, S = C.
///   read E: Y = |C-D| = 8, X = |D-E| = 6 < Y.
///   read F: Y = |D-E| = 6, X = |E-F| = 4 < Y.
///   read G: Y = |E-F| = 4, X = |F-G| = 7 >= Y, S not in Y: one cycle of 4 (E-F), discard E, F;
///           then Y = |C-D| = 8, X = |D-G| = 9 >= Y, Y contains S = C: half cycle of 8, S = D.
///   read H: Y = |D-G| = 9, X = |G-H| = 8 < Y.
///   read I: Y = |G-H| = 8, X = |H-I| = 6 < Y.
///   end: residue D-G = 9, G-H = 8, H-I = 6 are half cycles.
/// Totals: 3: 0.5, 4: 0.5 + 1 = 1.5, 6: 0.5, 8: 0.5 + 0.5 = 1.0, 9: 0.5 -- Table 4 of the standard.
#[test]
fn astm_e1049_worked_example_exact() {
    let history = [-2.0, 1.0, -3.0, 5.0, -1.0, 3.0, -4.0, 4.0, -2.0];
    let cycles = rainflow(&history).unwrap();
    let want: BTreeMap<u64, f64> = [(3.0, 0.5), (4.0, 1.5), (6.0, 0.5), (8.0, 1.0), (9.0, 0.5)]
        .iter()
        .map(|&(r, n)| (f64::to_bits(r), n))
        .collect();
    assert_eq!(totals_by_range(&cycles), want);
    // And cycle by cycle, in the order the standard counts them, with their means.
    let got = triples(&cycles);
    let order = [
        (3.0, -0.5, 0.5), // A-B
        (4.0, -1.0, 0.5), // B-C
        (4.0, 1.0, 1.0),  // E-F
        (8.0, 1.0, 0.5),  // C-D
        (9.0, 0.5, 0.5),  // D-G
        (8.0, 0.0, 0.5),  // G-H
        (6.0, 1.0, 0.5),  // H-I
    ];
    assert_eq!(got, order);
    // The same history with repeated samples and non-reversals in it counts the same.
    let padded = [-2.0, -2.0, 0.0, 1.0, -3.0, -3.0, 5.0, 2.0, -1.0, 3.0, -4.0, 0.0, 4.0, -2.0, -2.0];
    assert_eq!(triples(&rainflow(&padded).unwrap()), order);
}

/// Turning points the slow way: drop consecutive duplicates, then keep the first and last
/// samples and every sample whose neighbours are both below or both above it.
fn reference_turning_points(x: &[f64]) -> Vec<f64> {
    let mut d: Vec<f64> = Vec::new();
    for &v in x {
        if d.last() != Some(&v) {
            d.push(v);
        }
    }
    if d.len() <= 2 {
        return d;
    }
    let mut out = vec![d[0]];
    for i in 1..d.len() - 1 {
        if (d[i] - d[i - 1]) * (d[i + 1] - d[i]) < 0.0 {
            out.push(d[i]);
        }
    }
    out.push(d[d.len() - 1]);
    out
}

/// ASTM E1049-85 5.4.4 transliterated step by step: the points not yet discarded are kept as
/// indices into `p` in a Vec with removals, S is an explicit index, and "Y contains S" is
/// checked literally. Returns (range, mean, count) in counting order.
fn reference_astm(p: &[f64]) -> Vec<(f64, f64, f64)> {
    let mut out = Vec::new();
    let mut live: Vec<usize> = Vec::new();
    let mut s = 0usize; // the starting point, an index into p
    for i in 0..p.len() {
        // Step 1: read the next peak or valley.
        live.push(i);
        loop {
            // Step 2: fewer than three points -> read the next one.
            if live.len() < 3 {
                break;
            }
            let (a, b, c) = (live[live.len() - 3], live[live.len() - 2], live[live.len() - 1]);
            let y = (p[a] - p[b]).abs();
            let x = (p[b] - p[c]).abs();
            // Step 3: X < Y -> read the next point.
            if x < y {
                break;
            }
            let mean = (p[a] + p[b]) / 2.0;
            if a == s || b == s {
                // Step 5: half cycle, discard the first point of Y, S moves to its second point.
                out.push((y, mean, 0.5));
                live.retain(|&k| k != a);
                s = b;
            } else {
                // Step 4: one cycle, discard both points of Y.
                out.push((y, mean, 1.0));
                live.retain(|&k| k != a && k != b);
            }
        }
    }
    // Step 6: the ranges not yet counted are half cycles.
    for w in live.windows(2) {
        out.push(((p[w[0]] - p[w[1]]).abs(), (p[w[0]] + p[w[1]]) / 2.0, 0.5));
    }
    out
}

/// The textbook four-point method, restarting from the beginning after every removal: find the
/// first four consecutive points whose inner range is <= both outer ranges, count the inner range
/// as a cycle and remove its two points; when none is left, the residue's ranges are half
/// cycles. A different algorithm from the standard's, so it is compared by total count per
/// (range, mean): where the standard meets X == Y at the start it counts two half cycles with the
/// same range and mean where this method counts one cycle.
fn reference_four_point(p: &[f64]) -> Vec<(f64, f64, f64)> {
    let mut v = p.to_vec();
    let mut out = Vec::new();
    'restart: loop {
        for i in 0..v.len().saturating_sub(3) {
            let inner = (v[i + 1] - v[i + 2]).abs();
            if inner <= (v[i] - v[i + 1]).abs() && inner <= (v[i + 2] - v[i + 3]).abs() {
                out.push((inner, (v[i + 1] + v[i + 2]) / 2.0, 1.0));
                v.drain(i + 1..i + 3);
                continue 'restart;
            }
        }
        break;
    }
    for w in v.windows(2) {
        out.push(((w[0] - w[1]).abs(), (w[0] + w[1]) / 2.0, 0.5));
    }
    out
}

/// Whether all differences |x_i - x_j| (i < j) are distinct: no two ranges can tie.
fn all_ranges_distinct(x: &[f64]) -> bool {
    let mut d: Vec<u64> = Vec::new();
    for i in 0..x.len() {
        for j in i + 1..x.len() {
            d.push((x[i] - x[j]).abs().to_bits());
        }
    }
    let n = d.len();
    d.sort_unstable();
    d.dedup();
    d.len() == n
}

fn signals() -> impl Strategy<Value = Vec<f64>> {
    prop_oneof![
        prop::collection::vec((-5i32..=5).prop_map(f64::from), 0..200),
        prop::collection::vec(-100.0f64..100.0, 0..200),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    /// The O(n) counter equals the step-by-step transliteration of the standard exactly (same
    /// cycles, same order), and the four-point reference in total count per (range, mean).
    #[test]
    fn equals_the_reference_counters(x in signals()) {
        if x.is_empty() {
            let empty = matches!(rainflow(&x), Err(DurabilityError::Empty { .. }));
            prop_assert!(empty);
            return Ok(());
        }
        let tp = reference_turning_points(&x);
        prop_assert_eq!(&turning_points(&x, 0.0).unwrap(), &tp);
        let got = triples(&rainflow(&x).unwrap());
        prop_assert_eq!(&got, &reference_astm(&tp));
        prop_assert_eq!(&triples(&count_turning_points(&tp).unwrap()), &got);
        prop_assert_eq!(totals_by_range_mean(&got), totals_by_range_mean(&reference_four_point(&tp)));
    }

    /// Every turning point is consumed exactly once: a full cycle discards two points, a half
    /// cycle of step 5 discards one, and a residue of r points leaves r - 1 half cycles, so
    /// 2 * full + half = N - 1 for N turning points (the counts sum to (N - 1) / 2). Every range
    /// is > 0 (consecutive turning points differ, and a removal never joins equal points).
    #[test]
    fn each_turning_point_is_consumed_once(x in signals()) {
        prop_assume!(!x.is_empty());
        let n = turning_points(&x, 0.0).unwrap().len();
        let cycles = rainflow(&x).unwrap();
        let full = cycles.iter().filter(|c| c.count == 1.0).count();
        let half = cycles.iter().filter(|c| c.count == 0.5).count();
        prop_assert_eq!(full + half, cycles.len());
        prop_assert_eq!(2 * full + half, n - 1);
        prop_assert_eq!(cycles.iter().map(|c| c.count).sum::<f64>(), (n - 1) as f64 / 2.0);
        prop_assert!(cycles.iter().all(|c| c.range > 0.0));
    }

    /// "A signal and its time reversal give the same cycle counts". What holds, and is asserted:
    /// the total count per (range, mean) is the same for the signal and its reversal, always.
    /// The split into full and half cycles is the same too when no two ranges tie (asserted on
    /// such sequences, i.e. almost all float ones), but not in general: where the standard meets
    /// X == Y with Y at the start it counts two half cycles of equal range and mean, and the
    /// reversed history may meet the same pair as one full cycle (a 7-valued integer history of
    /// a few dozen samples shows it about half the time), so the sorted multiset of
    /// (range, count) differs while every range's total count does not.
    #[test]
    fn time_reversal_keeps_the_counts(x in signals()) {
        prop_assume!(!x.is_empty());
        let mut r = x.clone();
        r.reverse();
        let mut tr = turning_points(&r, 0.0).unwrap();
        tr.reverse();
        prop_assert_eq!(&tr, &turning_points(&x, 0.0).unwrap());
        let a = rainflow(&x).unwrap();
        let b = rainflow(&r).unwrap();
        prop_assert_eq!(totals_by_range_mean(&triples(&a)), totals_by_range_mean(&triples(&b)));
        if all_ranges_distinct(&tr) {
            let key = |c: &[Cycle]| {
                let mut k: Vec<(u64, u64, u64)> =
                    c.iter().map(|c| (c.range.to_bits(), c.mean.to_bits(), c.count.to_bits())).collect();
                k.sort_unstable();
                k
            };
            prop_assert_eq!(key(&a), key(&b));
        }
    }

    /// The hysteresis gate: the points alternate, start at the first sample, every range between
    /// successive points is >= the gate, and gating again changes nothing.
    #[test]
    fn gate_properties(x in signals(), gate in 0.0f64..20.0) {
        prop_assume!(!x.is_empty());
        let tp = turning_points(&x, gate).unwrap();
        prop_assert_eq!(tp[0], x[0]);
        for w in tp.windows(2) {
            prop_assert!((w[1] - w[0]).abs() >= gate && w[1] != w[0]);
        }
        for w in tp.windows(3) {
            prop_assert!((w[1] - w[0]) * (w[2] - w[1]) < 0.0);
        }
        prop_assert_eq!(&turning_points(&tp, gate).unwrap(), &tp);
        let cycles = rainflow_with_gate(&x, gate).unwrap();
        prop_assert_eq!(triples(&cycles), triples(&count_turning_points(&tp).unwrap()));
        prop_assert!(cycles.iter().all(|c| c.range >= gate));
    }

    /// Histograms conserve the total count.
    #[test]
    fn histograms_conserve_counts(x in signals(), bins in 1usize..20) {
        prop_assume!(!x.is_empty());
        let cycles = rainflow(&x).unwrap();
        let total: f64 = cycles.iter().map(|c| c.count).sum();
        let h = range_histogram(&cycles, &Bins::Count(bins)).unwrap();
        prop_assert_eq!(h.outside, 0.0);
        prop_assert_eq!(h.counts.iter().sum::<f64>(), total);
        let m = range_mean_histogram(&cycles, &Bins::Count(bins), &Bins::Count(bins + 1)).unwrap();
        prop_assert_eq!(m.outside, 0.0);
        prop_assert_eq!(m.counts.iter().flatten().sum::<f64>(), total);
    }
}

/// The O(n) stack also holds on long signals (a million samples) and matches the reference on a
/// slice of one.
#[test]
fn long_random_signal() {
    let x = common::white_noise(7, 1 << 20, 0.0, 1.0);
    let tp = turning_points(&x, 0.0).unwrap();
    let cycles = rainflow(&x).unwrap();
    let full = cycles.iter().filter(|c| c.count == 1.0).count();
    let half = cycles.len() - full;
    assert_eq!(2 * full + half, tp.len() - 1);
    // White noise: about 2/3 of the samples are turning points.
    assert!((tp.len() as f64 / x.len() as f64 - 2.0 / 3.0).abs() < 0.01);
    let head = &x[..5000];
    assert_eq!(triples(&rainflow(head).unwrap()), reference_astm(&reference_turning_points(head)));
}
