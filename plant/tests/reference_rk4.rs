//! The hand-written half-car RK4 (the `rk4` bench's baseline) integrates the same equations with
//! the same scheme as the generic simulator on the `half-car` preset: their trajectories agree to
//! rounding over a few hundred steps, linear and cubic, so the bench compares like with like.

use rigloop_plant::{presets, Simulator};
use rigloop_plant_testdata::{thesis_cubic_half_car, HalfCarParams, HalfCarRk4};
use std::collections::BTreeMap;

/// Max over channels of (max |difference| / max |value|) between the two trajectories.
fn compare(overrides: &BTreeMap<String, f64>, dt: f64, steps: usize, amplitude: f64) -> f64 {
    let model = presets::build("half-car", overrides).unwrap();
    let mut generic = Simulator::new(&model, dt);
    let mut hand = HalfCarRk4::new(HalfCarParams::preset(overrides), dt);
    // A deterministic broadband force pair, different on the two wheels.
    let drive: Vec<f64> = (0..steps)
        .flat_map(|t| {
            let t = t as f64 * dt;
            [
                amplitude * ((7.0 * t).sin() + 0.5 * (53.0 * t).sin() + 0.3 * (131.0 * t).cos()),
                amplitude * ((11.0 * t).cos() - 0.4 * (71.0 * t).sin() + 0.2 * (167.0 * t).sin()),
            ]
        })
        .collect();
    let mut a = vec![0.0; 4 * steps];
    let mut b = vec![0.0; 4 * steps];
    // Blocks of different sizes on the two sides: a block split must not matter either.
    for (d, y) in drive.chunks(2 * 37).zip(a.chunks_mut(4 * 37)) {
        generic.run_block(d, y).unwrap();
    }
    for (d, y) in drive.chunks(2 * 50).zip(b.chunks_mut(4 * 50)) {
        hand.run_block(d, y);
    }
    let mut worst: f64 = 0.0;
    for ch in 0..4 {
        let scale = a.iter().skip(ch).step_by(4).fold(0.0f64, |m, x| m.max(x.abs()));
        assert!(scale > 0.0, "channel {ch} never moved");
        let diff = a.iter().zip(&b).skip(ch).step_by(4).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        worst = worst.max(diff / scale);
    }
    worst
}

#[test]
fn hand_written_half_car_matches_the_generic_kernel_linear() {
    let rel = compare(&BTreeMap::new(), 0.001, 400, 1000.0);
    assert!(rel < 1e-12, "relative difference {rel:e}");
}

#[test]
fn hand_written_half_car_matches_the_generic_kernel_cubic() {
    // The thesis' cubic half car (thesis-4dof-nl's parameters), driven hard enough for the cubic
    // terms to matter.
    let nl = thesis_cubic_half_car();
    let rel = compare(&nl, 0.001, 400, 10_000.0);
    assert!(rel < 1e-12, "relative difference {rel:e}");
    // And the cubic terms do change the trajectory (the test would not notice a dropped term
    // otherwise).
    let model = presets::build("half-car", &nl).unwrap();
    let linear: BTreeMap<String, f64> =
        nl.iter().filter(|(k, _)| !k.ends_with("_3")).map(|(k, v)| (k.clone(), *v)).collect();
    let lin = presets::build("half-car", &linear).unwrap();
    let drive: Vec<f64> = (0..800).map(|i| 10_000.0 * ((i as f64) * 0.013).sin()).collect();
    let (mut y1, mut y2) = (vec![0.0; 1600], vec![0.0; 1600]);
    Simulator::new(&model, 0.001).run_block(&drive, &mut y1).unwrap();
    Simulator::new(&lin, 0.001).run_block(&drive, &mut y2).unwrap();
    let d = y1.iter().zip(&y2).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    let s = y2.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    assert!(d > 1e-3 * s, "cubic terms had no effect: {d:e} of {s:e}");
}
