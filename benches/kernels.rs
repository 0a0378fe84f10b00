//! Kernel costs against their hand-written floors (issue 10, figures in BENCHMARKS.md):
//!
//! - `rk4`: 8192 RK4 steps of every model preset through the generic [`Simulator`] (the kernel
//!   generated for the model's coupling pattern) and through its general fallback kernel, beside
//!   the hand-written fixed-array RK4 of the cubic half car ([`HalfCarRk4`], same equations and
//!   scheme, checked against the generic kernel in `plant/tests/reference_rk4.rs`). Goal: generic
//!   within 1.3x of hand-written on the cubic half car.
//! - `correction`: one correction step of the laws on thesis-4dof-nl's identified FRF (4 outputs,
//!   2 inputs) at 8192 and 65536 samples, beside the FFTs the circular law needs alone: realfft
//!   forward of the 4 error channels and inverse of the 2 step channels, planned once, on
//!   contiguous buffers. Goal: the fixed-FRF law within 1.5x of those FFTs. With
//!   `RIGLOOP_KERNELS_MIN_OF=N` in the environment the FFTs, the fixed-FRF step and the periodic
//!   `padded` step also run once each in turn for N rounds, and the minimum and median of each
//!   and their ratios to the FFTs are printed (on a shared machine, single criterion runs move
//!   with the load; the alternating minimum exposes all three to the same load).

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use num_complex::Complex64;
use realfft::RealFftPlanner;
use rigloop::load::{load, ScenarioArgs};
use rigloop::prepare::prepare;
use rigloop_estimator::law::linconv::LinearConvolution;
use rigloop_estimator::spectrum::FftPlanner;
use rigloop_estimator::{run_campaign, CorrectionLaw, FixedFrfLaw, LawPlanner, NoObserver, PlayedCycle};
use rigloop_plant::{presets, Simulator};
use rigloop_plant_testdata::{bench_forces, thesis_cubic_half_car, HalfCarParams, HalfCarRk4};
use rigloop_scenario::scenario::{CycleKind, LawKind};
use std::collections::BTreeMap;
use std::hint::black_box;

fn rk4(c: &mut Criterion) {
    const N: usize = 8192;
    let dt = 0.001;
    let mut g = c.benchmark_group("rk4");
    g.throughput(Throughput::Elements(N as u64));
    let presets: Vec<(&str, &str, BTreeMap<String, f64>)> = vec![
        ("sdof", "sdof", BTreeMap::new()),
        ("quarter-car", "quarter-car", BTreeMap::new()),
        ("half-car", "half-car", BTreeMap::new()),
        ("half-car cubic", "half-car", thesis_cubic_half_car()),
        ("full-car", "full-car", BTreeMap::new()),
    ];
    for (label, preset, params) in presets {
        let model = presets::build(preset, &params).unwrap();
        let drive = bench_forces(N, model.n_inputs(), 1000.0);
        let mut out = vec![0.0; N * model.n_outputs()];
        // `Simulator::new` picks the kernel generated for the model's coupling pattern (every
        // preset has one); `Simulator::general` is the fallback any other model runs on.
        for (kind, mut sim) in
            [("generic", Simulator::new(&model, dt)), ("general kernel", Simulator::general(&model, dt))]
        {
            g.bench_function(format!("{kind} {label}"), |b| {
                b.iter(|| {
                    sim.reset();
                    sim.run_block(black_box(&drive), &mut out).unwrap();
                    black_box(out[out.len() - 1])
                })
            });
        }
    }
    let drive = bench_forces(N, 2, 1000.0);
    let mut out = vec![0.0; N * 4];
    for (label, params) in [("half-car", BTreeMap::new()), ("half-car cubic", thesis_cubic_half_car())] {
        let mut hand = HalfCarRk4::new(HalfCarParams::preset(&params), dt);
        g.bench_function(format!("hand-written {label}"), |b| {
            b.iter(|| {
                hand.reset();
                hand.run_block(black_box(&drive), &mut out);
                black_box(out[out.len() - 1])
            })
        });
    }
    g.finish();
}

/// One correction step of `law` on the bench's played cycle (drive and response fixed), as the
/// closure criterion and the min-of-N rounds time.
fn stepper<'a>(
    law: &'a mut dyn CorrectionLaw,
    target: &'a [f64],
    drive: &'a [f64],
    response: &'a [f64],
    step: &'a mut [f64],
) -> impl FnMut() -> f64 + 'a {
    move || {
        let cycle = PlayedCycle { target, drive, response: Some(black_box(response)) };
        law.step(&cycle, step);
        black_box(step[0])
    }
}

fn correction(c: &mut Criterion) {
    let mut g = c.benchmark_group("correction");
    for n in [8192usize, 65536] {
        let args = ScenarioArgs {
            scenario: Some("thesis-4dof-nl".into()),
            quiet: true,
            set: vec![format!("samples={n}"), "iteration.max_iterations=1".into()],
            ..ScenarioArgs::default()
        };
        let p = prepare(load(&args).unwrap()).unwrap();
        let setup = &p.setup;
        let planner = LawPlanner::from_spec(&setup.spec.iteration);
        let result = run_campaign(setup, planner, &mut p.rig().unwrap(), &mut NoObserver).unwrap();
        let (n_in, n_out) = (result.frf.n_in, result.frf.n_out);
        let r = setup.spec.iteration.regularisation;
        let target = &setup.target.values;
        let response = &result.final_response;
        let drive = &result.final_drive;
        let error: Vec<f64> = target.iter().zip(response).map(|(t, y)| t - y).collect();
        let mut step = vec![0.0; n * n_in];
        let mut step2 = vec![0.0; n * n_in];
        g.throughput(Throughput::Elements(n as u64));

        // The floor: the FFTs alone, planned once, contiguous channels, no interleaving.
        let mut planner = RealFftPlanner::<f64>::new();
        let fwd = planner.plan_fft_forward(n);
        let inv = planner.plan_fft_inverse(n);
        let mut scratch = vec![Complex64::new(0.0, 0.0); fwd.get_scratch_len().max(inv.get_scratch_len())];
        let err_ch: Vec<Vec<f64>> =
            (0..n_out).map(|i| error.iter().skip(i).step_by(n_out).copied().collect()).collect();
        let mut time = vec![0.0; n];
        let mut spec = vec![vec![Complex64::new(0.0, 0.0); n / 2 + 1]; n_out];
        let mut freq = vec![Complex64::new(0.0, 0.0); n / 2 + 1];
        let mut step_ch = vec![vec![0.0; n]; n_in];
        let mut floor = || {
            for (x, s) in err_ch.iter().zip(spec.iter_mut()) {
                time.copy_from_slice(x);
                fwd.process_with_scratch(&mut time, s, &mut scratch).unwrap();
            }
            for (j, y) in step_ch.iter_mut().enumerate() {
                // The inverse consumes its input: a copy, as any caller needs.
                freq.copy_from_slice(&spec[j]);
                freq[0].im = 0.0;
                freq[n / 2].im = 0.0;
                inv.process_with_scratch(&mut freq, y, &mut scratch).unwrap();
            }
            black_box(step_ch[0][n - 1])
        };
        let label_floor = format!("FFTs alone ({n_out} forward + {n_in} inverse) n={n}");
        g.bench_function(&label_floor, |b| b.iter(&mut floor));

        let mut fixed_law = FixedFrfLaw::new(&result.frf, r, &mut FftPlanner::new());
        let mut fixed = stepper(&mut fixed_law, target, drive, response, &mut step);
        let label_fixed = format!("fixed-frf step n={n}");
        g.bench_function(&label_fixed, |b| b.iter(&mut fixed));

        // padded/auto on a periodic cycle: the circular correction behind the law's bookkeeping.
        let mut periodic_law =
            LawPlanner::new(LawKind::Padded, r).plan(&result.frf, CycleKind::Periodic, &mut FftPlanner::new());
        periodic_law.prepare(target);
        let mut periodic = stepper(&mut *periodic_law, target, drive, response, &mut step2);
        let label_periodic = format!("padded step, periodic cycle n={n}");
        g.bench_function(&label_periodic, |b| b.iter(&mut periodic));

        // RIGLOOP_KERNELS_MIN_OF=N: the three above once each in turn, N rounds, the minimum and
        // median of each (a shared machine disturbs single runs; the minimum is the least
        // disturbed, and alternating exposes all three to the same load).
        if let Some(rounds) = std::env::var("RIGLOOP_KERNELS_MIN_OF").ok().and_then(|v| v.parse::<usize>().ok()) {
            let mut times = [vec![], vec![], vec![]];
            for _ in 0..rounds {
                for (t, f) in times.iter_mut().zip([&mut floor as &mut dyn FnMut() -> f64, &mut fixed, &mut periodic]) {
                    let start = std::time::Instant::now();
                    black_box(f());
                    t.push(start.elapsed().as_secs_f64() * 1e6);
                }
            }
            let stat = |t: &mut Vec<f64>| {
                t.sort_by(f64::total_cmp);
                (t[0], t[t.len() / 2])
            };
            let [(f_min, f_med), (x_min, x_med), (p_min, p_med)] = times.each_mut().map(stat);
            eprintln!("min-of-{rounds} n={n}: {label_floor}: min {f_min:.1} us, median {f_med:.1} us");
            eprintln!(
                "min-of-{rounds} n={n}: {label_fixed}: min {x_min:.1} us ({:.2}x), median {x_med:.1} us ({:.2}x)",
                x_min / f_min,
                x_med / f_med
            );
            eprintln!(
                "min-of-{rounds} n={n}: {label_periodic}: min {p_min:.1} us ({:.2}x), median {p_med:.1} us ({:.2}x)",
                p_min / f_min,
                p_med / f_med
            );
        }

        // The two step closures hold `step` and `step2` until here.
        drop((fixed, periodic));

        // padded/auto on a transient cycle (thesis-4dof-nl's kind): the linear-convolution
        // least-squares solve by preconditioned conjugate gradients on the 2n-padded cycle.
        let mut lin = LinearConvolution::new(&result.frf, r, &mut FftPlanner::new());
        lin.solve(&error, &mut step);
        eprintln!("n={n}: linear-convolution solve takes {} CG iterations", lin.last_iterations);
        g.sample_size(10);
        g.bench_function(format!("padded solve, transient cycle n={n}"), |b| {
            b.iter(|| {
                lin.solve(black_box(&error), &mut step);
                black_box(step[0])
            })
        });
        g.sample_size(100);
    }
    g.finish();
}

criterion_group!(benches, rk4, correction);
criterion_main!(benches);
