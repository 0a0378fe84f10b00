//! Per-sample cost of an FMU plant against the built-in kernel (`BENCHMARKS.md`, FMU plants):
//! 8192 samples of the quarter car, thesis cubic parameters, on the built-in pattern kernel, on
//! the example FMU under Model Exchange (rigloop's RK4 calling the FMU's derivatives: four
//! derivative evaluations of four FMI calls each, plus the sample's own) and under
//! Co-Simulation (one `fmi2DoStep` per sample), and the same for its FMI 3.0 twin
//! (`quarter-car-fmi3`: `fmi3...` calls, Co-Simulation with the input held), run round-robin
//! `ROUNDS` times (default 200); the minimum of each is the least-disturbed run. Also checks the
//! FMUs' responses against the kernel's (Model Exchange: the same bits).
//!
//! `cargo run --release -p rigloop-plant --example fmu_timing [ROUNDS]`

use rigloop_plant::{presets, Model, Simulator};
use rigloop_plant_testdata::bench_forces;
use rigloop_scenario::scenario::{FmuInterface, ModelSpec};
use std::collections::BTreeMap;
use std::hint::black_box;
use std::time::{Duration, Instant};

const STEPS: usize = 8192;
const DT: f64 = 0.001;

fn main() {
    let rounds: usize = std::env::args().nth(1).map(|a| a.parse().expect("ROUNDS is a count")).unwrap_or(200);
    let params: BTreeMap<String, f64> = [("ks", 10_500.0), ("ks_3", 31_500.0), ("kt", 80_000.0), ("kt_3", 240_000.0)]
        .iter()
        .map(|(k, v)| (k.to_string(), *v))
        .collect();
    let dir = std::env::temp_dir().join(format!("rigloop-fmu-timing-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("quarter-car.fmu");
    rigloop_fmu::example::write("quarter-car", &path).unwrap();
    let path3 = dir.join("quarter-car-fmi3.fmu");
    rigloop_fmu::example::write("quarter-car-fmi3", &path3).unwrap();
    let fmu = |path: &std::path::Path, interface| ModelSpec {
        fmu: Some(path.to_path_buf()),
        inputs: vec!["f".into()],
        outputs: vec!["z".into(), "zu".into()],
        parameters: params.clone(),
        interface: Some(interface),
        ..ModelSpec::default()
    };
    let models = [
        ("built-in kernel", presets::build("quarter-car", &params).unwrap()),
        ("FMI 2.0 model-exchange", Model::from_spec(&fmu(&path, FmuInterface::ModelExchange)).unwrap()),
        ("FMI 2.0 co-simulation", Model::from_spec(&fmu(&path, FmuInterface::CoSimulation)).unwrap()),
        ("FMI 3.0 model-exchange", Model::from_spec(&fmu(&path3, FmuInterface::ModelExchange)).unwrap()),
        ("FMI 3.0 co-simulation", Model::from_spec(&fmu(&path3, FmuInterface::CoSimulation)).unwrap()),
    ];
    let drive = bench_forces(STEPS, 1, 1000.0);
    let mut cases: Vec<(&str, Simulator, Vec<f64>, Duration)> = models
        .iter()
        .map(|(label, model)| (*label, Simulator::new(model, DT), vec![0.0; STEPS * 2], Duration::MAX))
        .collect();
    for _ in 0..rounds {
        for (_, sim, out, best) in &mut cases {
            let t = Instant::now();
            sim.reset();
            sim.run_block(black_box(&drive), out).unwrap();
            black_box(out[out.len() - 1]);
            *best = (*best).min(t.elapsed());
        }
    }
    let reference = cases[0].2.clone();
    let scale = reference.iter().fold(0.0f64, |m, y| m.max(y.abs()));
    println!("minimum of {rounds} alternating runs of {STEPS} samples, quarter car (thesis cubic), dt = {DT} s");
    for (label, _, out, best) in &cases {
        let diff = out.iter().zip(&reference).fold(0.0f64, |m, (a, b)| m.max((a - b).abs())) / scale;
        println!(
            "{label:22} {:8.1} ns/sample   {:6.1}x the kernel   largest difference {diff:.1e} of the largest response",
            best.as_nanos() as f64 / STEPS as f64,
            best.as_secs_f64() / cases[0].3.as_secs_f64()
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
