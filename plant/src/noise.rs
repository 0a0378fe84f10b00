//! Measurement noise: white Gaussian per channel at a fixed standard deviation, drawn from a
//! stream named by (seed, purpose, cycle, channel), so that it is the same however a play is
//! split into blocks or processes.

use rand::Rng;
use rand_distr::StandardNormal;
use rigloop_scenario::rng::{stream, Purpose, Stream};

/// Noise for one play: one generator per channel, consumed in sample order.
#[derive(Debug, Clone)]
pub struct NoiseStream {
    rngs: Vec<Stream>,
    sigma: Vec<f64>,
}

impl NoiseStream {
    /// The stream for `(seed, purpose, cycle)` with standard deviation `sigma[c]` on channel `c`.
    pub fn new(seed: u64, purpose: Purpose, cycle: u32, sigma: &[f64]) -> NoiseStream {
        NoiseStream {
            rngs: (0..sigma.len()).map(|c| stream(seed, purpose, cycle, c as u32)).collect(),
            sigma: sigma.to_vec(),
        }
    }

    /// Adds the next noise samples to `block` (channels interleaved).
    pub fn add_to(&mut self, block: &mut [f64]) {
        let n = self.sigma.len();
        for frame in block.chunks_exact_mut(n) {
            for ((x, rng), s) in frame.iter_mut().zip(self.rngs.iter_mut()).zip(&self.sigma) {
                let z: f64 = rng.sample(StandardNormal);
                *x += s * z;
            }
        }
    }
}

/// Per-channel noise level `rms(clean channel) * 10^(-snr_db/20)` (`docs/scenario.md`).
pub fn noise_sigma(clean: &[f64], channels: usize, snr_db: f64) -> Vec<f64> {
    let samples = clean.len() / channels.max(1);
    (0..channels)
        .map(|c| {
            let ss: f64 = clean.iter().skip(c).step_by(channels).map(|x| x * x).sum();
            (ss / samples.max(1) as f64).sqrt() * 10f64.powf(-snr_db / 20.0)
        })
        .collect()
}
