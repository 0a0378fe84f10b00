//! The drive iteration: one-step convergence of linear periodic cases at gain 1, the thesis
//! cases' iteration counts, determinism, drive limits and divergence.

mod common;

use common::run;
use rigloop_estimator::Status;
use rigloop_scenario::builtin::load_builtin;
use rigloop_scenario::scenario::{Override, Scenario};

fn set(key: &str, value: &str) -> Override {
    Override::parse_set(&format!("{key}={value}")).unwrap()
}

fn builtin(name: &str, overrides: &[Override]) -> Scenario {
    load_builtin(name, overrides).unwrap()
}

#[test]
fn linear_periodic_case_converges_in_one_iteration_at_gain_one() {
    // Quarter car, periodic cycles with enough settling that the periodic FRF is exact.
    let s = builtin(
        "thesis-2dof-lin",
        &[
            set("cycle", "\"periodic\""),
            set("settle_cycles", "4"),
            set("identification.signal", "\"schroeder\""),
            set("iteration.gain", "1.0"),
            set("iteration.tolerance_pct", "0.01"),
        ],
    );
    let r = run(&s);
    assert_eq!(r.status, Status::Converged);
    assert_eq!(r.iterations, 1);
    assert!(r.united_error_pct < 1e-3, "error after one iteration {}", r.united_error_pct);
    // The drive is the true force on every excited line: the force error is tiny too.
    assert!(r.force_error_pct.unwrap()[0] < 1e-2);
}

#[test]
fn linear_sdof_thesis_cases_converge_in_one_iteration() {
    for name in ["thesis-1dof-lin-random", "thesis-1dof-lin-chirp", "thesis-1dof-lin-cosine"] {
        let r = run(&builtin(name, &[]));
        assert_eq!(r.status, Status::Converged, "{name}");
        assert_eq!(r.iterations, 1, "{name}");
    }
}

#[test]
fn half_car_thesis_cases_need_no_more_iterations_than_the_thesis() {
    for (name, thesis) in [("thesis-4dof-lin", 13), ("thesis-4dof-nl", 29)] {
        let r = run(&builtin(name, &[]));
        assert_eq!(r.status, Status::Converged, "{name}");
        assert!(r.iterations <= thesis, "{name}: {} iterations", r.iterations);
        assert!(r.error_pct.iter().all(|e| *e <= 1.5), "{name}: {:?}", r.error_pct);
    }
}

#[test]
fn quarter_car_thesis_cases_need_at_most_one_more_iteration() {
    for (name, thesis) in [("thesis-2dof-lin", 7), ("thesis-2dof-nl", 8)] {
        let r = run(&builtin(name, &[]));
        assert_eq!(r.status, Status::Converged, "{name}");
        assert!(r.iterations <= thesis + 1, "{name}: {} iterations", r.iterations);
        assert!(r.united_error_pct <= 1.0);
    }
}

#[test]
fn noisy_target_floors_near_the_noise_level() {
    let r = run(&builtin("thesis-2dof-nl-snr12", &[]));
    assert_eq!(r.status, Status::MaxIterations);
    // 12 dB: noise RMS is 25 % of the signal; one input cannot replay two channels' noise.
    assert!(r.united_error_pct > 8.0 && r.united_error_pct < 20.0, "{}", r.united_error_pct);
    assert!(r.clean_error_pct.is_some() && r.force_error_pct.is_some());
}

#[test]
fn same_scenario_gives_bit_identical_drives_and_seed_changes_them() {
    let s = builtin("thesis-2dof-nl-snr30", &[set("iteration.max_iterations", "5")]);
    let a = run(&s);
    let b = run(&s);
    assert!(a.final_drive.iter().zip(&b.final_drive).all(|(x, y)| x.to_bits() == y.to_bits()));
    let c = run(&builtin("thesis-2dof-nl-snr30", &[set("iteration.max_iterations", "5"), set("seed", "2")]));
    assert!(a.final_drive != c.final_drive);
}

#[test]
fn final_drive_is_the_best_played_one() {
    let r = run(&builtin("thesis-2dof-nl-snr12", &[]));
    let best = r.history.iter().min_by(|a, b| a.united_error_pct.partial_cmp(&b.united_error_pct).unwrap()).unwrap();
    assert_eq!(r.best_iteration, best.iteration);
    assert!((r.united_error_pct - best.united_error_pct).abs() < 1e-12);
}

#[test]
fn drive_limit_is_never_exceeded_and_aborts_when_halving_cannot_help() {
    // A generous limit: every played drive respects it.
    let s = builtin("thesis-2dof-lin", &[set("iteration.drive_limit", "[14000.0]")]);
    let r = run(&s);
    assert!(r.final_drive.iter().all(|x| x.abs() <= 14000.0));
    // A limit under the true force's peak cannot be met: the campaign aborts.
    let s = builtin("thesis-2dof-lin", &[set("iteration.drive_limit", "[100.0]")]);
    let r = run(&s);
    assert_eq!(r.status, Status::Aborted);
    assert!(r.final_drive.iter().all(|x| x.abs() <= 100.0));
}

#[test]
fn strongly_nonlinear_sdof_diverges_and_is_reported() {
    let r = run(&builtin("thesis-1dof-nl-cosine", &[]));
    assert_eq!(r.status, Status::Diverged);
    assert!(r.iterations >= 1);
    assert!(r.best_iteration >= 1 && r.best_iteration <= r.iterations);
}

#[test]
fn mimo_identification_converges_like_simo_on_the_half_car() {
    let s = builtin(
        "thesis-4dof-lin",
        &[
            set("identification.mode", "\"mimo\""),
            set("identification.signal", "\"multisine\""),
            set("identification.realisations", "2"),
        ],
    );
    let r = run(&s);
    assert_eq!(r.status, Status::Converged);
    assert!(r.iterations <= 13);
}

#[test]
fn full_car_nl_converges_with_mimo_identification() {
    let r = run(&builtin("full-car-nl", &[]));
    assert_eq!(r.status, Status::Converged);
    assert_eq!(r.error_pct.len(), 8);
    assert!(r.error_pct.iter().all(|e| *e <= 1.5));
}
