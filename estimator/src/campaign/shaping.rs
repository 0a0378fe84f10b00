//! What is done to a drive or a response between the law and the rig: the outputs weighted
//! (`iteration.channel_weights`), the drive tapered at the cycle's ends (`iteration.taper_s`)
//! and held to its limit (`iteration.drive_limit`, by a smaller gain or by clipping).

use crate::frf::FrfMatrix;
use crate::setup::{limit_excess, DriveAbort};

/// `iteration.channel_weights` as the law and the united error see them: every output scaled by
/// the square root of its weight, so that the law's least-squares inverse and the united error
/// are the weighted ones, whatever the law.
pub(super) struct Weighting {
    /// `sqrt(weight)` per output.
    pub(super) scale: Vec<f64>,
    /// The target, scaled.
    pub(super) target: Vec<f64>,
    /// The last response, scaled (filled per cycle).
    pub(super) response: Vec<f64>,
}

impl Weighting {
    pub(super) fn new(weights: &[f64], target: &[f64]) -> Weighting {
        let scale: Vec<f64> = weights.iter().map(|w| w.sqrt()).collect();
        let mut t = target.to_vec();
        scale_outputs(&mut t, &scale);
        Weighting { response: vec![0.0; t.len()], target: t, scale }
    }

    /// The weighted copy of `frf`: each output's row scaled.
    pub(super) fn frf(&self, frf: &FrfMatrix) -> FrfMatrix {
        let mut w = frf.clone();
        let (n_out, n_in) = (frf.n_out, frf.n_in);
        for (idx, h) in w.h.iter_mut().enumerate() {
            *h *= self.scale[(idx / n_in) % n_out];
        }
        w
    }
}

/// Multiplies each output of `x` (outputs interleaved) by its `scale`.
pub(super) fn scale_outputs(x: &mut [f64], scale: &[f64]) {
    for frame in x.chunks_exact_mut(scale.len()) {
        for (v, s) in frame.iter_mut().zip(scale) {
            *v *= s;
        }
    }
}

/// The weights of `iteration.taper_s` for a cycle of `n` samples every `dt` s: a half-cosine
/// from 0 to 1 over the first `taper_s` seconds, its mirror over the last, 1 between.
pub fn taper_weights(n: usize, dt: f64, taper_s: f64) -> Vec<f64> {
    let m = ((taper_s / dt).round() as usize).min(n / 2);
    let mut w = vec![1.0; n];
    for i in 0..m {
        let x = 0.5 * (1.0 - (std::f64::consts::PI * i as f64 / m as f64).cos());
        w[i] = x;
        w[n - 1 - i] = x;
    }
    w
}

/// Writes `drive + g * step` (times the `taper` weights, per sample) into `out` for the first
/// `g` in gain, gain/2, gain/4, gain/8 that respects the limit; when none does, the worst sample
/// of the gain/8 candidate.
/// With `clip`, the full-gain candidate's samples beyond the limit are clipped to it instead.
#[allow(clippy::too_many_arguments)]
pub(super) fn limited_candidate(
    drive: &[f64],
    step: &[f64],
    gain: f64,
    limit: Option<&[f64]>,
    clip: bool,
    taper: Option<&[f64]>,
    n_in: usize,
    out: &mut [f64],
) -> Result<f64, DriveAbort> {
    let mut g = gain;
    let mut worst = None;
    for _ in 0..4 {
        for ((o, d), s) in out.iter_mut().zip(drive).zip(step) {
            *o = d + g * s;
        }
        if let Some(w) = taper {
            for (frame, w) in out.chunks_exact_mut(n_in).zip(w) {
                frame.iter_mut().for_each(|x| *x *= w);
            }
        }
        if let (true, Some(l)) = (clip, limit) {
            for frame in out.chunks_exact_mut(n_in) {
                for (x, l) in frame.iter_mut().zip(l) {
                    *x = x.clamp(-l, *l);
                }
            }
            return Ok(g);
        }
        worst = limit.and_then(|l| limit_excess(out, l, n_in)).map(|a| DriveAbort { gain: g, ..a });
        if worst.is_none() {
            return Ok(g);
        }
        g *= 0.5;
    }
    Err(worst.expect("set by the last attempt"))
}
