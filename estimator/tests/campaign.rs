//! The drive iteration: one-step convergence of linear periodic cases at gain 1, the thesis
//! cases' iteration counts, determinism, drive limits and divergence.

mod common;

use common::{run, run_recorded};
use rigloop_estimator::Status;
use rigloop_rig::{Phase, PlayRequest, Rig, RigError};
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
fn half_car_thesis_cases_converge_in_the_products_iteration_counts() {
    // The thesis needed 13 and 29; the product's (deterministic) counts are far lower, and a
    // bound at the thesis' figures would let a large regression pass unnoticed.
    for (name, ours) in [("thesis-4dof-lin", 5), ("thesis-4dof-nl", 6)] {
        let r = run(&builtin(name, &[]));
        assert_eq!(r.status, Status::Converged, "{name}");
        assert_eq!(r.iterations, ours, "{name}: {} iterations", r.iterations);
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
fn final_drive_is_the_best_played_one_not_the_last() {
    // A diverging campaign's last cycle is its worst: the best is an earlier one.
    let r = run(&builtin("thesis-1dof-nl-cosine", &[]));
    assert_eq!(r.status, Status::Diverged);
    assert!(r.best_iteration >= 1 && r.best_iteration < r.iterations, "best {} of {}", r.best_iteration, r.iterations);
    let finite = r.history.iter().filter(|h| h.united_error_pct.is_finite());
    let best = finite.min_by(|a, b| a.united_error_pct.partial_cmp(&b.united_error_pct).unwrap()).unwrap();
    assert_eq!(r.best_iteration, best.iteration);
    let last = r.history.last().unwrap();
    assert!(
        last.united_error_pct.is_nan() || last.united_error_pct > best.united_error_pct,
        "the last cycle must be worse than the best"
    );
    // The reported errors are those of the best cycle's drive, recomputed from its response.
    assert_eq!(r.united_error_pct.to_bits(), best.united_error_pct.to_bits());
    assert_eq!(r.error_pct, best.error_pct);
}

/// The true road force's peak of a simulated scenario.
fn force_peak(s: &Scenario) -> f64 {
    let (_, _, truths) = common::prepare_with_truths(s).unwrap();
    truths.force.unwrap().iter().fold(0.0, |m, x| m.max(x.abs()))
}

#[test]
fn drive_limit_below_the_force_peak_binds_halves_the_step_and_is_never_exceeded() {
    let base = builtin("thesis-2dof-lin", &[]);
    let peak = force_peak(&base);
    let gain = base.iteration.gain;
    // Without a limit the drive goes past each of these limits: the limit is what holds it back.
    let (_, free) = run_recorded(&base);
    let mut halved = 0;
    assert!(free.peak[0] <= peak, "the unlimited drive {} stays under the force peak {peak}", free.peak[0]);
    for fraction in [0.999, 0.995, 0.99, 0.98, 0.97] {
        // Under the unlimited drive's peak, so under the force's peak too.
        let limit = fraction * free.peak[0];
        assert!(free.peak[0] > limit, "unlimited peak {} never reaches the limit {limit}", free.peak[0]);
        let s = builtin("thesis-2dof-lin", &[set("iteration.drive_limit", &format!("[{limit}]"))]);
        let (r, rig) = run_recorded(&s);
        // Whatever the outcome, no sample any play sent to the rig exceeds the limit.
        assert!(rig.peak[0] <= limit, "{fraction}: a played sample reached {} over {limit}", rig.peak[0]);
        assert!(rig.phases.first() == Some(&Phase::Identification) && rig.ident_peak[0] > 0.0);
        assert!(r.final_drive.iter().all(|x| x.abs() <= limit));
        let gains: Vec<f64> = r.history.iter().map(|h| h.gain_used).collect();
        assert!(gains.iter().all(|g| [gain, gain / 2.0, gain / 4.0, gain / 8.0].contains(g)), "{gains:?}");
        // A halved step that was played (and so was within the limit).
        if gains.iter().any(|g| *g < gain) {
            halved += 1;
        }
    }
    assert!(halved > 0, "no limit under the force peak ever halved the step");
}

#[test]
fn drive_limit_that_halving_cannot_meet_aborts_naming_input_sample_peak_and_limit() {
    let base = builtin("thesis-2dof-lin", &[]);
    let limit = 0.5 * force_peak(&base);
    let s = builtin("thesis-2dof-lin", &[set("iteration.drive_limit", &format!("[{limit}]"))]);
    let (r, rig) = run_recorded(&s);
    assert_eq!(r.status, Status::Aborted);
    assert!(rig.peak[0] <= limit, "played {} over the limit {limit}", rig.peak[0]);
    let a = r.abort.expect("an aborted campaign says why");
    assert_eq!((a.input, a.limit), (0, limit));
    assert!(a.peak.abs() > limit && a.sample < s.samples(), "{a:?}");
    // The record is of the smallest step tried: an eighth of the gain in force.
    let it = &s.iteration;
    let gain = if r.iterations == 0 { it.first_gain.unwrap_or(it.gain) } else { it.gain };
    assert_eq!(a.gain, gain / 8.0, "{a:?}");
    // The final drive is one that was played, so within the limit too.
    assert!(r.final_drive.iter().all(|x| x.abs() <= limit));
    // A campaign that is not aborted has no abort record.
    assert!(common::run(&base).abort.is_none());
}

#[test]
fn identification_over_the_limit_is_refused_before_anything_plays() {
    // The default identification amplitude is 1000 N: a 500 N limit cannot be met by it.
    let s = builtin("thesis-2dof-lin", &[set("iteration.drive_limit", "[500.0]")]);
    let e = match common::prepare(&s) {
        Ok(_) => panic!("refused at set-up, before any play"),
        Err(e) => e,
    };
    assert!(e.contains("iteration.drive_limit") && e.contains("input 'f'"), "{e}");
    assert!(e.contains("identification.amplitude = 1000") && e.contains("limit 500"), "{e}");
    // Lower the amplitude and the same limit is accepted; no identification sample exceeds it.
    let s = builtin(
        "thesis-2dof-lin",
        &[set("iteration.drive_limit", "[500.0]"), set("identification.amplitude", "400.0")],
    );
    let (_, rig) = run_recorded(&s);
    assert!(rig.ident_peak[0] > 0.0 && rig.ident_peak[0] <= 500.0, "{}", rig.ident_peak[0]);
    assert!(rig.peak[0] <= 500.0);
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
    let simo = run(&builtin("thesis-4dof-lin", &[]));
    assert_eq!(simo.status, Status::Converged);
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
    // Like SIMO: within one iteration of it, to a final error of the same size.
    assert!(r.iterations.abs_diff(simo.iterations) <= 1, "mimo {} simo {}", r.iterations, simo.iterations);
    let ratio = r.united_error_pct / simo.united_error_pct;
    assert!((0.5..2.0).contains(&ratio), "mimo {} % simo {} %", r.united_error_pct, simo.united_error_pct);
}

#[test]
fn full_car_nl_converges_with_mimo_identification() {
    let r = run(&builtin("full-car-nl", &[]));
    assert_eq!(r.status, Status::Converged);
    assert_eq!(r.error_pct.len(), 8);
    assert!(r.error_pct.iter().all(|e| *e <= 1.5));
}

/// Identification on the simulated rig; drive cycles answered with `target * (1 - a_k)`, so
/// cycle k's error is exactly `100 a_k` percent on every channel (NaN: a non-finite response).
struct ScriptedRig {
    inner: rigloop_plant::SimulatedRig,
    target: Vec<f64>,
    /// Per cycle, per output: the error (a fraction) of that channel.
    script: Vec<Vec<f64>>,
    cycle: usize,
}

impl Rig for ScriptedRig {
    fn play(&mut self, request: &PlayRequest, drive: &[f64], response: &mut [f64]) -> Result<(), RigError> {
        if request.phase == Phase::Identification {
            return self.inner.play(request, drive, response);
        }
        let a = &self.script[self.cycle];
        self.cycle += 1;
        for (i, (y, t)) in response.iter_mut().zip(&self.target).enumerate() {
            *y = t * (1.0 - a[i % a.len()]);
        }
        Ok(())
    }
}

fn scripted(errors_pct: &[f64]) -> rigloop_estimator::CampaignResult {
    scripted_with(errors_pct, &[])
}

/// [`scripted`] with more overrides of `thesis-2dof-lin`.
fn scripted_with(errors_pct: &[f64], overrides: &[Override]) -> rigloop_estimator::CampaignResult {
    scripted_weighted(errors_pct, &[1.0, 1.0], overrides)
}

/// [`scripted_with`], output `c` of the quarter car (z, zu) getting `weights[c]` times the
/// scripted error.
fn scripted_weighted(errors_pct: &[f64], weights: &[f64], overrides: &[Override]) -> rigloop_estimator::CampaignResult {
    let script: Vec<Vec<f64>> = errors_pct.iter().map(|e| weights.iter().map(|w| e * w).collect()).collect();
    scripted_channels(&script, overrides)
}

/// [`scripted_with`], every cycle's error given per output (z, zu), percent.
fn scripted_channels(errors_pct: &[Vec<f64>], overrides: &[Override]) -> rigloop_estimator::CampaignResult {
    let mut o = vec![set("iteration.max_iterations", &errors_pct.len().to_string())];
    o.extend_from_slice(overrides);
    let s = builtin("thesis-2dof-lin", &o);
    let (setup, inner) = common::prepare(&s).unwrap();
    let target = setup.target.values.clone();
    let script = errors_pct.iter().map(|c| c.iter().map(|e| e / 100.0).collect()).collect();
    let mut rig = ScriptedRig { inner, target, script, cycle: 0 };
    rigloop_estimator::run_campaign(
        &setup,
        rigloop_estimator::LawPlanner::from_spec(&s.iteration),
        &mut rig,
        &mut rigloop_estimator::NoObserver,
    )
    .unwrap()
}

#[test]
fn each_stop_rule_fires_on_its_own_condition() {
    // Tolerance (1 %): met at the cycle that reaches it.
    let r = scripted(&[10.0, 5.0, 0.9, 0.5]);
    assert_eq!((r.status, r.iterations, r.best_iteration), (Status::Converged, 3, 3));
    // Over twice the best so far: diverged at once, the best kept.
    let r = scripted(&[10.0, 5.0, 10.5, 1.0]);
    assert_eq!((r.status, r.iterations, r.best_iteration), (Status::Diverged, 3, 2));
    assert!((r.united_error_pct - 5.0).abs() < 1e-9, "{}", r.united_error_pct);
    // Just under twice the best is not over it: the campaign goes on.
    let r = scripted(&[10.0, 5.0, 9.99, 4.0, 3.0]);
    assert_eq!((r.status, r.iterations), (Status::MaxIterations, 5));
    // Three growing cycles in a row (each over 5 %): diverged at the third.
    let r = scripted(&[10.0, 9.0, 9.5, 10.0, 10.6, 1.0]);
    assert_eq!((r.status, r.iterations, r.best_iteration), (Status::Diverged, 5, 2));
    // Growth that is interrupted restarts the count; growth under 5 % does not count.
    let r = scripted(&[10.0, 9.0, 9.5, 10.0, 9.9, 10.4, 10.9, 10.95, 11.4]);
    assert_eq!((r.status, r.iterations), (Status::MaxIterations, 9));
    // A non-finite response: diverged, its errors NaN, the best finite drive kept.
    let r = scripted(&[10.0, f64::NAN, 1.0]);
    assert_eq!((r.status, r.iterations, r.best_iteration), (Status::Diverged, 2, 1));
    assert!(r.history[1].united_error_pct.is_nan());
    // The budget: max_iterations cycles without meeting any other rule.
    let r = scripted(&[10.0, 9.0, 8.0]);
    assert_eq!((r.status, r.iterations, r.best_iteration), (Status::MaxIterations, 3, 3));
}

#[test]
fn the_stagnation_stop_fires_when_the_error_stays_within_its_margin() {
    use rigloop_estimator::Stagnation;
    // Cycles 3..5 within 1 % of each other (3.0 / 2.99 = 1.0033): stopped at 5, the cycle
    // budget's status, the best drive kept, and the stop says it was stagnation.
    let script = [10.0, 5.0, 3.0, 2.995, 2.99, 2.985, 2.0, 1.5, 0.5];
    let three = [set("iteration.stagnation_cycles", "3")];
    let r = scripted_with(&script, &three);
    assert_eq!((r.status, r.iterations, r.best_iteration), (Status::MaxIterations, 5, 5));
    assert_eq!(r.stagnated, Some(Stagnation { cycles: 3, margin_pct: 1.0 }));
    assert_eq!(r.stagnated.unwrap().reason(), "the error stagnated: within 1 % for 3 cycles");
    assert!((r.united_error_pct - 2.99).abs() < 1e-9, "{}", r.united_error_pct);
    // Off (the default): the same script goes on and converges at cycle 9.
    let r = scripted(&script);
    assert_eq!((r.status, r.iterations, r.stagnated), (Status::Converged, 9, None));
    // A tighter margin (0.1 %) is not met by 0.33 % steps: converged as without the stop.
    let tight = [set("iteration.stagnation_cycles", "3"), set("iteration.stagnation_margin_pct", "0.1")];
    let r = scripted_with(&script, &tight);
    assert_eq!((r.status, r.iterations, r.stagnated), (Status::Converged, 9, None));
    // More cycles than stayed within the margin: cycles 3..6 span 3.0 / 2.985 = 1.005, within
    // 1 %, so four cycles stop at 6.
    let r = scripted_with(&script, &[set("iteration.stagnation_cycles", "4")]);
    assert_eq!((r.status, r.iterations), (Status::MaxIterations, 6));
    // The cycle budget running out on a falling error is not stagnation.
    let r = scripted_with(&[10.0, 5.0, 3.0, 2.0], &three);
    assert_eq!((r.status, r.iterations, r.stagnated), (Status::MaxIterations, 4, None));
    // A blown-up cycle ends as diverged, never as stagnated.
    let two = [set("iteration.stagnation_cycles", "2"), set("iteration.stagnation_margin_pct", "0.0")];
    let r = scripted_with(&[10.0, 5.0, f64::NAN, 1.0], &two);
    assert_eq!((r.status, r.iterations, r.stagnated), (Status::Diverged, 3, None));
    // A margin of 0 stops on two equal errors.
    let r = scripted_with(&[10.0, 10.0, 5.0, 1.0], &two);
    assert_eq!((r.status, r.iterations), (Status::MaxIterations, 2));
    assert_eq!(r.stagnated, Some(Stagnation { cycles: 2, margin_pct: 0.0 }));
}

#[test]
fn a_linear_case_on_its_noise_floor_stops_on_stagnation_and_default_scenarios_do_not() {
    // Linear quarter car, 12 dB of noise on the target, the plain fixed-FRF law: the error falls
    // to the noise floor (about 11.7 %) and stays there for the rest of the budget.
    let noisy = [set("target.noise", "{snr_db = 12.0}"), set("iteration.law", "\"fixed-frf\"")];
    let plain = run(&builtin("thesis-2dof-lin", &noisy));
    assert_eq!(plain.status, Status::MaxIterations);
    assert_eq!(plain.iterations, builtin("thesis-2dof-lin", &[]).iteration.max_iterations);
    assert_eq!(plain.stagnated, None);
    let mut o = noisy.to_vec();
    o.push(set("iteration.stagnation_cycles", "5"));
    let r = run(&builtin("thesis-2dof-lin", &o));
    assert_eq!(r.status, Status::MaxIterations);
    assert_eq!(r.stagnated.map(|s| s.cycles), Some(5));
    assert!(r.iterations >= 5 && r.iterations < plain.iterations / 2, "{} of {}", r.iterations, plain.iterations);
    // The same cycles as without the stop, up to where it stopped.
    let errors = |h: &[rigloop_estimator::IterationRecord]| h.iter().map(|r| r.error_pct.clone()).collect::<Vec<_>>();
    assert_eq!(errors(&r.history), errors(&plain.history[..r.history.len()]));
    let last: Vec<f64> = r.history[r.history.len() - 5..].iter().map(|h| h.united_error_pct).collect();
    let (lo, hi) = last.iter().fold((f64::INFINITY, 0.0_f64), |(l, h), e| (l.min(*e), h.max(*e)));
    assert!(hi <= lo * 1.01 && lo > 5.0, "{last:?}");
    // A default scenario does not stop on stagnation: its result is as before.
    let d = run(&builtin("thesis-2dof-lin", &[]));
    assert_eq!((d.status, d.stagnated), (Status::Converged, None));
}

#[test]
fn channel_tolerances_converge_only_when_every_channel_meets_its_own() {
    // z gets the scripted error, zu half of it.
    let script = [10.0, 5.0, 2.5, 1.2, 0.8];
    let (w, tol) = ([1.0, 0.5], |t: &str| set("iteration.channel_tolerance_pct", t));
    // The scenario's tolerance (1 %) on every channel: met when z is, at cycle 5.
    let r = scripted_weighted(&script, &w, &[set("iteration.criterion", "\"per-channel\"")]);
    assert_eq!((r.status, r.iterations), (Status::Converged, 5));
    assert!((r.error_pct[1] - 0.4).abs() < 1e-9, "{:?}", r.error_pct);
    // z within 3 %, zu within 1 %: cycle 3 has zu at 1.25 %, cycle 4 both within.
    let r = scripted_weighted(&script, &w, &[tol("[3.0, 1.0]")]);
    assert_eq!((r.status, r.iterations), (Status::Converged, 4));
    // The other way round: z must reach 1 %, at cycle 5, though zu is within 3 % from cycle 2.
    let r = scripted_weighted(&script, &w, &[tol("[1.0, 3.0]")]);
    assert_eq!((r.status, r.iterations), (Status::Converged, 5));
    // Looser than tolerance_pct on both: converged earlier than the scenario's 1 %.
    let r = scripted_weighted(&script, &w, &[tol("[3.0, 3.0]")]);
    assert_eq!((r.status, r.iterations), (Status::Converged, 3));
    // One channel never meets its own: not converged, whatever the other does.
    let r = scripted_weighted(&script, &w, &[tol("[0.5, 3.0]")]);
    assert_eq!((r.status, r.iterations), (Status::MaxIterations, 5));
    // The converged drive is the cycle that met every tolerance, even when an earlier cycle had
    // the lower criterion (united) error: cycle 2 misses zu's tolerance.
    let script = [vec![10.0, 10.0], vec![0.1, 2.6], vec![2.4, 2.4]];
    let r = scripted_channels(&script, &[tol("[2.5, 2.5]")]);
    assert!(r.history[1].united_error_pct < r.history[2].united_error_pct, "{:?}", r.history);
    assert_eq!((r.status, r.iterations, r.best_iteration), (Status::Converged, 3, 3));
    assert!(r.error_pct.iter().all(|e| (e - 2.4).abs() < 1e-9), "{:?}", r.error_pct);
    // One entry per output: the setup refuses any other count, naming the key.
    let s = builtin("thesis-2dof-lin", &[tol("[1.0, 2.0, 3.0]")]);
    let Err(e) = common::prepare(&s) else { panic!("3 tolerances for 2 outputs were accepted") };
    assert!(e.contains("iteration.channel_tolerance_pct") && e.contains("3 entries for 2 outputs"), "{e}");
}
