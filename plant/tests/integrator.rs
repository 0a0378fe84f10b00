//! RK4 against the exact response of a damped linear SDOF, and the step check.

use rigloop_plant::presets;
use rigloop_plant::{Model, Simulator};
use rigloop_stability::{check_step, StepError};
use std::collections::BTreeMap;

const M: f64 = 100.0;
const K: f64 = 20_000.0;
const C: f64 = 20.0;

fn sdof() -> Model {
    presets::build("sdof", &BTreeMap::new()).unwrap()
}

/// Exact free response from (x0, v0).
fn exact_free(t: f64, x0: f64, v0: f64) -> f64 {
    let w0 = (K / M).sqrt();
    let sigma = C / (2.0 * M);
    let wd = (w0 * w0 - sigma * sigma).sqrt();
    let b = (v0 + sigma * x0) / wd;
    (-sigma * t).exp() * (x0 * (wd * t).cos() + b * (wd * t).sin())
}

/// Exact response from rest to `f cos(W t)`.
fn exact_forced(t: f64, f: f64, w: f64) -> f64 {
    let w0 = (K / M).sqrt();
    let sigma = C / (2.0 * M);
    let wd = (w0 * w0 - sigma * sigma).sqrt();
    let den = num_complex::Complex64::new(K - M * w * w, C * w);
    let g = f / den;
    let xp = |t: f64| (g * num_complex::Complex64::from_polar(1.0, w * t)).re;
    let xp0 = xp(0.0);
    let vp0 = (g * num_complex::Complex64::new(0.0, w)).re;
    let a = -xp0;
    let b = (-vp0 + sigma * a) / wd;
    xp(t) + (-sigma * t).exp() * (a * (wd * t).cos() + b * (wd * t).sin())
}

/// Largest error of the free response over `t_end` seconds at step `dt`, relative to x0.
fn free_error(dt: f64, t_end: f64) -> f64 {
    let model = sdof();
    let mut sim = Simulator::new(&model, dt);
    let (x0, v0) = (0.01, 0.0);
    sim.set_state(&[x0], &[v0]);
    let n = (t_end / dt).round() as usize;
    let drive = vec![0.0; n];
    let mut y = vec![0.0; n];
    // The first sample after a reset is the initial state; set_state did not reset, so mark it
    // by running one sample block first.
    sim.run_block(&drive[..1], &mut y[..1]).unwrap();
    sim.run_block(&drive[1..], &mut y[1..]).unwrap();
    y.iter().enumerate().map(|(i, yi)| (yi - exact_free(i as f64 * dt, x0, v0)).abs() / x0).fold(0.0, f64::max)
}

fn forced_error(dt: f64, t_end: f64) -> f64 {
    let model = sdof();
    let mut sim = Simulator::new(&model, dt);
    let (f, w) = (1000.0, 2.0 * std::f64::consts::PI * 3.0);
    let n = (t_end / dt).round() as usize;
    let drive: Vec<f64> = (0..n).map(|i| f * (w * i as f64 * dt).cos()).collect();
    let mut y = vec![0.0; n];
    sim.run_block(&drive, &mut y).unwrap();
    let scale = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    y.iter().enumerate().map(|(i, yi)| (yi - exact_forced(i as f64 * dt, f, w)).abs() / scale).fold(0.0, f64::max)
}

#[test]
fn free_response_matches_exact_solution_at_small_step() {
    let e = free_error(1e-4, 2.0);
    assert!(e < 1e-6, "relative error {e}");
}

#[test]
fn free_response_error_is_fourth_order() {
    let e1 = free_error(0.01, 2.0);
    let e2 = free_error(0.005, 2.0);
    let ratio = e1 / e2;
    assert!((12.0..20.0).contains(&ratio), "error ratio {ratio} ({e1} -> {e2}) is not ~16");
}

#[test]
fn forced_response_error_is_second_order_from_input_interpolation() {
    let e1 = forced_error(0.004, 2.0);
    let e2 = forced_error(0.002, 2.0);
    let ratio = e1 / e2;
    assert!((3.3..5.0).contains(&ratio), "error ratio {ratio} ({e1} -> {e2}) is not ~4");
    assert!(e2 < 1e-3, "forced error {e2}");
}

#[test]
fn block_split_does_not_change_results() {
    let model = presets::build("half-car", &BTreeMap::from([("k1_3".to_string(), 27600.0)])).unwrap();
    let n = 1000;
    let drive: Vec<f64> = (0..2 * n).map(|i| ((i * 7919) % 101) as f64 * 30.0 - 1500.0).collect();
    let mut whole = vec![0.0; 4 * n];
    let mut sim = Simulator::new(&model, 0.01);
    sim.run_block(&drive, &mut whole).unwrap();
    let mut split = vec![0.0; 4 * n];
    let mut sim = Simulator::new(&model, 0.01);
    let mut at = 0;
    for b in [1usize, 255, 256, 7, 481] {
        sim.run_block(&drive[2 * at..2 * (at + b)], &mut split[4 * at..4 * (at + b)]).unwrap();
        at += b;
    }
    assert_eq!(at, n);
    assert!(whole.iter().zip(&split).all(|(a, b)| a.to_bits() == b.to_bits()));
}

#[test]
fn first_sample_after_reset_is_rest() {
    let model = sdof();
    let mut sim = Simulator::new(&model, 0.01);
    let mut y = [1.0; 3];
    sim.run_block(&[5000.0, 5000.0, 5000.0], &mut y).unwrap();
    assert_eq!(y[0], 0.0);
    assert!(y[1] > 0.0);
    // Moved away from rest, then reset: the state is rest again and the next block starts
    // exactly as a fresh simulator's does, bit for bit.
    let mut more = [0.0; 50];
    sim.run_block(&[5000.0; 50], &mut more).unwrap();
    assert!(sim.positions().iter().any(|q| *q != 0.0) && sim.velocities().iter().any(|v| *v != 0.0));
    sim.reset();
    assert!(sim.positions().iter().all(|q| *q == 0.0) && sim.velocities().iter().all(|v| *v == 0.0));
    let mut after = [1.0; 3];
    sim.run_block(&[5000.0, 5000.0, 5000.0], &mut after).unwrap();
    assert_eq!(after[0], 0.0, "the first sample after reset is at rest");
    assert_eq!(after.map(f64::to_bits), y.map(f64::to_bits), "a reset simulator replays a fresh one");
}

#[test]
fn a_model_without_a_ground_is_a_rigid_body_mode_not_unstable() {
    use rigloop_stability::rigid_body_mode;
    // Two masses joined by one spring: they can translate together.
    let k = [100.0, -100.0, -100.0, 100.0];
    let mode = rigid_body_mode(&k, 2).expect("singular");
    assert!((mode[0] - mode[1]).abs() < 1e-12 && mode[0].abs() == 1.0, "{mode:?}");
    // Ground one of them and the matrix is regular.
    assert_eq!(rigid_body_mode(&[200.0, -100.0, -100.0, 100.0], 2), None);
    // Every preset is grounded.
    for p in ["sdof", "quarter-car", "half-car", "full-car"] {
        let m = presets::build(p, &BTreeMap::new()).unwrap();
        assert_eq!(rigid_body_mode(&m.stiffness_matrix(), m.n_dofs()), None, "{p}");
    }
}

#[test]
fn step_check_refuses_unstable_steps_and_accepts_stable_ones() {
    let qc = presets::build("quarter-car", &BTreeMap::new()).unwrap();
    assert!(check_step(&qc, 0.01).is_ok());
    // Wheel hop near 100 rad/s: lambda*dt about 5 at 50 ms is outside the region.
    match check_step(&qc, 0.05) {
        Err(StepError::TooLarge { max_dt, .. }) => assert!(max_dt > 0.01 && max_dt < 0.05, "max_dt {max_dt}"),
        other => panic!("expected TooLarge, got {other:?}"),
    }
    // Just under and over the reported limit.
    let Err(StepError::TooLarge { max_dt, .. }) = check_step(&qc, 0.05) else { unreachable!() };
    assert!(check_step(&qc, max_dt * 0.999).is_ok());
    assert!(check_step(&qc, max_dt * 1.01).is_err());
}

#[test]
fn divergence_is_reported_not_panicked() {
    // A softening spring (negative cubic) runs away under a large force.
    let model = presets::build("sdof", &BTreeMap::from([("k_3".to_string(), -1.0e9)])).unwrap();
    let mut sim = Simulator::new(&model, 0.01);
    let drive = vec![1.0e6; 2000];
    let mut y = vec![0.0; 2000];
    assert!(sim.run_block(&drive, &mut y).is_err());
}
