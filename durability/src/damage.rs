//! Relative (pseudo) fatigue damage of a rainflow count under a Basquin S-N curve N * S^m = C:
//! with Miner's rule the damage is sum(n_i / N_i) = sum(n_i * S_i^m) / C. Dropping the unknown
//! constant C (and using the cycle range for S) leaves the pseudo-damage
//! D_m = sum(n_i * range_i^m), which is only meaningful relative to another signal's D_m with the
//! same slope m; hence the ratio response / target per slope. Several slopes are evaluated at
//! once because the material's slope is rarely known: [`DEFAULT_SLOPES`] spans welded steel (3),
//! typical components (5) and high-cycle, notch-free parts (8).

use serde::Serialize;

use crate::error::{check_param, DurabilityError, Result};
use crate::rainflow::Cycle;

/// Basquin slopes evaluated by default: 3, 5 and 8.
pub const DEFAULT_SLOPES: [f64; 3] = [3.0, 5.0, 8.0];

/// Pseudo-damage sum(count_i * range_i^m) of `cycles` for Basquin slope `slope` (> 0, finite).
pub fn pseudo_damage(cycles: &[Cycle], slope: f64) -> Result<f64> {
    check_slope(slope)?;
    Ok(cycles.iter().map(|c| c.count * range_pow(c.range, slope)).sum())
}

/// Pseudo-damage of `cycles` for each of `slopes`, in the same order.
pub fn pseudo_damages(cycles: &[Cycle], slopes: &[f64]) -> Result<Vec<f64>> {
    slopes.iter().map(|&m| pseudo_damage(cycles, m)).collect()
}

/// Pseudo-damages of target and response for one slope and their ratio response / target
/// (1 = the response is exactly as damaging as the target).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DamageRatio {
    /// Basquin slope m.
    pub slope: f64,
    /// Target pseudo-damage.
    pub target: f64,
    /// Response pseudo-damage.
    pub response: f64,
    /// response / target.
    pub ratio: f64,
}

/// Damage ratios response / target for each slope. A target whose damage is zero (no cycles:
/// a constant target) has no ratio and gives [`DurabilityError::Constant`].
pub fn damage_ratios(target: &[Cycle], response: &[Cycle], slopes: &[f64]) -> Result<Vec<DamageRatio>> {
    slopes
        .iter()
        .map(|&slope| {
            let t = pseudo_damage(target, slope)?;
            let r = pseudo_damage(response, slope)?;
            if t <= 0.0 {
                return Err(DurabilityError::Constant { what: "target", metric: "damage ratio" });
            }
            Ok(DamageRatio { slope, target: t, response: r, ratio: r / t })
        })
        .collect()
}

pub(crate) fn check_slope(slope: f64) -> Result<()> {
    check_param("slope", slope, slope > 0.0, "a Basquin slope must be finite and > 0")
}

/// range^m, by repeated multiplication for integer slopes (faster than `powf`, same accuracy
/// to a few ulps).
#[inline]
pub(crate) fn range_pow(range: f64, m: f64) -> f64 {
    if m.fract() == 0.0 && m <= 64.0 {
        range.powi(m as i32)
    } else {
        range.powf(m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn damage_sums_count_weighted_powers() {
        let c = [Cycle { range: 2.0, mean: 0.0, count: 1.0 }, Cycle { range: 3.0, mean: 0.0, count: 0.5 }];
        assert_eq!(pseudo_damage(&c, 3.0).unwrap(), 8.0 + 13.5);
        assert!((pseudo_damage(&c, 2.5).unwrap() - (2f64.powf(2.5) + 0.5 * 3f64.powf(2.5))).abs() < 1e-12);
        assert!(pseudo_damage(&c, 0.0).is_err());
        assert!(pseudo_damage(&c, f64::NAN).is_err());
        assert!(matches!(damage_ratios(&[], &c, &[3.0]), Err(DurabilityError::Constant { .. })));
    }
}
