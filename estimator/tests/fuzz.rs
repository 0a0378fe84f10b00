//! Odd but well-formed scenarios never panic: they are refused with an error or run to a status.
//! The test counts both outcomes, so it cannot pass by refusing everything.

mod common;

use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use rigloop_estimator::{run_campaign, LawPlanner, NoObserver};
use rigloop_scenario::builtin::load_builtin;
use rigloop_scenario::scenario::Override;
use std::cell::Cell;

fn set(k: &str, v: String) -> Override {
    Override::parse_set(&format!("{k}={v}")).unwrap()
}

const CASES: u32 = 96;

#[test]
fn odd_scenarios_are_refused_or_run() {
    let strategy = (
        prop_oneof![1 => Just(-1.0e4), 1 => Just(0.0), 8 => 1.0e3..1.0e5f64],
        prop_oneof![1 => Just(-1.0e9), 2 => Just(0.0), 6 => 0.0..1.0e8f64],
        prop_oneof![1 => Just(0.0), 1 => Just(-1.0), 8 => 50.0..1.0e3f64],
        prop_oneof![Just(16usize), Just(17), 16usize..600],
        prop_oneof![1 => Just(1.0e-12), 6 => 1.0..2.0e4f64, 2 => 2.0e4..1.0e6f64],
        prop_oneof![Just("schroeder"), Just("multisine"), Just("chirp"), Just("pulse"), Just("random")],
        prop_oneof![4 => Just(0.0), 4 => 0.0..45.0f64, 1 => 45.0..60.0f64],
        0.01..2.0f64,
    );
    let (accepted, refused, ran) = (Cell::new(0u32), Cell::new(0u32), Cell::new(0u32));
    // A fixed generator: the accepted share below is a property of these cases, not of luck.
    let rng = TestRng::deterministic_rng(RngAlgorithm::ChaCha);
    let mut runner = TestRunner::new_with_rng(Config { cases: CASES, ..Config::default() }, rng);
    runner
        .run(&strategy, |(ks, ks3, mass, samples, amplitude, signal, band_lo, gain)| {
            let overrides = vec![
                set("model.params", format!("{{ ks = {ks:?}, ks_3 = {ks3:?}, M = {mass:?} }}")),
                set("samples", samples.to_string()),
                set("block", "64".into()),
                set("target.force", format!("[{{ kind = \"random\", amplitude = {amplitude:?} }}]")),
                set("identification.signal", format!("\"{signal}\"")),
                set("identification.band", format!("[{band_lo:?}, 50.0]")),
                set("iteration.gain", format!("{gain:?}")),
                set("iteration.max_iterations", "3".into()),
            ];
            let prepared =
                load_builtin("thesis-2dof-nl", &overrides).map_err(|e| e.to_string()).and_then(|s| common::prepare(&s));
            let Ok((setup, mut rig)) = prepared else {
                refused.set(refused.get() + 1);
                return Ok(());
            };
            accepted.set(accepted.get() + 1);
            let r =
                run_campaign(&setup, LawPlanner::from_spec(&setup.spec.iteration), &mut rig, &mut NoObserver).unwrap();
            prop_assert!(r.iterations <= 3);
            prop_assert_eq!(r.final_drive.len(), setup.n * setup.n_in);
            if r.iterations >= 1 {
                ran.set(ran.get() + 1);
            }
            Ok(())
        })
        .unwrap();
    let (a, r, played) = (accepted.get(), refused.get(), ran.get());
    eprintln!("{a} of {CASES} generated scenarios accepted ({played} played at least one cycle), {r} refused");
    assert_eq!(a + r, CASES);
    assert!(a >= CASES / 3, "only {a} of {CASES} generated scenarios were accepted: the test would test little");
    assert!(played >= CASES / 4, "only {played} of {CASES} scenarios played a drive cycle");
    assert!(r >= 1, "no generated scenario was refused: the odd values never reach validation");
}
