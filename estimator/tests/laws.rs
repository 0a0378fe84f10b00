//! rigloop's own laws (`padded`, `auto`): one-step convergence where that is their property,
//! the end-of-cycle drive on the half car, the stop at the noise floor, and the law state.

mod common;

use common::run;
use rigloop_estimator::spectrum::FftPlanner;
use rigloop_estimator::{CampaignResult, Status};
use rigloop_scenario::builtin::load_builtin;
use rigloop_scenario::scenario::{Override, Scenario};

fn set(key: &str, value: &str) -> Override {
    Override::parse_set(&format!("{key}={value}")).unwrap()
}

fn unset(key: &str) -> Override {
    Override::parse_unset(key).unwrap()
}

fn with_law(name: &str, law: &str, extra: &[Override]) -> Scenario {
    let mut o =
        vec![set("iteration.law", &format!("\"{law}\"")), unset("iteration.gain"), unset("iteration.first_gain")];
    o.extend_from_slice(extra);
    load_builtin(name, &o).unwrap()
}

fn rms(x: &[f64]) -> f64 {
    (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt()
}

#[test]
fn new_laws_converge_in_one_step_on_a_linear_periodic_case_at_gain_one() {
    for law in ["padded", "auto"] {
        let s = with_law(
            "thesis-2dof-lin",
            law,
            &[
                set("cycle", "\"periodic\""),
                set("settle_cycles", "4"),
                set("identification.signal", "\"schroeder\""),
                set("iteration.tolerance_pct", "0.01"),
            ],
        );
        let r = run(&s);
        assert_eq!(r.status, Status::Converged, "{law}");
        assert_eq!(r.iterations, 1, "{law}");
        assert!(r.united_error_pct < 1e-3, "{law}: {}", r.united_error_pct);
    }
}

#[test]
fn linear_convolution_step_converges_in_one_step_on_a_linear_transient_case() {
    // The circular law cannot do this (the thesis needs 7 cycles at gain 0.5 and its loop
    // still leaves an end-of-cycle error); the linear-convolution step solves the transient
    // cycle's least-squares problem itself.
    // (The one drive sample the step holds, the cycle's last, leaves ~0.1 % of response error.)
    for name in ["thesis-2dof-lin", "thesis-4dof-lin"] {
        let s = with_law(name, "padded", &[set("iteration.tolerance_pct", "0.5")]);
        let r = run(&s);
        assert_eq!(r.status, Status::Converged, "{name}");
        assert_eq!(r.iterations, 1, "{name}: {:?}", r.history.iter().map(|h| h.united_error_pct).collect::<Vec<_>>());
    }
    // On the quarter car's short cycle the circular step at gain 1 is far off after one cycle.
    let fixed =
        run(&load_builtin("thesis-2dof-lin", &[set("iteration.gain", "1.0"), set("iteration.max_iterations", "1")])
            .unwrap());
    assert!(fixed.united_error_pct > 1.0, "fixed-frf {}", fixed.united_error_pct);
}

fn end_artefact(r: &CampaignResult) -> (f64, f64) {
    let peak = r.drive_peak_ratio.as_ref().unwrap().iter().copied().fold(0.0, f64::max);
    let force = r.force_error_pct.as_ref().unwrap().iter().copied().fold(0.0, f64::max);
    (peak, force)
}

#[test]
fn half_car_drive_has_no_end_of_cycle_spike() {
    let fixed = run(&load_builtin("thesis-4dof-nl", &[]).unwrap());
    let (fixed_peak, fixed_force) = end_artefact(&fixed);
    // The baseline piles drive up at the cycle's end.
    assert!(fixed_peak > 1.5 && fixed_force > 5.0, "fixed-frf: peak {fixed_peak}, force {fixed_force}");
    let r = run(&with_law("thesis-4dof-nl", "auto", &[]));
    assert_eq!(r.status, Status::Converged);
    let (peak, force) = end_artefact(&r);
    assert!(peak <= 1.2, "drive peak {peak} x the true force's");
    assert!(force < 2.0, "force error {force} %");
}

#[test]
fn noisy_target_stops_at_the_noise_floor() {
    let r = run(&with_law("thesis-2dof-nl-snr12", "auto", &[]));
    assert_eq!(r.status, Status::Converged);
    assert!(r.iterations <= 5, "{} cycles", r.iterations);
    let floor = r.noise_floor_pct.clone().expect("a noise floor");
    // 12 dB: noise RMS is about 25 % of each channel's; the floor is of that order.
    assert!(floor.iter().all(|f| *f > 5.0 && *f < 40.0), "{floor:?}");
    // The drive is not driven with replayed noise: its RMS stays near the noise-free case's.
    let clean = run(&with_law("thesis-2dof-nl-snr12", "auto", &[unset("target.noise")]));
    assert!(clean.noise_floor_pct.is_none(), "noise-free target reports a floor");
    let ratio = rms(&r.final_drive) / rms(&clean.final_drive);
    assert!(ratio < 1.5, "drive RMS {ratio} x the noise-free case's");
    // Nor where the rig barely responds: above 20 Hz the clean response is under the noise on
    // both channels (its power 0.02-0.45 of the noise's), so the drive leaves those lines alone.
    // Correcting the strongest noise lines there (one in e^4 passes a per-line test) put 63 % of
    // the drive's energy above 20 Hz and took the drive further from the true force than no
    // drive at all (109 % force error).
    let dt = with_law("thesis-2dof-nl-snr12", "auto", &[]).dt();
    let above = energy_above(&r.final_drive, dt, 20.0) / energy_above(&r.final_drive, dt, 0.0);
    assert!(above < 0.05, "{:.1} % of the drive's energy above 20 Hz", 100.0 * above);
    let force = r.force_error_pct.as_ref().unwrap()[0];
    assert!(force < 100.0, "the drive is {force} % off the true force");
}

/// The energy of `x` (one channel, sample interval `dt`) on the DFT lines from `hz` up.
fn energy_above(x: &[f64], dt: f64, hz: f64) -> f64 {
    let n = x.len();
    (0..=n / 2)
        .filter(|k| *k as f64 / (n as f64 * dt) >= hz)
        .map(|k| {
            let (mut re, mut im) = (0.0, 0.0);
            for (i, v) in x.iter().enumerate() {
                let a = -2.0 * std::f64::consts::PI * (k * i % n) as f64 / n as f64;
                re += v * a.cos();
                im += v * a.sin();
            }
            re * re + im * im
        })
        .sum()
}

#[test]
fn auto_law_state_round_trips_to_the_same_steps() {
    use rigloop_estimator::{LawPlanner, PlayedCycle};
    let s = with_law("thesis-4dof-nl", "auto", &[]);
    // Identify through a campaign, then drive two laws from the same FRF by hand.
    let (setup, _rig, frf) = identified(&s);
    let planner = LawPlanner::from_spec(&s.iteration);
    let mut a = planner.plan(&frf, s.cycle, &mut FftPlanner::new());
    let n = setup.n * setup.n_in;
    let target = &setup.target.values;
    let zero = vec![0.0; n];
    let mut step = vec![0.0; n];
    a.step(&PlayedCycle { target, drive: &zero, response: None }, &mut step);
    // A made-up response (half the target) for the drive just stepped to.
    let half: Vec<f64> = target.iter().map(|t| 0.5 * t).collect();
    a.step(&PlayedCycle { target, drive: &step, response: Some(&half) }, &mut vec![0.0; n]);
    let saved = a.save_state();
    assert!(!saved.is_empty());
    let mut b = planner.plan(&frf, s.cycle, &mut FftPlanner::new());
    b.restore_state(&saved).expect("the saved state restores");
    let worse: Vec<f64> = target.iter().map(|t| -t).collect();
    let (mut sa, mut sb) = (vec![0.0; n], vec![0.0; n]);
    a.step(&PlayedCycle { target, drive: &step, response: Some(&worse) }, &mut sa);
    b.step(&PlayedCycle { target, drive: &step, response: Some(&worse) }, &mut sb);
    assert_eq!(sa, sb, "restored law steps differently");
    assert_eq!(a.save_state(), b.save_state());
}

/// Identifies `s` through a campaign and returns the FRF with its setup and rig.
fn identified(
    s: &Scenario,
) -> (rigloop_estimator::CampaignSetup, rigloop_plant::SimulatedRig, rigloop_estimator::frf::FrfMatrix) {
    use rigloop_estimator::{Campaign, Event, LawPlanner};
    use rigloop_rig::Rig;
    let (setup, mut rig) = common::prepare(s).unwrap();
    let mut campaign = Campaign::new(&setup, LawPlanner::from_spec(&s.iteration));
    let frf = loop {
        let play = campaign.next_play().unwrap();
        let outcome = rig.play(&play.request, play.drive, play.response);
        if let Some(Event::Identified) = campaign.complete(outcome).unwrap() {
            break campaign.frf().unwrap().clone();
        }
    };
    (setup, rig, frf)
}

/// Plays `cycles` drive cycles of `law` (at gain 1) by hand; the united error of each, percent.
fn play_law(
    law: &mut dyn rigloop_estimator::CorrectionLaw,
    setup: &rigloop_estimator::CampaignSetup,
    rig: &mut rigloop_plant::SimulatedRig,
    cycles: u32,
) -> Vec<f64> {
    use rigloop_estimator::PlayedCycle;
    use rigloop_rig::{Phase, PlayRequest, Rig};
    let target = &setup.target.values;
    let mut drive = vec![0.0; setup.n * setup.n_in];
    let mut response = vec![0.0; setup.n * setup.n_out];
    let mut step = vec![0.0; drive.len()];
    law.step(&PlayedCycle { target, drive: &drive, response: None }, &mut step);
    let t2: f64 = target.iter().map(|t| t * t).sum();
    let mut errors = Vec::new();
    for k in 1..=cycles {
        drive.iter_mut().zip(&step).for_each(|(d, s)| *d += s);
        let request = PlayRequest { phase: Phase::Iteration, cycle: k, lead_in: 0, measured: 1 };
        rig.play(&request, &drive, &mut response).unwrap();
        let e2: f64 = target.iter().zip(&response).map(|(t, y)| (t - y) * (t - y)).sum();
        errors.push(100.0 * (e2 / t2).sqrt());
        law.step(&PlayedCycle { target, drive: &drive, response: Some(&response) }, &mut step);
    }
    errors
}

#[test]
fn multisecant_step_recovers_from_an_undershooting_frf() {
    // The laws get the identified FRF tripled, so every FRF step is a third of what the
    // (linear) rig needs: a constant undershoot, like a hardening rig's at its operating level,
    // and beyond what a step scale bounded to 2 (the earlier secant scale) could make up.
    // Without the multisecant (`padded`) the error only falls to 2/3 per cycle; `auto` learns
    // the real step from the first played pair and all but closes the gap in the cycle after.
    let s = with_law("thesis-2dof-lin", "auto", &[]);
    let (setup, mut rig, mut frf) = identified(&s);
    frf.h.iter_mut().for_each(|h| *h *= 3.0);
    let plan = |kind| {
        rigloop_estimator::LawPlanner::new(kind, s.iteration.regularisation).plan(&frf, s.cycle, &mut FftPlanner::new())
    };
    let padded = play_law(&mut *plan(rigloop_scenario::scenario::LawKind::Padded), &setup, &mut rig, 4);
    let auto = play_law(&mut *plan(rigloop_scenario::scenario::LawKind::Auto), &setup, &mut rig, 4);
    // Both play the same first two cycles (no pair is known before the second).
    for k in 0..2 {
        assert!((padded[k] - auto[k]).abs() < 1e-9 * padded[k], "cycle {}: {padded:?} {auto:?}", k + 1);
    }
    eprintln!("padded {padded:?}\nauto   {auto:?}");
    // The undershoot: padded keeps 2/3 of its error per cycle.
    for k in 1..4 {
        let rate = padded[k] / padded[k - 1];
        assert!((0.6..0.72).contains(&rate), "padded {padded:?}");
    }
    assert!(auto[2] < 0.05 * padded[2], "auto {auto:?} against padded {padded:?}");
    assert!(auto[3] <= auto[2] * 1.05 && auto[3] < 1.0, "auto {auto:?}");
}

#[test]
fn multisecant_state_round_trips_mid_iteration() {
    // A law restored between two improving cycles (a pair remembered, the next one pending)
    // steps exactly like the one that never stopped.
    use rigloop_estimator::{LawPlanner, PlayedCycle};
    let s = with_law("thesis-2dof-lin", "auto", &[]);
    let (setup, _, frf) = identified(&s);
    let planner = LawPlanner::from_spec(&s.iteration);
    let mut a = planner.plan(&frf, s.cycle, &mut FftPlanner::new());
    let target = &setup.target.values;
    let n = setup.n * setup.n_in;
    let mut drive = vec![0.0; n];
    let mut step = vec![0.0; n];
    a.step(&PlayedCycle { target, drive: &drive, response: None }, &mut step);
    // Made-up responses closing in on the target: every cycle improves.
    let toward = |f: f64| target.iter().map(|t| f * t).collect::<Vec<f64>>();
    for f in [0.5, 0.8] {
        drive.iter_mut().zip(&step).for_each(|(d, s)| *d += s);
        a.step(&PlayedCycle { target, drive: &drive, response: Some(&toward(f)) }, &mut step);
    }
    let saved = a.save_state();
    let mut b = planner.plan(&frf, s.cycle, &mut FftPlanner::new());
    b.restore_state(&saved).expect("the saved state restores");
    drive.iter_mut().zip(&step).for_each(|(d, s)| *d += s);
    let y = toward(0.9);
    let (mut sa, mut sb) = (vec![0.0; n], vec![0.0; n]);
    a.step(&PlayedCycle { target, drive: &drive, response: Some(&y) }, &mut sa);
    b.step(&PlayedCycle { target, drive: &drive, response: Some(&y) }, &mut sb);
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&sa), bits(&sb), "restored law steps differently");
    assert_eq!(a.save_state(), b.save_state());
    // Truncated state is refused, never a panic.
    assert!(planner.plan(&frf, s.cycle, &mut FftPlanner::new()).restore_state(&saved[..saved.len() - 8]).is_err());
}

#[test]
fn a_rejected_law_state_leaves_the_law_as_it_was() {
    // A state that fails late (its last remembered pair cut short) is refused, and the law it
    // was handed to keeps its own state: nothing of the rejected bytes is taken over.
    use rigloop_estimator::PlayedCycle;
    let s = with_law("thesis-2dof-lin", "auto", &[]);
    let (setup, _, frf) = identified(&s);
    let planner = rigloop_estimator::LawPlanner::from_spec(&s.iteration);
    let target = &setup.target.values;
    let n = setup.n * setup.n_in;
    let toward = |f: f64| target.iter().map(|t| f * t).collect::<Vec<f64>>();
    // Two laws with different histories: `a` has seen two improving cycles, `b` one other.
    let played = |responses: &[f64]| {
        let mut law = planner.plan(&frf, s.cycle, &mut FftPlanner::new());
        let (mut drive, mut step) = (vec![0.0; n], vec![0.0; n]);
        law.step(&PlayedCycle { target, drive: &drive, response: None }, &mut step);
        for f in responses {
            drive.iter_mut().zip(&step).for_each(|(d, s)| *d += s);
            law.step(&PlayedCycle { target, drive: &drive, response: Some(&toward(*f)) }, &mut step);
        }
        law
    };
    let a = played(&[0.5, 0.8]);
    let mut b = played(&[0.3]);
    let before = b.save_state();
    let saved = a.save_state();
    assert_ne!(before, saved, "the two laws must differ for the test to mean anything");
    assert!(b.restore_state(&saved[..saved.len() - 8]).is_err());
    assert_eq!(b.save_state(), before, "a refused state changed the law");
}

#[test]
fn the_result_names_the_law_that_ran_beside_the_one_asked_for() {
    use rigloop_scenario::scenario::LawKind;
    // `auto` with a declared structure on a one-input, one-output rig runs the restoring-force
    // fit; without one it runs itself.
    let structured = with_law("thesis-1dof-nl-cosine", "auto", &[set("iteration.structure", "\"sdof-cubic\"")]);
    let r = run(&structured);
    assert_eq!((r.law, r.law_ran), (LawKind::Auto, Some(LawKind::RestoringForce)));
    let plain = with_law("thesis-2dof-lin", "auto", &[]);
    let r = run(&plain);
    assert_eq!((r.law, r.law_ran), (LawKind::Auto, Some(LawKind::Auto)));
}

/// Per channel, RMS of `a - b` over RMS of `b`, percent (outputs interleaved).
fn channel_error_pct(a: &[f64], b: &[f64], n_out: usize) -> Vec<f64> {
    (0..n_out)
        .map(|c| {
            let (mut e2, mut t2) = (0.0, 0.0);
            for (x, y) in a.iter().skip(c).step_by(n_out).zip(b.iter().skip(c).step_by(n_out)) {
                e2 += (x - y) * (x - y);
                t2 += y * y;
            }
            100.0 * (e2 / t2).sqrt()
        })
        .collect()
}

#[test]
fn noisy_transient_target_is_denoised_without_dropping_its_start_from_rest() {
    // A linear quarter car played from rest, its target with 30 dB of white noise: all of the
    // clean target is producible, so the target `auto` aims at must be closer to the clean
    // target than the noisy one is, on every channel. Projected line by line (a periodic
    // picture), the start from rest counts as out of range and the body channel's aimed target
    // was 1.6 % off the clean one at 0-2 Hz alone; fitted by linear convolution it keeps it.
    let s = with_law("thesis-2dof-lin", "auto", &[set("target.noise", "{ snr_db = 30.0, on = \"target\" }")]);
    let (setup, _rig, truths) = common::prepare_with_truths(&s).unwrap();
    let (_, _, frf) = identified(&s);
    let mut law = rigloop_estimator::LawPlanner::from_spec(&s.iteration).plan(&frf, s.cycle, &mut FftPlanner::new());
    law.prepare(&setup.target.values);
    let clean = truths.clean.unwrap();
    let aimed = law.aimed_target().expect("a noise-aware law states its aimed target");
    let noisy = channel_error_pct(&setup.target.values, &clean, setup.n_out);
    let denoised = channel_error_pct(aimed, &clean, setup.n_out);
    for (c, (d, n)) in denoised.iter().zip(&noisy).enumerate() {
        assert!(d < n, "channel {c}: aimed target {d:.3} % off the clean one, the noisy target {n:.3} %");
    }
    // The body channel's response sits far above the noise below 5 Hz: most of its noise goes.
    assert!(denoised[0] < 0.5 * noisy[0], "body: aimed {:.3} %, noisy {:.3} %", denoised[0], noisy[0]);
    // Without noise there is no aimed target but the target itself.
    let quiet = with_law("thesis-2dof-lin", "auto", &[]);
    let (qsetup, _, _) = common::prepare_with_truths(&quiet).unwrap();
    let mut qlaw =
        rigloop_estimator::LawPlanner::from_spec(&quiet.iteration).plan(&frf, quiet.cycle, &mut FftPlanner::new());
    qlaw.prepare(&qsetup.target.values);
    assert!(qlaw.aimed_target().is_none());
}

#[test]
fn noisy_target_keeps_correcting_while_its_response_is_off_the_aimed_target() {
    // At 30 dB the error reaches the floor's tolerance after one cycle, but the body channel's
    // response is still 1.6 % off the clean target (0-2 Hz, where the noise is small); the next
    // cycle takes it to under 0.8 %, below the thesis law's best cycle (0.88 %) in 2 cycles
    // instead of 50.
    let r = run(&with_law("thesis-2dof-nl-snr30", "auto", &[]));
    assert_eq!(r.status, Status::Converged);
    assert!((2..=5).contains(&r.iterations), "{} cycles", r.iterations);
    let clean = r.clean_error_pct.clone().unwrap();
    assert!(clean[0] < 0.85, "body channel {:.3} % off the clean target", clean[0]);
    // The wheel channel's clean response at 20-50 Hz stands 1-4 times above the noise line by
    // line: the 21-line test passes it where a 5-line one left it undriven (3.38 %).
    assert!(clean[1] < 3.1, "wheel channel {:.3} % off the clean target", clean[1]);
}
