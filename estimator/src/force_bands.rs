//! Where a drive's error against the true force lies, band by band: what a rig engineer asks of
//! a drive that is off (a band the rig does not pass, a band under the target's noise, the
//! cycle's ends). Only the final report computes it, from a simulation's truths.

use realfft::RealFftPlanner;

/// Lower band edges in Hz; each band runs to the next edge, the last to the Nyquist frequency
/// (edges at or above it are dropped).
pub const BAND_EDGES_HZ: [f64; 6] = [0.0, 2.0, 5.0, 10.0, 20.0, 50.0];

/// One band of one input's drive error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceBand {
    /// The band, Hz (lower edge inclusive).
    pub band_hz: [f64; 2],
    /// Share of the true force's energy in the band, percent.
    pub force_energy_pct: f64,
    /// The drive's error in the band against the whole true force, percent of its RMS: the
    /// squares of an input's bands add up to the square of its `force_error_pct`.
    pub error_pct: f64,
}

/// The bands of [`BAND_EDGES_HZ`] below the Nyquist frequency of `dt`.
fn bands(dt: f64) -> Vec<[f64; 2]> {
    let nyquist = 0.5 / dt;
    let lows: Vec<f64> = BAND_EDGES_HZ.iter().copied().filter(|e| *e < nyquist).collect();
    lows.iter().enumerate().map(|(i, lo)| [*lo, lows.get(i + 1).copied().unwrap_or(nyquist)]).collect()
}

/// Per input (inputs interleaved in `force` and `drive`, `n_in` of them, sampled every `dt`),
/// the drive's error against the true force in each band. An input whose force is all zero
/// gets no bands.
pub fn force_error_bands(force: &[f64], drive: &[f64], n_in: usize, dt: f64) -> Vec<Vec<ForceBand>> {
    let n = force.len() / n_in.max(1);
    if n < 2 || drive.len() != force.len() {
        return vec![Vec::new(); n_in];
    }
    let fft = RealFftPlanner::<f64>::new().plan_fft_forward(n);
    let mut time = fft.make_input_vec();
    let mut spec = fft.make_output_vec();
    let hz = |k: usize| k as f64 / (n as f64 * dt);
    // energy per line (one-sided: interior lines count twice), so that shares add up to 100 %
    let weight = |k: usize| if k == 0 || (n.is_multiple_of(2) && k == n / 2) { 1.0 } else { 2.0 };
    let mut energy = |x: &dyn Fn(usize) -> f64| -> Vec<f64> {
        for (t, v) in time.iter_mut().enumerate() {
            *v = x(t);
        }
        if fft.process(&mut time, &mut spec).is_err() {
            return vec![0.0; spec.len()];
        }
        spec.iter().enumerate().map(|(k, c)| weight(k) * c.norm_sqr()).collect()
    };
    let edges = bands(dt);
    (0..n_in)
        .map(|c| {
            let f = energy(&|t| force[t * n_in + c]);
            let e = energy(&|t| drive[t * n_in + c] - force[t * n_in + c]);
            let total: f64 = f.iter().sum();
            if total <= 0.0 || !total.is_finite() {
                return Vec::new();
            }
            edges
                .iter()
                .enumerate()
                .map(|(b, band)| {
                    let last = b + 1 == edges.len();
                    let inside = |k: &usize| hz(*k) >= band[0] && (hz(*k) < band[1] || last);
                    let fb: f64 = (0..f.len()).filter(inside).map(|k| f[k]).sum();
                    let eb: f64 = (0..e.len()).filter(inside).map(|k| e[k]).sum();
                    ForceBand {
                        band_hz: *band,
                        force_energy_pct: 100.0 * fb / total,
                        error_pct: 100.0 * (eb / total).sqrt(),
                    }
                })
                .collect()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metrics::channel_errors_pct;

    /// A drive equal to the force plus a 30 Hz sine: all of the error in the 20-50 Hz band, and
    /// the bands' squares add up to the whole error.
    #[test]
    fn an_error_at_30_hz_is_in_the_20_to_50_hz_band() {
        let (n, dt) = (1000, 0.01);
        let mut force = vec![0.0; 2 * n];
        let mut drive = vec![0.0; 2 * n];
        for t in 0..n {
            let s = t as f64 * dt;
            force[2 * t] =
                1000.0 * (std::f64::consts::TAU * 1.0 * s).sin() + 300.0 * (std::f64::consts::TAU * 7.0 * s).cos();
            force[2 * t + 1] = 500.0 * (std::f64::consts::TAU * 3.0 * s).sin();
            drive[2 * t] = force[2 * t] + 100.0 * (std::f64::consts::TAU * 30.0 * s).sin();
            drive[2 * t + 1] = force[2 * t + 1];
        }
        let bands = force_error_bands(&force, &drive, 2, dt);
        let whole = channel_errors_pct(&force, &drive, 2);
        assert_eq!(bands[0].len(), 5, "0-2, 2-5, 5-10, 10-20, 20-50 Hz (Nyquist 50 Hz)");
        for (b, band) in bands[0].iter().enumerate() {
            if band.band_hz == [20.0, 50.0] {
                assert!((band.error_pct - whole[0]).abs() < 1e-9 * whole[0], "{band:?} vs {}", whole[0]);
            } else {
                assert!(band.error_pct < 1e-9, "band {b}: {band:?}");
            }
        }
        // force energy: 1000^2 at 1 Hz, 300^2 at 7 Hz
        let share = 100.0 * 300.0_f64.powi(2) / (1000.0_f64.powi(2) + 300.0_f64.powi(2));
        assert!((bands[0][2].force_energy_pct - share).abs() < 1e-9, "{:?}", bands[0][2]);
        assert!((bands[0][0].force_energy_pct - (100.0 - share)).abs() < 1e-9, "{:?}", bands[0][0]);
        assert!(bands[1].iter().all(|b| b.error_pct < 1e-9));
        assert!((bands[1][1].force_energy_pct - 100.0).abs() < 1e-9);
    }

    /// Parseval: on any drive the bands' squared errors add up to the whole force error squared.
    #[test]
    fn the_bands_add_up_to_the_force_error() {
        let (n, dt) = (777, 0.002);
        let force: Vec<f64> = (0..n).map(|t| ((t * 7919) % 101) as f64 - 50.0).collect();
        let drive: Vec<f64> = force.iter().enumerate().map(|(t, f)| f + ((t * 31) % 17) as f64 - 8.0).collect();
        let bands = force_error_bands(&force, &drive, 1, dt);
        assert_eq!(bands[0].last().unwrap().band_hz, [50.0, 250.0]);
        let sum: f64 = bands[0].iter().map(|b| b.error_pct * b.error_pct).sum();
        let whole = channel_errors_pct(&force, &drive, 1)[0];
        assert!((sum.sqrt() - whole).abs() < 1e-9 * whole, "{} vs {whole}", sum.sqrt());
        let shares: f64 = bands[0].iter().map(|b| b.force_energy_pct).sum();
        assert!((shares - 100.0).abs() < 1e-9, "{shares}");
    }
}
