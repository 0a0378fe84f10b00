//! Alternating minimum-of-N timing of the RK4 kernels (`BENCHMARKS.md`, kernel benches): 8192
//! steps of every preset on the kernel generated for its pattern and on the general kernel,
//! and the hand-written cubic half car, run round-robin `ROUNDS` times (default 400); the minimum
//! of each is the least-disturbed run, which is what a shared machine can still measure. Also
//! checks that both kernels give the same bits.
//!
//! `cargo run --release -p rigloop-plant --example rk4_timing [ROUNDS]`

use rigloop_plant::{presets, Simulator};
use rigloop_plant_testdata::{bench_forces, thesis_cubic_half_car, HalfCarParams, HalfCarRk4};
use std::collections::BTreeMap;
use std::hint::black_box;
use std::time::{Duration, Instant};

const STEPS: usize = 8192;
const DT: f64 = 0.001;

/// One timed case: a closure running 8192 steps from rest into its output buffer.
struct Case {
    label: String,
    run: Box<dyn FnMut() -> f64>,
    best: Duration,
}

fn main() {
    let rounds: usize = std::env::args().nth(1).map(|a| a.parse().expect("ROUNDS is a count")).unwrap_or(400);
    let models = [
        ("sdof", "sdof", BTreeMap::new()),
        ("quarter-car", "quarter-car", BTreeMap::new()),
        ("half-car", "half-car", BTreeMap::new()),
        ("half-car cubic", "half-car", thesis_cubic_half_car()),
        ("full-car", "full-car", BTreeMap::new()),
    ];
    let mut cases = Vec::new();
    for (label, preset, params) in &models {
        let model = presets::build(preset, params).unwrap();
        let drive = bench_forces(STEPS, model.n_inputs(), 1000.0);
        let mut outs = Vec::new();
        for (kind, mut sim) in [("pattern", Simulator::new(&model, DT)), ("general", Simulator::general(&model, DT))] {
            let drive = drive.clone();
            let mut out = vec![0.0; STEPS * model.n_outputs()];
            sim.reset();
            sim.run_block(&drive, &mut out).unwrap();
            outs.push(out.clone());
            let name = sim.kernel();
            cases.push(Case {
                label: format!("{kind} ({name}) {label}"),
                run: Box::new(move || {
                    sim.reset();
                    sim.run_block(black_box(&drive), &mut out).unwrap();
                    black_box(out[out.len() - 1])
                }),
                best: Duration::MAX,
            });
        }
        let same = outs[0].iter().zip(&outs[1]).all(|(a, b)| a.to_bits() == b.to_bits());
        assert!(same, "{label}: the pattern and general kernels differ");
    }
    for (label, params) in [("half-car", BTreeMap::new()), ("half-car cubic", thesis_cubic_half_car())] {
        let mut hand = HalfCarRk4::new(HalfCarParams::preset(&params), DT);
        let drive = bench_forces(STEPS, 2, 1000.0);
        let mut out = vec![0.0; STEPS * 4];
        cases.push(Case {
            label: format!("hand-written {label}"),
            run: Box::new(move || {
                hand.reset();
                hand.run_block(black_box(&drive), &mut out);
                black_box(out[out.len() - 1])
            }),
            best: Duration::MAX,
        });
    }
    for _ in 0..rounds {
        for c in &mut cases {
            let t = Instant::now();
            black_box((c.run)());
            c.best = c.best.min(t.elapsed());
        }
    }
    println!("minimum of {rounds} alternating runs of {STEPS} steps (same bits: checked)");
    for c in &cases {
        println!("{:40} {:8.1} µs", c.label, c.best.as_secs_f64() * 1e6);
    }
}
