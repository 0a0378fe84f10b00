//! Welch PSD (Parseval, a sine's peak, white-noise flatness), the SDOF filter of the FDS against
//! its analytic responses, and the FDS itself.

mod common;

use std::f64::consts::PI;

use rigloop_durability::{
    fatigue_damage_spectrum, log_spaced_frequencies, rainflow, target_band, welch_psd, Psd, SdofFilter, WelchPlan,
    DEFAULT_Q,
};

fn integral(p: &Psd) -> f64 {
    p.values.iter().sum::<f64>() * p.df
}

/// Parseval: sum(PSD) * df equals the variance. For white noise the only bias is the per-segment
/// mean removal (about 1/L) and the statistical spread of the Hann^2-weighted mean square (about
/// 0.2 % here), so 1 % is a real check of the scaling (a missing one-sided factor 2 or a window
/// normalised by sum(w)^2 instead of sum(w^2) is far outside it).
#[test]
fn parseval_sum_times_df_is_the_variance() {
    let dt = 1e-3;
    let x = common::white_noise(1, 1 << 20, 3.0, 1.7);
    for l in [1024, 1000, 4096] {
        let p = welch_psd(&x, dt, l).unwrap();
        let rel = integral(&p) / common::variance(&x) - 1.0;
        assert!(rel.abs() < 0.01, "white noise, L = {l}: {rel}");
    }
    // A random-phase multisine above the lowest lines, plus an offset.
    let mut y = common::multisine(2, 1 << 18, dt, 5.0, 200.0, 40);
    y.iter_mut().for_each(|v| *v += 10.0);
    let p = welch_psd(&y, dt, 2048).unwrap();
    let rel = integral(&p) / common::variance(&y) - 1.0;
    assert!(rel.abs() < 0.01, "multisine: {rel}");
}

/// A sine's PSD peaks at the line nearest its frequency, and the power around the peak is the
/// sine's mean square A^2 / 2.
#[test]
fn sine_peaks_at_its_frequency() {
    let dt = 1e-3;
    let l = 1000; // df = 1 Hz
    for (f0, amp) in [(37.3, 2.0), (123.8, 0.5), (250.0, 1.0)] {
        let x = common::sine(100_000, dt, f0, amp, 0.3);
        let p = welch_psd(&x, dt, l).unwrap();
        let kmax = (0..p.values.len()).max_by(|&a, &b| p.values[a].total_cmp(&p.values[b])).unwrap();
        assert_eq!(kmax, (f0 / p.df).round() as usize, "f0 {f0}");
        let near: f64 = p.values[kmax - 4..=kmax + 4].iter().sum::<f64>() * p.df;
        assert!((near / (amp * amp / 2.0) - 1.0).abs() < 0.01, "f0 {f0}: {near}");
    }
}

/// White Gaussian noise of variance s^2 has the flat one-sided PSD 2 s^2 dt. Each Welch line is
/// an average of K periodograms, each s^2 dt chi^2_2 distributed, with adjacent segments
/// correlated: for 50 % overlap of a periodic Hann window the periodograms of adjacent segments
/// have correlation rho = (sum_{k < L/2} w[k] w[k + L/2])^2 / (sum w^2)^2 = (1/6)^2 = 1/36 (Welch
/// 1967; segments two hops apart do not overlap), so var(P)/P^2 = (1 + 2 rho (1 - 1/K)) / K
/// and the line is approximately P chi^2_nu / nu with nu = 2 / (var(P)/P^2) degrees of freedom.
/// The band asserted for every line (except 0 Hz and the first line, changed by the mean
/// removal, and the Nyquist line, one-sided without the factor 2) is the Wilson-Hilferty
/// approximation of the chi^2_nu quantiles at z = +-5 (two-sided 5.7e-7 per line, so about 1e-4
/// for the 126 lines together); the mean over the lines must also be within 1 % of 2 s^2 dt.
#[test]
fn white_noise_is_flat_within_its_confidence_band() {
    let dt = 2e-3;
    let sigma = 0.8;
    let l = 256;
    let x = common::white_noise(3, 1 << 20, -1.0, sigma);
    let p = welch_psd(&x, dt, l).unwrap();
    let k = p.segments as f64;
    let w: Vec<f64> = (0..l).map(|i| 0.5 - 0.5 * (2.0 * PI * i as f64 / l as f64).cos()).collect();
    let s2: f64 = w.iter().map(|v| v * v).sum();
    let cross: f64 = (0..l / 2).map(|i| w[i] * w[i + l / 2]).sum();
    let rho = (cross / s2).powi(2);
    assert!((rho - 1.0 / 36.0).abs() < 1e-12);
    let rel_var = (1.0 + 2.0 * rho * (1.0 - 1.0 / k)) / k;
    let nu = 2.0 / rel_var;
    let wh = |z: f64| (1.0 - 2.0 / (9.0 * nu) + z * (2.0 / (9.0 * nu)).sqrt()).powi(3);
    let (lo, hi) = (wh(-5.0), wh(5.0));
    let expected = 2.0 * sigma * sigma * dt;
    let lines = &p.values[2..l / 2];
    for (i, v) in lines.iter().enumerate() {
        let r = v / expected;
        assert!(r > lo && r < hi, "line {} ({} Hz): {r} outside [{lo}, {hi}] (nu = {nu})", i + 2, p.frequencies[i + 2]);
    }
    let mean = lines.iter().sum::<f64>() / lines.len() as f64 / expected;
    assert!((mean - 1.0).abs() < 0.01, "mean level {mean}");
    // The Nyquist line carries half the density.
    let ny = p.values[l / 2] / expected;
    assert!(ny > 0.4 && ny < 0.6, "Nyquist {ny}");
}

/// One plan reused for several signals gives the same PSDs as fresh plans.
#[test]
fn a_plan_is_reusable() {
    let a = common::white_noise(4, 10_000, 0.0, 1.0);
    let b = common::multisine(5, 12_345, 1e-3, 3.0, 300.0, 7);
    let mut plan = WelchPlan::new(512, 1e-3).unwrap();
    assert_eq!(plan.psd(&a).unwrap(), welch_psd(&a, 1e-3, 512).unwrap());
    assert_eq!(plan.psd(&b).unwrap(), welch_psd(&b, 1e-3, 512).unwrap());
    assert_eq!(plan.psd(&a).unwrap(), welch_psd(&a, 1e-3, 512).unwrap());
}

/// Steady-state amplitude of `x` over its last `n` samples (an integer number of cycles):
/// sqrt(2) * RMS.
fn amplitude(x: &[f64], n: usize) -> f64 {
    let tail = &x[x.len() - n..];
    (2.0 * tail.iter().map(|v| v * v).sum::<f64>() / n as f64).sqrt()
}

/// For a sine of amplitude A at fn, the base-excited SDOF's pseudo-acceleration omega_n^2 z =
/// omega_n PV has steady amplitude exactly Q A (|omega_n^2 / (omega_n^2 - omega^2 + 2 j zeta
/// omega_n omega)| = 1 / (2 zeta) at omega = omega_n). The ramp-invariant filter sees the
/// linearly interpolated sine, whose component at fn has amplitude sinc^2(fn dt) A, so the gain is
/// within 2 % of Q from 20 samples per cycle on, and within 0.1 % of Q sinc^2(fn dt) at any rate
/// (the interpolation images at fs -+ fn are far off resonance).
#[test]
fn sdof_gain_at_fn_is_q() {
    let dt = 1e-3;
    for (fnat, q) in [(50.0, 10.0), (10.0, 25.0), (5.0, DEFAULT_Q), (100.0, 10.0), (200.0, 5.0)] {
        let sdof = SdofFilter::new(fnat, q, dt).unwrap();
        let wn = 2.0 * PI * fnat;
        let settle = 12.0 * 2.0 * q / wn; // 12 decay time constants
        let cycles = 40.0;
        let n = ((settle + cycles / fnat) / dt).round() as usize;
        let a = 1.5;
        let x = common::sine(n, dt, fnat, a, 0.0);
        let pv = sdof.pseudo_velocity(&x).unwrap();
        assert_eq!(pv[0], 0.0);
        let gain = wn * amplitude(&pv, (cycles / fnat / dt).round() as usize) / a;
        let fd = fnat * dt;
        let sinc2 = ((PI * fd).sin() / (PI * fd)).powi(2);
        assert!((gain / (q * sinc2) - 1.0).abs() < 1e-3, "fn {fnat}: gain {gain} vs {}", q * sinc2);
        if fd <= 0.05 {
            assert!((gain / q - 1.0).abs() < 0.02, "fn {fnat}: gain {gain} vs Q {q}");
        }
        // Relative displacement is PV / omega_n.
        let z = sdof.relative_displacement(&x).unwrap();
        assert!((z[n - 1] * wn - pv[n - 1]).abs() <= 1e-12 * pv[n - 1].abs().max(1e-12));
    }
}

/// A constant input is linear between samples, so the ramp-invariant filter reproduces the
/// continuous step response from rest exactly (to rounding):
/// z(t) = -(A / omega_n^2) (1 - e^(-zeta omega_n t) (cos omega_d t + zeta / sqrt(1 - zeta^2) sin omega_d t)).
#[test]
fn sdof_step_response_is_exact() {
    let dt = 1e-3;
    let (fnat, q, a): (f64, f64, f64) = (30.0, 8.0, 2.0);
    let wn = 2.0 * PI * fnat;
    let zeta = 0.5 / q;
    let wd = wn * (1.0 - zeta * zeta).sqrt();
    let pv = SdofFilter::new(fnat, q, dt).unwrap().pseudo_velocity(&vec![a; 3000]).unwrap();
    let scale = a / wn; // |PV| of the static deflection
    for (k, v) in pv.iter().enumerate() {
        let t = k as f64 * dt;
        let z = -(a / (wn * wn))
            * (1.0 - (-zeta * wn * t).exp() * ((wd * t).cos() + zeta / (1.0 - zeta * zeta).sqrt() * (wd * t).sin()));
        assert!((v - wn * z).abs() < 1e-11 * scale, "k {k}: {v} vs {}", wn * z);
    }
}

/// FDS of a long sine at one oscillator's fn: its damage is that of ~f0 T cycles of range 2 P,
/// P = Q sinc^2(fn dt) A / omega_n the steady PV amplitude (a little less: the build-up), the
/// spectrum peaks there, and scaling the input by a scales every line by |a|^m.
#[test]
fn fds_of_a_sine() {
    let dt = 1e-3;
    let f0 = 20.0;
    let t = 10.0;
    let n = (t / dt) as usize;
    let a = 1.0;
    let x = common::sine(n, dt, f0, a, 0.0);
    let m = 5.0;
    let mut fns = log_spaced_frequencies(2.0, 200.0, 41).unwrap();
    fns.push(f0);
    let fds = fatigue_damage_spectrum(&x, dt, &fns, DEFAULT_Q, m).unwrap();
    let at = fds.damage[fns.len() - 1];
    let wn = 2.0 * PI * f0;
    let sinc2 = ((PI * f0 * dt).sin() / (PI * f0 * dt)).powi(2);
    let p = DEFAULT_Q * sinc2 * a / wn;
    let ideal = f0 * t * (2.0 * p).powf(m);
    assert!(at / ideal > 0.9 && at / ideal < 1.005, "{at} vs {ideal}");
    let imax = (0..fns.len()).max_by(|&i, &j| fds.damage[i].total_cmp(&fds.damage[j])).unwrap();
    assert_eq!(fns[imax], f0);
    let y: Vec<f64> = x.iter().map(|v| -3.0 * v).collect();
    let fy = fatigue_damage_spectrum(&y, dt, &fns, DEFAULT_Q, m).unwrap();
    for (dy, dx) in fy.damage.iter().zip(&fds.damage) {
        assert!((dy / (3f64.powf(m) * dx) - 1.0).abs() < 1e-9);
    }
    // Consistent with counting the filter's output directly.
    let pv = SdofFilter::new(55.0, DEFAULT_Q, dt).unwrap().pseudo_velocity(&x).unwrap();
    let direct: f64 = rainflow(&pv).unwrap().iter().map(|c| c.count * c.range.powf(m)).sum();
    let one = fatigue_damage_spectrum(&x, dt, &[55.0], DEFAULT_Q, m).unwrap().damage[0];
    assert!((one / direct - 1.0).abs() < 1e-12);
}

#[test]
fn the_target_band_is_where_the_target_has_its_energy() {
    // a band-limited random-phase multisine, 5-20 Hz, at 200 Hz: lines outside are empty
    let (dt, n) = (0.005, 1 << 14);
    let x: Vec<f64> = (0..n)
        .map(|i| {
            let t = i as f64 * dt;
            (5..=20).map(|f| (2.0 * std::f64::consts::PI * f as f64 * t + f as f64 * 1.3).sin()).sum::<f64>()
        })
        .collect();
    let p = welch_psd(&x, dt, 1024).unwrap();
    let [lo, hi] = target_band(&p);
    assert!(lo > 3.0 && lo <= 5.0, "{lo}");
    assert!((20.0..23.0).contains(&hi), "{hi}");
}
