//! Deterministic test signals: a SplitMix64 generator (no dependency), Gaussian noise by
//! Box-Muller, sines.
#![allow(dead_code)]

/// SplitMix64: a tiny, well-mixed 64-bit generator; deterministic per seed.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Standard normal (Box-Muller).
    pub fn gaussian(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform(); // (0, 1]
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

/// `n` samples of Gaussian white noise, mean `mean`, standard deviation `sigma`.
pub fn white_noise(seed: u64, n: usize, mean: f64, sigma: f64) -> Vec<f64> {
    let mut r = Rng::new(seed);
    (0..n).map(|_| mean + sigma * r.gaussian()).collect()
}

/// `amplitude * sin(2 pi f t + phase)` at t = k dt.
pub fn sine(n: usize, dt: f64, f: f64, amplitude: f64, phase: f64) -> Vec<f64> {
    (0..n).map(|k| amplitude * (2.0 * std::f64::consts::PI * f * k as f64 * dt + phase).sin()).collect()
}

/// A random-phase multisine: `count` sines of unit amplitude at frequencies uniform in
/// [f_lo, f_hi] with uniform random phases.
pub fn multisine(seed: u64, n: usize, dt: f64, f_lo: f64, f_hi: f64, count: usize) -> Vec<f64> {
    let mut r = Rng::new(seed);
    let mut x = vec![0.0; n];
    for _ in 0..count {
        let f = f_lo + (f_hi - f_lo) * r.uniform();
        let ph = 2.0 * std::f64::consts::PI * r.uniform();
        for (k, v) in x.iter_mut().enumerate() {
            *v += (2.0 * std::f64::consts::PI * f * k as f64 * dt + ph).sin();
        }
    }
    x
}

/// Population variance.
pub fn variance(x: &[f64]) -> f64 {
    let m = x.iter().sum::<f64>() / x.len() as f64;
    x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / x.len() as f64
}
