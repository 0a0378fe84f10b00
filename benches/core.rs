//! Core speed: RK4 steps on the half car, FRF inversion, one correction, and whole thesis-4dof-nl
//! campaigns in-process and through the `rigloop solo` binary (process start and run directory
//! included). Figures go to BENCHMARKS.md.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use rigloop::load::{load, ScenarioArgs};
use rigloop::prepare::prepare;
use rigloop_estimator::{run_campaign, CorrectionLaw, FixedFrfLaw, LawPlanner, NoObserver, PlayedCycle};
use rigloop_plant::{presets, Simulator};
use std::collections::BTreeMap;
use std::hint::black_box;

fn rk4(c: &mut Criterion) {
    let mut g = c.benchmark_group("rk4");
    for (preset, params) in [
        ("half-car", BTreeMap::new()),
        ("half-car-nl", BTreeMap::from([("k1_3".to_string(), 27600.0), ("k3_3".to_string(), 330000.0)])),
    ] {
        let model = presets::build("half-car", &params).unwrap();
        let n = 8192;
        let drive: Vec<f64> = (0..2 * n).map(|i| ((i * 7919) % 201) as f64 * 10.0 - 1000.0).collect();
        let mut out = vec![0.0; 4 * n];
        let mut sim = Simulator::new(&model, 0.01);
        g.throughput(Throughput::Elements(n as u64));
        g.bench_function(format!("{preset} 8192 steps"), |b| {
            b.iter(|| {
                sim.reset();
                sim.run_block(black_box(&drive), &mut out).unwrap();
                black_box(out[4 * n - 1])
            })
        });
    }
    g.finish();
}

fn campaign(c: &mut Criterion) {
    let args = ScenarioArgs { scenario: Some("thesis-4dof-nl".into()), quiet: true, ..ScenarioArgs::default() };
    let loaded = load(&args).unwrap();
    let mut g = c.benchmark_group("campaign");
    g.sample_size(20);
    g.bench_function("thesis-4dof-nl in-process (target simulation included)", |b| {
        b.iter(|| {
            let p = prepare(loaded.clone()).unwrap();
            let planner = LawPlanner::from_spec(&p.setup.spec.iteration);
            black_box(run_campaign(&p.setup, planner, &mut p.rig().unwrap(), &mut NoObserver).unwrap().iterations)
        })
    });
    let p = prepare(loaded.clone()).unwrap();
    let setup = &p.setup;
    let planner = LawPlanner::from_spec(&setup.spec.iteration);
    let result = run_campaign(setup, planner, &mut p.rig().unwrap(), &mut NoObserver).unwrap();
    g.bench_function("inverse 4x2 on 4097 lines (faer SVD)", |b| {
        b.iter(|| black_box(rigloop_estimator::InverseFrf::new(&result.frf, 1e-3)))
    });
    let mut law = FixedFrfLaw::new(
        &result.frf,
        setup.spec.iteration.regularisation,
        &mut rigloop_estimator::spectrum::FftPlanner::new(),
    );
    let mut step = vec![0.0; setup.n * 2];
    g.bench_function("one correction (FFT 4 ch, H+ E, iFFT 2 ch)", |b| {
        b.iter(|| {
            let cycle = PlayedCycle {
                target: &setup.target.values,
                drive: &result.final_drive,
                response: Some(black_box(&result.final_response)),
            };
            law.step(&cycle, &mut step)
        })
    });
    let exe = env!("CARGO_BIN_EXE_rigloop");
    let dir = std::env::temp_dir().join(format!("rigloop-bench-{}", std::process::id()));
    g.bench_function("rigloop solo thesis-4dof-nl (process, run dir, plots)", |b| {
        b.iter_batched(
            || {
                let _ = std::fs::remove_dir_all(&dir);
            },
            |_| {
                let out = std::process::Command::new(exe)
                    .args(["solo", "--scenario", "thesis-4dof-nl", "--quiet", "--json", "--out"])
                    .arg(&dir)
                    .output()
                    .unwrap();
                assert!(out.status.success());
            },
            BatchSize::PerIteration,
        )
    });
    let _ = std::fs::remove_dir_all(&dir);
    g.finish();
}

criterion_group!(benches, rk4, campaign);
criterion_main!(benches);
