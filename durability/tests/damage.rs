//! Pseudo-damage: a signal against itself, and scaling.

mod common;

use proptest::prelude::*;
use rigloop_durability::{damage_ratios, pseudo_damage, pseudo_damages, rainflow, DEFAULT_SLOPES};

#[test]
fn default_slopes_are_3_5_8() {
    assert_eq!(DEFAULT_SLOPES, [3.0, 5.0, 8.0]);
}

/// The damage ratio of a signal against itself is exactly 1 for every slope: the same cycles
/// summed in the same order give bit-identical damages (a counter with hidden state or an
/// order-dependent sum would not).
#[test]
fn a_signal_against_itself_has_ratio_exactly_one() {
    let x = common::white_noise(11, 100_000, 0.3, 2.0);
    let a = rainflow(&x).unwrap();
    let b = rainflow(&x.clone()).unwrap();
    let slopes = [3.0, 5.0, 8.0, 2.5, 12.0];
    for d in damage_ratios(&a, &b, &slopes).unwrap() {
        assert!(d.target > 0.0);
        assert_eq!(d.ratio, 1.0, "slope {}", d.slope);
    }
}

/// Scaling the signal by a multiplies every range by |a| and leaves the counting unchanged (the
/// rule compares absolute ranges, so a < 0 only swaps peaks and valleys), hence D(a x) = |a|^m D(x).
/// On a float signal (no tied ranges that rounding could untie) to relative 1e-12.
#[test]
fn scaling_by_a_multiplies_damage_by_a_to_the_m() {
    let x = common::white_noise(12, 50_000, 0.0, 1.0);
    let c = rainflow(&x).unwrap();
    for a in [2.0, 0.37, -1.9, 3.3, 1e3] {
        let y: Vec<f64> = x.iter().map(|v| a * v).collect();
        let cy = rainflow(&y).unwrap();
        assert_eq!(cy.len(), c.len());
        for m in [3.0, 5.0, 8.0, 2.5] {
            let want = f64::abs(a).powf(m) * pseudo_damage(&c, m).unwrap();
            let got = pseudo_damage(&cy, m).unwrap();
            assert!(((got - want) / want).abs() <= 1e-12, "a {a}, m {m}: {got} vs {want}");
        }
    }
}

proptest! {
    /// The same on short integer histories with ties, for scale factors that are powers of two
    /// (exact in floating point, so ties stay ties).
    #[test]
    fn scaling_by_powers_of_two(x in prop::collection::vec((-5i32..=5).prop_map(f64::from), 1..200),
                                e in -4i32..=4, neg in any::<bool>()) {
        let a = if neg { -(2f64.powi(e)) } else { 2f64.powi(e) };
        let y: Vec<f64> = x.iter().map(|v| a * v).collect();
        let dx = pseudo_damages(&rainflow(&x).unwrap(), &DEFAULT_SLOPES).unwrap();
        let dy = pseudo_damages(&rainflow(&y).unwrap(), &DEFAULT_SLOPES).unwrap();
        for ((m, dx), dy) in DEFAULT_SLOPES.iter().zip(dx).zip(dy) {
            let want = a.abs().powf(*m) * dx;
            prop_assert!((dy - want).abs() <= 1e-12 * want.abs());
        }
    }
}
