//! Fatigue damage spectrum (FDS): the pseudo-damage a signal would cause in each of a bank of
//! single-degree-of-freedom (SDOF) oscillators, plotted against their natural frequencies. It
//! compares a response with its target frequency by frequency in terms of damage rather than
//! power, which is what durability replication needs.
//!
//! **Model.** The signal is taken as the base acceleration u(t) of a linear SDOF oscillator of
//! natural frequency fn (omega_n = 2 pi fn) and quality factor Q (damping ratio zeta = 1 / (2 Q),
//! default [`DEFAULT_Q`] = 10). Its relative displacement z (mass minus base) obeys
//! z'' + 2 zeta omega_n z' + omega_n^2 z = -u. The stress in the oscillator's spring is
//! proportional to z; the crate counts the **pseudo-velocity** PV = omega_n z (units of the input
//! times seconds), a stress-proportional quantity whose scale does not drop as fn^-2. At fn the
//! steady-state gain |PV / u| is Q / omega_n (|omega_n^2 z / u| = Q, exactly). Then
//! FDS(fn) = sum(n_i * range_i^m) over the rainflow count of PV (ASTM E1049-85, see
//! [`crate::rainflow`](mod@crate::rainflow)) with Basquin slope m: a pseudo-damage comparable between signals with the
//! same fn, Q and m only.
//!
//! **Discretisation.** The oscillator is integrated exactly for an input that is linear between
//! samples (first-order hold, the ramp-invariant discretisation): with state
//! s = (omega_n z, z') the update is s\[k+1\] = Phi s\[k\] + Gamma0 u\[k\] + Gamma1 (u\[k+1\] - u\[k\]),
//! with Phi, Gamma0 and Gamma1 read from the exponential of the 4x4 augmented matrix
//! [[A, B, 0], [0, 0, 1/dt], [0, 0, 0]] * dt (scaling and squaring with a Taylor series). The
//! oscillator starts at rest. The only error against the continuous system is the input's
//! interpolation: a sine at fn is seen with amplitude sinc^2(fn dt), 0.8 % low at 20 samples per
//! cycle, which is why fn must stay below the Nyquist frequency and is best below fs / 10.

use serde::Serialize;

use crate::damage::{check_slope, range_pow};
use crate::error::{check_param, check_signal, DurabilityError, Result};
use crate::rainflow::{count_cycles, TurningPoints};

/// Default quality factor of the FDS oscillators (5 % damping).
pub const DEFAULT_Q: f64 = 10.0;

/// An exact (ramp-invariant) discrete-time model of a base-excited SDOF oscillator; its output
/// is the pseudo-velocity omega_n z of the relative displacement z (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SdofFilter {
    natural_frequency: f64,
    q: f64,
    dt: f64,
    phi: [[f64; 2]; 2],
    /// Coefficient of u\[k\] (Gamma0 - Gamma1).
    b0: [f64; 2],
    /// Coefficient of u\[k+1\] (Gamma1).
    b1: [f64; 2],
}

impl SdofFilter {
    /// The oscillator of natural frequency `natural_frequency` Hz (0 < fn < 0.5 / dt) and quality
    /// factor `q` (> 0), for samples every `dt` seconds.
    pub fn new(natural_frequency: f64, q: f64, dt: f64) -> Result<Self> {
        check_param("dt", dt, dt > 0.0, "the sample interval must be finite and > 0")?;
        check_param("q", q, q > 0.0, "the quality factor must be finite and > 0")?;
        let fnyq = 0.5 / dt;
        check_param(
            "natural frequency",
            natural_frequency,
            natural_frequency > 0.0 && natural_frequency < fnyq,
            "natural frequencies must lie in (0, Nyquist)",
        )?;
        let wn = 2.0 * std::f64::consts::PI * natural_frequency;
        let zeta = 0.5 / q;
        // Augmented system: (omega_n z, z', u, w) with u' = w / dt, w' = 0, times dt.
        let mut m = [[0.0; 4]; 4];
        m[0][1] = wn * dt;
        m[1][0] = -wn * dt;
        m[1][1] = -2.0 * zeta * wn * dt;
        m[1][2] = -dt;
        m[2][3] = 1.0;
        let e = expm4(&m);
        let phi = [[e[0][0], e[0][1]], [e[1][0], e[1][1]]];
        let g0 = [e[0][2], e[1][2]];
        let g1 = [e[0][3], e[1][3]];
        Ok(SdofFilter { natural_frequency, q, dt, phi, b0: [g0[0] - g1[0], g0[1] - g1[1]], b1: g1 })
    }

    /// Natural frequency, Hz.
    pub fn natural_frequency(&self) -> f64 {
        self.natural_frequency
    }

    /// Quality factor.
    pub fn q(&self) -> f64 {
        self.q
    }

    /// Sample interval, s.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Pseudo-velocity response omega_n z to the base acceleration `base` (one value per input
    /// sample, starting at rest: the first value is 0).
    pub fn pseudo_velocity(&self, base: &[f64]) -> Result<Vec<f64>> {
        check_signal(base, "base acceleration")?;
        Ok(self.response(base).collect())
    }

    /// Relative displacement z = PV / omega_n.
    pub fn relative_displacement(&self, base: &[f64]) -> Result<Vec<f64>> {
        let wn = 2.0 * std::f64::consts::PI * self.natural_frequency;
        Ok(self.pseudo_velocity(base)?.into_iter().map(|v| v / wn).collect())
    }

    /// Streaming response (no buffer of the signal's length).
    fn response<'a>(&'a self, base: &'a [f64]) -> impl Iterator<Item = f64> + 'a {
        let mut s = [0.0f64; 2];
        std::iter::once(0.0).chain(base.windows(2).map(move |w| {
            let (u0, u1) = (w[0], w[1]);
            let p = self.phi;
            let n0 = p[0][0] * s[0] + p[0][1] * s[1] + self.b0[0] * u0 + self.b1[0] * u1;
            let n1 = p[1][0] * s[0] + p[1][1] * s[1] + self.b0[1] * u0 + self.b1[1] * u1;
            s = [n0, n1];
            n0
        }))
    }
}

/// A fatigue damage spectrum: `damage[i]` is the pseudo-damage at `frequencies[i]`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fds {
    /// Oscillator natural frequencies, Hz.
    pub frequencies: Vec<f64>,
    /// Pseudo-damage sum(n * range(PV)^m) per frequency.
    pub damage: Vec<f64>,
    /// Quality factor used.
    pub q: f64,
    /// Basquin slope used.
    pub slope: f64,
}

/// Fatigue damage spectrum of the base acceleration `signal` (sampled every `dt` s) for the
/// oscillators at `natural_frequencies` Hz with quality factor `q` (usually [`DEFAULT_Q`]) and
/// Basquin slope `slope`: rainflow pseudo-damage of each oscillator's pseudo-velocity.
pub fn fatigue_damage_spectrum(
    signal: &[f64],
    dt: f64,
    natural_frequencies: &[f64],
    q: f64,
    slope: f64,
) -> Result<Fds> {
    check_signal(signal, "signal")?;
    check_slope(slope)?;
    if natural_frequencies.is_empty() {
        return Err(DurabilityError::Empty { what: "natural frequencies" });
    }
    let mut stack = Vec::new();
    let mut damage = Vec::with_capacity(natural_frequencies.len());
    for &f in natural_frequencies {
        let filter = SdofFilter::new(f, q, dt)?;
        let mut d = 0.0;
        count_cycles(TurningPoints::new(filter.response(signal), 0.0), &mut stack, |range, _, count| {
            d += count * range_pow(range, slope)
        });
        damage.push(d);
    }
    Ok(Fds { frequencies: natural_frequencies.to_vec(), damage, q, slope })
}

/// `count` frequencies spaced logarithmically from `lo` to `hi` Hz inclusive (0 < lo <= hi), the
/// usual FDS abscissa.
pub fn log_spaced_frequencies(lo: f64, hi: f64, count: usize) -> Result<Vec<f64>> {
    check_param("lo", lo, lo > 0.0, "must be finite and > 0")?;
    check_param("hi", hi, hi >= lo, "must be finite and >= lo")?;
    check_param("count", count as f64, count > 0, "at least one frequency is needed")?;
    if count == 1 {
        return Ok(vec![lo]);
    }
    let r = (hi / lo).ln() / (count - 1) as f64;
    let mut f: Vec<f64> = (0..count).map(|i| lo * (r * i as f64).exp()).collect();
    f[count - 1] = hi;
    Ok(f)
}

type M4 = [[f64; 4]; 4];

fn mat_mul(a: &M4, b: &M4) -> M4 {
    let mut c = [[0.0; 4]; 4];
    for i in 0..4 {
        for k in 0..4 {
            for j in 0..4 {
                c[i][j] += a[i][k] * b[k][j];
            }
        }
    }
    c
}

/// exp(m) by scaling and squaring: m / 2^s has norm <= 1/4, Taylor series to 20 terms, squared
/// s times.
fn expm4(m: &M4) -> M4 {
    let norm = m.iter().map(|r| r.iter().map(|v| v.abs()).sum::<f64>()).fold(0.0, f64::max);
    let mut s = 0;
    let mut scale = 1.0;
    while norm * scale > 0.25 {
        scale *= 0.5;
        s += 1;
    }
    let a = m.map(|r| r.map(|v| v * scale));
    let mut e = [[0.0; 4]; 4];
    let mut term = [[0.0; 4]; 4];
    for i in 0..4 {
        e[i][i] = 1.0;
        term[i][i] = 1.0;
    }
    for k in 1..=20 {
        term = mat_mul(&term, &a).map(|r| r.map(|v| v / k as f64));
        for i in 0..4 {
            for j in 0..4 {
                e[i][j] += term[i][j];
            }
        }
    }
    for _ in 0..s {
        e = mat_mul(&e, &e);
    }
    e
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn expm_of_a_rotation() {
        // exp([[0, t], [-t, 0]]) = [[cos t, sin t], [-sin t, cos t]].
        let t = 2.5;
        let mut m = [[0.0; 4]; 4];
        m[0][1] = t;
        m[1][0] = -t;
        let e = expm4(&m);
        assert!((e[0][0] - t.cos()).abs() < 1e-14);
        assert!((e[0][1] - t.sin()).abs() < 1e-14);
        assert!((e[1][0] + t.sin()).abs() < 1e-14);
        assert!((e[2][2] - 1.0).abs() < 1e-15);
    }

    #[test]
    fn bad_parameters() {
        assert!(SdofFilter::new(60.0, 10.0, 0.01).is_err()); // above Nyquist (50 Hz)
        assert!(SdofFilter::new(10.0, 0.0, 0.01).is_err());
        assert!(fatigue_damage_spectrum(&[0.0, 1.0], 0.01, &[], 10.0, 5.0).is_err());
        assert!(log_spaced_frequencies(0.0, 10.0, 3).is_err());
        let f = log_spaced_frequencies(1.0, 100.0, 3).unwrap();
        assert!((f[1] - 10.0).abs() < 1e-12 && f[2] == 100.0);
    }
}
