//! Identified FRFs against the analytic `(-w^2 M + i w C + K)^-1 B`, the pseudo-inverse identity
//! `H+ H = I`, and the excitation signals' spectra.

use num_complex::Complex64;
use rigloop_estimator::cmat;
use rigloop_estimator::frf::{estimate_h1, plan_identification, FrfMatrix, IdentificationPlan};
use rigloop_estimator::inverse::InverseFrf;
use rigloop_estimator::signals::{band_lines, Schroeder};
use rigloop_estimator::spectrum::CycleFft;
use rigloop_plant::{presets, Model, SimulatedRig, Simulator};
use rigloop_rig::Rig;
use rigloop_scenario::scenario::{IdentMode, IdentificationSpec, SignalKind};
use std::collections::BTreeMap;

/// Analytic output FRF `S (-w^2 M + i w C + K)^-1 B` at `f` Hz (row-major n_out x n_in).
fn analytic(model: &Model, f: f64) -> Vec<Complex64> {
    let n = model.n_dofs();
    let w = 2.0 * std::f64::consts::PI * f;
    let k = model.stiffness_matrix();
    let c = model.damping_matrix();
    let mut a: Vec<Complex64> = (0..n * n)
        .map(|idx| {
            let (r, col) = (idx / n, idx % n);
            let m = if r == col { model.mass[r] } else { 0.0 };
            Complex64::new(k[idx] - w * w * m, w * c[idx])
        })
        .collect();
    let mut work = vec![Complex64::new(0.0, 0.0); n * n];
    assert!(cmat::invert(&mut a, n, &mut work));
    let (n_out, n_in) = (model.n_outputs(), model.n_inputs());
    let mut h = vec![Complex64::new(0.0, 0.0); n_out * n_in];
    for i in 0..n_out {
        for j in 0..n_in {
            let mut s = Complex64::new(0.0, 0.0);
            for p in 0..n {
                for q in 0..n {
                    s += model.outputs[i].vector[p] * a[p * n + q] * model.inputs[j].vector[q];
                }
            }
            h[i * n_in + j] = s;
        }
    }
    h
}

/// Plays every identification play of `plan` on `rig` and returns the measured responses.
fn play_plan(plan: &IdentificationPlan, rig: &mut SimulatedRig, n_out: usize) -> Vec<Vec<f64>> {
    let mut fft = CycleFft::new(plan.n);
    let mut drive = vec![0.0; plan.n * plan.n_in];
    plan.requests
        .iter()
        .enumerate()
        .map(|(i, req)| {
            plan.render(i, &mut fft, &mut drive);
            let mut r = vec![0.0; req.measured as usize * plan.n * n_out];
            rig.play(req, &drive, &mut r).unwrap();
            r
        })
        .collect()
}

fn identify(model: &Model, spec: &IdentificationSpec, n: usize, dt: f64, settle: u32) -> FrfMatrix {
    let plan = plan_identification(spec, n, dt, model.n_inputs(), settle, 7);
    let mut rig = SimulatedRig::new(Simulator::new(model, dt), None);
    let responses = play_plan(&plan, &mut rig, model.n_outputs());
    estimate_h1(&plan, &responses, model.n_outputs())
}

fn frob(v: &[Complex64]) -> f64 {
    v.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt()
}

/// Largest relative error of the identified FRF on lines up to `f_hi` Hz.
fn worst_error(model: &Model, frf: &FrfMatrix, f_lo: f64, f_hi: f64) -> f64 {
    let mut worst: f64 = 0.0;
    let mut count = 0;
    for k in 0..frf.lines() {
        let f = frf.frequency(k);
        if f < f_lo || f > f_hi {
            continue;
        }
        assert!(frf.active[k], "line {k} ({f} Hz) not identified");
        let truth = analytic(model, f);
        let diff: Vec<Complex64> = frf.at(k).iter().zip(&truth).map(|(a, b)| a - b).collect();
        worst = worst.max(frob(&diff) / frob(&truth));
        count += 1;
    }
    assert!(count > 5, "only {count} lines compared");
    worst
}

fn spec(signal: SignalKind, mode: IdentMode, band: [f64; 2]) -> IdentificationSpec {
    IdentificationSpec {
        signal,
        amplitude: 1000.0,
        band: Some(band),
        periods: 2,
        mode,
        realisations: None,
        min_coherence: 0.0,
        dc_offset: None,
        samples: None,
    }
}

fn check_against_analytic(preset: &str, signal: SignalKind, mode: IdentMode) {
    let model = presets::build(preset, &BTreeMap::new()).unwrap();
    let dt = 1e-3;
    let n = 4096;
    let frf = identify(&model, &spec(signal, mode, [0.0, 100.0]), n, dt, 3);
    let low = worst_error(&model, &frf, 0.0, 10.0);
    let high = worst_error(&model, &frf, 0.0, 100.0);
    eprintln!("{preset} {signal:?} {mode:?}: worst relative error {low:.3e} below 10 Hz, {high:.3e} up to 100 Hz");
    assert!(low < 1e-3, "{preset}: relative error {low} below 10 Hz");
    assert!(high < 5e-2, "{preset}: relative error {high} up to 100 Hz");
    // The interpolation's sinc^2 attenuation is what remains: the error is not zero at 100 Hz.
    assert!(high > 1e-4, "{preset}: suspiciously exact ({high})");
}

#[test]
fn quarter_car_frf_matches_analytic() {
    check_against_analytic("quarter-car", SignalKind::Schroeder, IdentMode::Simo);
}

#[test]
fn half_car_frf_matches_analytic_simo() {
    check_against_analytic("half-car", SignalKind::Schroeder, IdentMode::Simo);
}

#[test]
fn half_car_frf_matches_analytic_mimo() {
    check_against_analytic("half-car", SignalKind::Multisine, IdentMode::Mimo);
}

#[test]
fn zero_frequency_line_is_identified() {
    let model = presets::build("half-car", &BTreeMap::new()).unwrap();
    for signal in [SignalKind::Schroeder, SignalKind::Chirp, SignalKind::Multisine, SignalKind::Pulse] {
        let frf = identify(&model, &spec(signal, IdentMode::Simo, [0.0, 50.0]), 1024, 0.01, 3);
        assert!(frf.active[0], "{signal:?}: DC line not identified");
        let truth = analytic(&model, 0.0);
        let diff: Vec<Complex64> = frf.at(0).iter().zip(&truth).map(|(a, b)| a - b).collect();
        assert!(frob(&diff) / frob(&truth) < 1e-6, "{signal:?}: DC static gain off");
    }
}

#[test]
fn pseudo_inverse_times_frf_is_identity_on_well_conditioned_lines() {
    let model = presets::build("half-car", &BTreeMap::new()).unwrap();
    let frf = identify(&model, &spec(SignalKind::Schroeder, IdentMode::Simo, [0.0, 50.0]), 1024, 0.01, 3);
    let inv = InverseFrf::new(&frf, 0.0);
    let (n_in, n_out) = (frf.n_in, frf.n_out);
    let mut checked = 0;
    for k in 0..frf.lines() {
        if !frf.active[k] || inv.condition[k] > 1e6 {
            continue;
        }
        let (hp, h) = (inv.at(k), frf.at(k));
        for a in 0..n_in {
            for b in 0..n_in {
                let v: Complex64 = (0..n_out).map(|i| hp[a * n_out + i] * h[i * n_in + b]).sum();
                let want = if a == b { 1.0 } else { 0.0 };
                assert!((v - want).norm() < 1e-9, "line {k}: (H+H)[{a}][{b}] = {v}");
            }
        }
        checked += 1;
    }
    assert!(checked > 400, "only {checked} lines checked");
    // Inactive lines (Nyquist) have a zero inverse.
    let last = frf.lines() - 1;
    assert!(!frf.active[last] && inv.at(last).iter().all(|x| x.norm() == 0.0));
}

#[test]
fn regularisation_shrinks_the_inverse() {
    let model = presets::build("quarter-car", &BTreeMap::new()).unwrap();
    let frf = identify(&model, &spec(SignalKind::Schroeder, IdentMode::Simo, [0.0, 50.0]), 1000, 0.01, 2);
    let plain = InverseFrf::new(&frf, 0.0);
    let reg = InverseFrf::new(&frf, 0.5);
    for k in 1..frf.lines() - 1 {
        // One input: H+ = h^H / (|h|^2 (1 + r^2)).
        let (p, r) = (frob(plain.at(k)), frob(reg.at(k)));
        assert!((r / p - 1.0 / 1.25).abs() < 1e-9, "line {k}: ratio {}", r / p);
    }
}

#[test]
fn schroeder_has_flat_spectrum_and_requested_peak() {
    let (n, dt) = (1000, 0.01);
    let lines = band_lines(n, dt, [0.0, 20.0], true);
    let mut fft = CycleFft::new(n);
    let x = Schroeder { amplitude: 3000.0, lines: lines.clone() }.render(&mut fft);
    let peak = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!((peak - 3000.0).abs() < 1e-9);
    let mut spec = vec![Complex64::new(0.0, 0.0); fft.lines()];
    fft.forward_channel(&x, 1, 0, &mut spec);
    let mags: Vec<f64> = lines.iter().filter(|&&k| k > 0).map(|&k| spec[k].norm()).collect();
    let (lo, hi) = mags.iter().fold((f64::INFINITY, 0.0f64), |(a, b), m| (a.min(*m), b.max(*m)));
    assert!(hi / lo - 1.0 < 1e-9, "not flat: {lo}..{hi}");
    let outside: f64 = (0..fft.lines()).filter(|k| !lines.contains(k)).map(|k| spec[k].norm()).fold(0.0, f64::max);
    assert!(outside < 1e-9 * hi, "energy outside the band: {outside}");
    // Schroeder phases give a low crest factor.
    let rms = (x.iter().map(|v| v * v).sum::<f64>() / n as f64).sqrt();
    assert!(peak / rms < 2.0, "crest factor {}", peak / rms);
}

#[test]
fn coherence_is_one_without_noise_and_drops_with_sensor_noise() {
    let model = presets::build("quarter-car", &BTreeMap::new()).unwrap();
    let (n, dt) = (1000, 0.01);
    let s = spec(SignalKind::Schroeder, IdentMode::Simo, [0.0, 50.0]);
    let clean = identify(&model, &s, n, dt, 2);
    for k in 1..clean.lines() - 1 {
        assert!(clean.coherence_at(k).iter().all(|c| (c - 1.0).abs() < 1e-9), "line {k}");
    }
    // Sensor noise (as with noise.on = "all") lowers the coherence where the response is weak.
    let plan = plan_identification(&s, n, dt, 1, 2, 7);
    let sensor = rigloop_plant::SensorNoise { seed: 3, sigma: vec![1e-4, 1e-4] };
    let mut rig = SimulatedRig::new(Simulator::new(&model, dt), Some(sensor));
    let responses = play_plan(&plan, &mut rig, 2);
    let noisy = estimate_h1(&plan, &responses, 2);
    let low = noisy.coherence_at(5)[0];
    let high = noisy.coherence_at(450)[0];
    assert!(low > 0.99, "coherence at 0.5 Hz {low}");
    assert!(high < 0.9, "coherence at 45 Hz {high}");
}

#[test]
fn lines_outside_the_band_or_under_min_coherence_are_not_inverted() {
    let model = presets::build("quarter-car", &BTreeMap::new()).unwrap();
    let (n, dt) = (1000, 0.01);
    // Band [0, 20] Hz: lines above it are inactive and their H+ is exactly zero.
    let frf = identify(&model, &spec(SignalKind::Schroeder, IdentMode::Simo, [0.0, 20.0]), n, dt, 2);
    let inv = InverseFrf::new(&frf, 1e-3);
    let (mut inside, mut outside) = (0, 0);
    for k in 0..frf.lines() {
        if frf.frequency(k) > 20.0 + 1e-9 {
            assert!(!frf.active[k], "line {k} ({} Hz) outside the band is active", frf.frequency(k));
            assert!(inv.at(k).iter().all(|x| *x == Complex64::new(0.0, 0.0)), "H+ at line {k} is not zero");
            outside += 1;
        } else if frf.active[k] {
            assert!(frob(inv.at(k)) > 0.0, "H+ at in-band line {k} is zero");
            inside += 1;
        }
    }
    assert!(inside > 100 && outside > 100, "{inside} in, {outside} out");
    // min_coherence: with sensor noise the weak high-frequency lines fall under 0.95 and are
    // excluded, the strong low ones stay.
    let mut s = spec(SignalKind::Schroeder, IdentMode::Simo, [0.0, 50.0]);
    s.min_coherence = 0.95;
    let plan = plan_identification(&s, n, dt, 1, 2, 7);
    let sensor = rigloop_plant::SensorNoise { seed: 3, sigma: vec![1e-4, 1e-4] };
    let mut rig = SimulatedRig::new(Simulator::new(&model, dt), Some(sensor));
    let responses = play_plan(&plan, &mut rig, 2);
    let noisy = estimate_h1(&plan, &responses, 2);
    let inv = InverseFrf::new(&noisy, 1e-3);
    assert!(noisy.active[5], "a coherent low line was excluded");
    assert!(!noisy.active[450], "the incoherent 45 Hz line was kept");
    assert!(inv.at(450).iter().all(|x| *x == Complex64::new(0.0, 0.0)));
    for k in 1..noisy.lines() - 1 {
        let c = noisy.coherence_at(k).iter().cloned().fold(f64::INFINITY, f64::min);
        if c < 0.95 {
            assert!(!noisy.active[k], "line {k} with coherence {c} is active");
        }
    }
}
