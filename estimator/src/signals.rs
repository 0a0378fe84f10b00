//! Excitation and road-force waveforms, one cycle of one channel each: Schroeder and
//! random-phase multisines, chirps, pulses, band-limited random noise and cosines. Random
//! choices come from the seed-derived stream the caller passes in.

use crate::spectrum::CycleFft;
use num_complex::Complex64;
use rand::Rng;
use rand_distr::StandardNormal;
use rigloop_scenario::rng::Stream;
use std::f64::consts::PI;

/// Which FFT lines of an `n`-sample cycle at step `dt` lie in `band` (Hz). DC is included when
/// `with_dc` and the band starts at 0; the Nyquist line of an even cycle never is.
pub fn band_lines(n: usize, dt: f64, band: [f64; 2], with_dc: bool) -> Vec<usize> {
    let df = 1.0 / (n as f64 * dt);
    let top = if n.is_multiple_of(2) { n / 2 - 1 } else { n / 2 };
    let tol = 1e-9 * df;
    let mut lines = Vec::new();
    if with_dc && band[0] <= 0.0 {
        lines.push(0);
    }
    for k in 1..=top {
        let f = k as f64 * df;
        if f + tol >= band[0] && f <= band[1] + tol {
            lines.push(k);
        }
    }
    lines
}

/// Renders a spectrum of unit-magnitude lines with the given phases into a cycle, scaled so
/// that its peak magnitude is `amplitude`.
fn render_lines(fft: &mut CycleFft, lines: &[usize], phases: &[f64], amplitude: f64) -> Vec<f64> {
    let mut spec = vec![Complex64::new(0.0, 0.0); fft.lines()];
    for (&k, &ph) in lines.iter().zip(phases) {
        spec[k] = if k == 0 { Complex64::new(ph.cos(), 0.0) } else { Complex64::from_polar(1.0, ph) };
    }
    let mut x = vec![0.0; fft.len()];
    fft.inverse_channel(&spec, &mut x, 1, 0, false);
    scale_to_peak(&mut x, amplitude);
    x
}

/// Scales `x` so that `max |x| = amplitude` (a zero signal stays zero).
pub fn scale_to_peak(x: &mut [f64], amplitude: f64) {
    let peak = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if peak > 0.0 {
        let s = amplitude / peak;
        x.iter_mut().for_each(|v| *v *= s);
    }
}

/// Schroeder-phased multisine: equal amplitude on `lines`, phases `-pi k (k-1) / K` for a low
/// crest factor.
pub struct Schroeder {
    /// Peak value.
    pub amplitude: f64,
    /// FFT lines carried.
    pub lines: Vec<usize>,
}

impl Schroeder {
    /// One cycle.
    pub fn render(&self, fft: &mut CycleFft) -> Vec<f64> {
        let kk = self.lines.len().max(1) as f64;
        let phases: Vec<f64> = (0..self.lines.len()).map(|i| -PI * (i as f64) * (i as f64 + 1.0) / kk).collect();
        render_lines(fft, &self.lines, &phases, self.amplitude)
    }
}

/// Random-phase multisine: equal amplitude on `lines`, phases uniform in [0, 2 pi).
pub struct Multisine {
    /// Peak value.
    pub amplitude: f64,
    /// FFT lines carried.
    pub lines: Vec<usize>,
}

impl Multisine {
    /// Random phases for `lines`, drawn in line order (DC gets 0 or pi).
    pub fn phases(&self, rng: &mut Stream) -> Vec<f64> {
        self.lines
            .iter()
            .map(|&k| {
                let u: f64 = rng.random::<f64>();
                if k == 0 {
                    if u < 0.5 {
                        0.0
                    } else {
                        PI
                    }
                } else {
                    2.0 * PI * u
                }
            })
            .collect()
    }

    /// One cycle with phases drawn from `rng`.
    pub fn render(&self, fft: &mut CycleFft, rng: &mut Stream) -> Vec<f64> {
        let phases = self.phases(rng);
        render_lines(fft, &self.lines, &phases, self.amplitude)
    }

    /// One cycle with the given phases (one per line).
    pub fn render_with_phases(&self, fft: &mut CycleFft, phases: &[f64]) -> Vec<f64> {
        render_lines(fft, &self.lines, phases, self.amplitude)
    }
}

/// Linear sweep from `f0` to `f1` Hz over the cycle, `amplitude * sin(2 pi (f0 t + (f1-f0) t^2 / 2T))`.
pub struct Chirp {
    /// Peak value.
    pub amplitude: f64,
    /// Start frequency in Hz.
    pub f0: f64,
    /// End frequency in Hz.
    pub f1: f64,
}

impl Chirp {
    /// One cycle of `n` samples at step `dt`.
    pub fn render(&self, n: usize, dt: f64) -> Vec<f64> {
        let t_end = n as f64 * dt;
        let rate = (self.f1 - self.f0) / t_end;
        (0..n)
            .map(|i| {
                let t = i as f64 * dt;
                self.amplitude * (2.0 * PI * (self.f0 * t + 0.5 * rate * t * t)).sin()
            })
            .collect()
    }
}

/// One-sample pulse of height `amplitude` at sample 0 (flat spectrum over every line).
pub struct Pulse {
    /// Height of the pulse.
    pub amplitude: f64,
}

impl Pulse {
    /// One cycle of `n` samples.
    pub fn render(&self, n: usize) -> Vec<f64> {
        let mut x = vec![0.0; n];
        x[0] = self.amplitude;
        x
    }
}

/// Band-limited Gaussian noise: independent complex Gaussian lines, scaled to a peak.
pub struct BandNoise {
    /// Peak value.
    pub amplitude: f64,
    /// FFT lines carried.
    pub lines: Vec<usize>,
}

impl BandNoise {
    /// One cycle drawn from `rng`.
    pub fn render(&self, fft: &mut CycleFft, rng: &mut Stream) -> Vec<f64> {
        let mut spec = vec![Complex64::new(0.0, 0.0); fft.lines()];
        for &k in &self.lines {
            let re: f64 = rng.sample(StandardNormal);
            let im: f64 = rng.sample(StandardNormal);
            spec[k] = if k == 0 { Complex64::new(re, 0.0) } else { Complex64::new(re, im) };
        }
        let mut x = vec![0.0; fft.len()];
        fft.inverse_channel(&spec, &mut x, 1, 0, false);
        scale_to_peak(&mut x, self.amplitude);
        x
    }
}

/// `amplitude * cos(2 pi f t)`.
pub struct Cosine {
    /// Peak value.
    pub amplitude: f64,
    /// Frequency in Hz.
    pub frequency: f64,
}

impl Cosine {
    /// One cycle of `n` samples at step `dt`.
    pub fn render(&self, n: usize, dt: f64) -> Vec<f64> {
        (0..n).map(|i| self.amplitude * (2.0 * PI * self.frequency * i as f64 * dt).cos()).collect()
    }
}
