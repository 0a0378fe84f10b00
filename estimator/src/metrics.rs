//! The error metric (contract, `docs/method.md`): `100 * ||t_c - y_c|| / ||t_c||` per channel over the
//! whole cycle, the united error of all channels as one vector, and the criterion value.

use rigloop_scenario::scenario::Criterion;

/// Relative error per channel, percent (`channels` interleaved in both slices).
pub fn channel_errors_pct(target: &[f64], response: &[f64], channels: usize) -> Vec<f64> {
    (0..channels)
        .map(|c| {
            let (mut e2, mut t2) = (0.0, 0.0);
            for (t, y) in target.iter().skip(c).step_by(channels).zip(response.iter().skip(c).step_by(channels)) {
                e2 += (t - y) * (t - y);
                t2 += t * t;
            }
            100.0 * (e2 / t2).sqrt()
        })
        .collect()
}

/// Relative error of all channels concatenated, percent.
pub fn united_error_pct(target: &[f64], response: &[f64]) -> f64 {
    let (mut e2, mut t2) = (0.0, 0.0);
    for (t, y) in target.iter().zip(response) {
        e2 += (t - y) * (t - y);
        t2 += t * t;
    }
    100.0 * (e2 / t2).sqrt()
}

/// The value compared with the tolerance: the united error, or the largest channel error.
pub fn criterion_error(criterion: Criterion, errors: &[f64], united: f64) -> f64 {
    match criterion {
        Criterion::United => united,
        Criterion::PerChannel => {
            errors
                .iter()
                .copied()
                .fold(f64::NEG_INFINITY, |a, b| if b.is_nan() || a.is_nan() { f64::NAN } else { a.max(b) })
        }
    }
}
