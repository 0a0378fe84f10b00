//! The example FMUs (`rigloop-fmu`, built from `plant/fmu/c/quarter_car.c`) against the
//! built-in presets they reproduce, through the same `Simulator` API, under both FMI
//! interfaces; a block split never changes a result; every play starts from the initial state.

use rigloop_plant::{Model, SimError, Simulator};
use rigloop_scenario::scenario::{FmuInterface, ModelSpec};
use std::collections::BTreeMap;

/// A broadband drive of `samples` samples (zero at first).
fn drive(samples: usize) -> Vec<f64> {
    (0..samples)
        .map(|i| if i < 20 { 0.0 } else { 800.0 * ((i as f64) * 0.013).sin() + 300.0 * ((i * 7 % 5) as f64 - 2.0) })
        .collect()
}

fn run(sim: &mut Simulator, d: &[f64], block: usize) -> Vec<f64> {
    let mut out = vec![0.0; d.len() * sim.n_outputs()];
    sim.reset();
    for (u, y) in d.chunks(block).zip(out.chunks_mut(block * sim.n_outputs())) {
        sim.run_block(u, y).unwrap();
    }
    out
}

/// Largest difference relative to the largest magnitude of `b`.
fn rel_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    let scale = b.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    a.iter().zip(b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs())) / scale
}

fn fmu_spec(path: &std::path::Path, interface: Option<FmuInterface>, parameters: &[(&str, f64)]) -> ModelSpec {
    ModelSpec {
        fmu: Some(path.to_path_buf()),
        inputs: vec!["f".into()],
        outputs: vec!["z".into(), "zu".into()],
        parameters: parameters.iter().map(|(k, v)| (k.to_string(), *v)).collect(),
        interface,
        ..ModelSpec::default()
    }
}

/// The thesis' nonlinear quarter car (docs/thesis-cases.md).
const THESIS_NL: &[(&str, f64)] = &[("ks", 10_500.0), ("ks_3", 31_500.0), ("kt", 80_000.0), ("kt_3", 240_000.0)];

#[test]
fn the_quarter_car_fmu_matches_the_preset_under_both_interfaces() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("quarter-car.fmu");
    rigloop_fmu::example::write("quarter-car", &path).unwrap();
    let dt = 0.001;
    let d = drive(4000);
    for params in [&[][..], THESIS_NL] {
        let overrides: BTreeMap<String, f64> = params.iter().map(|(k, v)| (k.to_string(), *v)).collect();
        let preset = rigloop_plant::presets::build("quarter-car", &overrides).unwrap();
        let reference = run(&mut Simulator::new(&preset, dt), &d, 4000);
        assert!(reference.iter().any(|y| y.abs() > 1e-4), "the drive moves the car");
        for (interface, tolerance) in [(FmuInterface::ModelExchange, 1e-12), (FmuInterface::CoSimulation, 1e-12)] {
            let model = Model::from_spec(&fmu_spec(&path, Some(interface), params)).unwrap();
            let mut sim = Simulator::try_new(&model, dt).unwrap();
            assert_eq!(sim.kernel(), "fmu");
            let whole = run(&mut sim, &d, 4000);
            let diff = rel_diff(&whole, &reference);
            eprintln!("{interface:?} {params:?}: largest difference {diff:e} of the largest response");
            assert!(diff <= tolerance, "{interface:?}: {diff:e}");
            // Blocks of 37 samples, a second play on the same simulator: the same bits.
            let blocks = run(&mut sim, &d, 37);
            assert!(whole.iter().zip(&blocks).all(|(a, b)| a.to_bits() == b.to_bits()), "{interface:?}");
        }
    }
}

#[test]
fn a_parameter_changes_the_fmu_and_the_default_interface_is_model_exchange() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("qc.fmu");
    rigloop_fmu::example::write("quarter-car", &path).unwrap();
    let model = Model::from_spec(&fmu_spec(&path, None, &[])).unwrap();
    assert_eq!(model.fmu.as_ref().unwrap().interface(), rigloop_fmu::Interface::ModelExchange);
    let d = drive(2000);
    let base = run(&mut Simulator::new(&model, 0.001), &d, 2000);
    let stiffer = Model::from_spec(&fmu_spec(&path, None, &[("ks", 84_000.0)])).unwrap();
    let other = run(&mut Simulator::new(&stiffer, 0.001), &d, 2000);
    assert!(rel_diff(&other, &base) > 1e-3);
}

#[test]
fn the_non_smooth_fmu_matches_the_non_smooth_preset() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("qcns.fmu");
    rigloop_fmu::example::write("quarter-car-ns", &path).unwrap();
    let preset = rigloop_plant::presets::build("quarter-car-ns", &BTreeMap::new()).unwrap();
    // Strong enough to close the bump stop and lift the wheel.
    let d: Vec<f64> = drive(4000).iter().map(|u| 8.0 * u).collect();
    let reference = run(&mut Simulator::new(&preset, 0.001), &d, 4000);
    for interface in [FmuInterface::ModelExchange, FmuInterface::CoSimulation] {
        let model = Model::from_spec(&fmu_spec(&path, Some(interface), &[])).unwrap();
        let out = run(&mut Simulator::new(&model, 0.001), &d, 4000);
        let diff = rel_diff(&out, &reference);
        eprintln!("non-smooth {interface:?}: {diff:e}");
        assert!(diff <= 1e-12, "{interface:?}: {diff:e}");
    }
    // The bump stop closed (d < -0.015) and the wheel lifted off (zu above its static
    // deflection (M + mu) g / kt) somewhere.
    assert!(reference.chunks(2).any(|y| y[0] - y[1] < -0.015), "the bump stop never closed");
    assert!(reference.chunks(2).any(|y| 320_000.0 * y[1] > 276.0 * 9.81), "the wheel never lifted off");
}

#[test]
fn an_error_status_mid_play_is_an_fmu_failure_with_its_message_and_the_next_play_starts_afresh() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("qc.fmu");
    rigloop_fmu::example::write("quarter-car", &path).unwrap();
    for interface in [FmuInterface::ModelExchange, FmuInterface::CoSimulation] {
        let model = Model::from_spec(&fmu_spec(&path, Some(interface), &[("fail_time", 0.5)])).unwrap();
        let mut sim = Simulator::new(&model, 0.001);
        let d = drive(1000);
        let mut out = vec![0.0; 2000];
        sim.reset();
        let e = sim.run_block(&d, &mut out).unwrap_err();
        let SimError::Fmu(e) = e else { panic!("{interface:?}: {e}") };
        let text = e.to_string();
        assert!(text.contains("fmi2Error") && text.contains("injected failure at t = 0.5"), "{text}");
        // A new play: reset brings a fresh instance, which fails at the same time again.
        sim.reset();
        let mut first = vec![0.0; 800];
        sim.run_block(&d[..400], &mut first).unwrap();
    }
}

/// The FMI 3.0 quarter car (`quarter-car-fmi3`) against the built-in preset: Model Exchange
/// gives the preset's bits (rigloop's RK4 on the FMU's derivatives, as for the FMI 2.0 FMU);
/// Co-Simulation holds the input over each step (FMI 3.0 has no input derivatives) where the
/// preset ramps it, a difference bounded here and printed.
#[test]
fn the_fmi3_quarter_car_matches_the_preset_under_both_interfaces() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("quarter-car-fmi3.fmu");
    rigloop_fmu::example::write("quarter-car-fmi3", &path).unwrap();
    let dt = 0.001;
    let d = drive(4000);
    for params in [&[][..], THESIS_NL] {
        let overrides: BTreeMap<String, f64> = params.iter().map(|(k, v)| (k.to_string(), *v)).collect();
        let preset = rigloop_plant::presets::build("quarter-car", &overrides).unwrap();
        let reference = run(&mut Simulator::new(&preset, dt), &d, 4000);
        assert!(reference.iter().any(|y| y.abs() > 1e-4), "the drive moves the car");
        let model = Model::from_spec(&fmu_spec(&path, None, params)).unwrap();
        assert_eq!(model.fmu.as_ref().unwrap().interface(), rigloop_fmu::Interface::ModelExchange);
        assert_eq!(model.fmu.as_ref().unwrap().version(), "3.0");
        let mut sim = Simulator::try_new(&model, dt).unwrap();
        let me = run(&mut sim, &d, 4000);
        assert!(me.iter().zip(&reference).all(|(a, b)| a.to_bits() == b.to_bits()), "Model Exchange {params:?}");
        let blocks = run(&mut sim, &d, 37);
        assert!(me.iter().zip(&blocks).all(|(a, b)| a.to_bits() == b.to_bits()), "Model Exchange in blocks");

        let model = Model::from_spec(&fmu_spec(&path, Some(FmuInterface::CoSimulation), params)).unwrap();
        let mut sim = Simulator::try_new(&model, dt).unwrap();
        let cs = run(&mut sim, &d, 4000);
        let diff = rel_diff(&cs, &reference);
        eprintln!("FMI 3.0 CoSimulation {params:?}: largest difference {diff:e} of the largest response");
        assert!(diff > 0.0 && diff <= 2e-2, "Co-Simulation {params:?}: {diff:e}");
        let blocks = run(&mut sim, &d, 37);
        assert!(cs.iter().zip(&blocks).all(|(a, b)| a.to_bits() == b.to_bits()), "Co-Simulation in blocks");
    }
}

#[test]
fn an_fmi3_error_status_mid_play_names_the_fmi3_function() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("qc3.fmu");
    rigloop_fmu::example::write("quarter-car-fmi3", &path).unwrap();
    for interface in [FmuInterface::ModelExchange, FmuInterface::CoSimulation] {
        let model = Model::from_spec(&fmu_spec(&path, Some(interface), &[("fail_time", 0.5)])).unwrap();
        let mut sim = Simulator::new(&model, 0.001);
        let d = drive(1000);
        let mut out = vec![0.0; 2000];
        sim.reset();
        let e = sim.run_block(&d, &mut out).unwrap_err();
        let SimError::Fmu(e) = e else { panic!("{interface:?}: {e}") };
        let text = e.to_string();
        assert!(text.contains("fmi3Error") && text.contains("injected failure at t = 0.5"), "{text}");
        sim.reset();
        let mut first = vec![0.0; 800];
        sim.run_block(&d[..400], &mut first).unwrap();
    }
}
