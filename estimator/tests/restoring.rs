//! The `restoring-force` law: its fit recovers a simulated cubic SDOF's parameters, it
//! converges in one step on linear periodic cases, it converges on the cubic 1-DOF cosine case
//! where the FRF laws diverge, and its state round-trips.

mod common;

use common::run;
use rigloop_estimator::law::restoring::{central_differences, RestoringFit};
use rigloop_estimator::spectrum::FftPlanner;
use rigloop_estimator::{road_force, Status};
use rigloop_plant::{Model, Simulator};
use rigloop_scenario::builtin::load_builtin;
use rigloop_scenario::scenario::{Override, Scenario, Structure, StructureSpec};

fn set(key: &str, value: &str) -> Override {
    Override::parse_set(&format!("{key}={value}")).unwrap()
}

fn restoring(name: &str, structure: &str, extra: &[Override]) -> Scenario {
    let mut o = vec![set("iteration.law", "\"restoring-force\""), set("iteration.structure", structure)];
    o.extend_from_slice(extra);
    load_builtin(name, &o).unwrap()
}

/// One steady cycle of the scenario's rig under `force` (lead-in cycles first, as a periodic
/// play does).
fn steady_cycle(s: &Scenario, force: &[f64]) -> Vec<f64> {
    let model = Model::from_spec(&s.model).unwrap();
    let mut sim = Simulator::new(&model, s.dt());
    let mut y = vec![0.0; force.len()];
    for _ in 0..=s.settle_cycles {
        sim.run_block(force, &mut y).unwrap();
    }
    y
}

#[test]
fn fit_recovers_the_parameters_of_a_noise_free_cubic_sdof() {
    // The thesis' cubic 1-DOF: m = 100 kg, c = 20 N s/m, k = 15 kN/m, k_3 = 5 kN/m^3
    // (builtin DOF1_NL), under its own 45 kN random force (0-50 Hz, up to Nyquist).
    let truth = [100.0, 20.0, 15000.0, 5000.0];
    let s = load_builtin("thesis-1dof-nl-random", &[]).unwrap();
    let (n, dt) = (s.samples(), s.dt());
    let mut fit = RestoringFit::new(Structure::parse(&StructureSpec::Preset("sdof-cubic".into())).unwrap());
    let (mut v, mut a) = (vec![0.0; n], vec![0.0; n]);
    for amplitude in [45000.0, 15000.0] {
        let f: Vec<f64> = road_force(&s, 1, n, dt).unwrap().iter().map(|x| x * amplitude / 45000.0).collect();
        let y = steady_cycle(&s, &f);
        central_differences(&y, dt, &mut v, &mut a);
        fit.add(&f, &y, &v, &a);
    }
    let mut theta = [0.0; 4];
    fit.solve(&mut theta).expect("the fit is regular");
    for (name, (got, want)) in ["m", "c", "k", "k_3"].iter().zip(theta.iter().zip(truth)) {
        let rel = (got - want).abs() / want;
        assert!(rel < 0.03, "{name}: fitted {got}, truth {want} ({:.2} %)", 100.0 * rel);
    }
}

#[test]
fn converges_in_one_step_on_linear_periodic_cases_at_gain_one() {
    // The first drive inverts the linear model fitted to the identification play.
    for name in ["thesis-1dof-lin-cosine", "thesis-1dof-lin-chirp"] {
        let s = restoring(name, "\"sdof-linear\"", &[set("iteration.tolerance_pct", "1.0")]);
        let r = run(&s);
        assert_eq!(r.status, Status::Converged, "{name}");
        assert_eq!(r.iterations, 1, "{name}");
    }
}

#[test]
fn converges_on_the_cubic_sdof_cosine_case_where_frf_laws_diverge() {
    let s = restoring("thesis-1dof-nl-cosine", "\"sdof-cubic\"", &[]);
    let r = run(&s);
    assert_eq!(r.status, Status::Converged);
    assert!(r.iterations <= 3, "{} cycles", r.iterations);
    assert!(r.united_error_pct <= 10.0);
    let force = r.force_error_pct.unwrap()[0];
    assert!(force < 5.0, "drive error against the true force {force} %");
    // the same case under the thesis' fixed-FRF law does not converge
    let fixed = run(&load_builtin("thesis-1dof-nl-cosine", &[]).unwrap());
    assert_ne!(fixed.status, Status::Converged);
}

#[test]
fn law_state_round_trips_to_the_same_steps() {
    use rigloop_estimator::{Campaign, Event, LawPlanner, PlayedCycle};
    use rigloop_rig::Rig;
    let s = restoring("thesis-1dof-nl-cosine", "\"sdof-cubic\"", &[]);
    let (setup, mut rig, truths) = common::prepare_with_truths(&s).unwrap();
    let planner = LawPlanner::from_spec(&s.iteration);
    let mut campaign = Campaign::new(&setup, planner);
    let frf = loop {
        let play = campaign.next_play().unwrap();
        let outcome = rig.play(&play.request, play.drive, play.response);
        if let Some(Event::Identified) = campaign.complete(outcome).unwrap() {
            break campaign.frf().unwrap().clone();
        }
    };
    let mut a = planner.plan(&frf, s.cycle, &mut FftPlanner::new());
    a.prepare(&setup.target.values);
    let n = setup.n;
    let target = &setup.target.values;
    let drive: Vec<f64> = truths.force.as_ref().unwrap().iter().map(|f| 0.9 * f).collect();
    let y1: Vec<f64> = target.iter().map(|t| 0.8 * t).collect();
    a.step(&PlayedCycle { target, drive: &drive, response: Some(&y1) }, &mut vec![0.0; n]);
    let saved = a.save_state();
    let mut b = planner.plan(&frf, s.cycle, &mut FftPlanner::new());
    b.prepare(target);
    b.restore_state(&saved).expect("the saved state restores");
    let y2: Vec<f64> = target.iter().map(|t| 1.1 * t).collect();
    let (mut sa, mut sb) = (vec![0.0; n], vec![0.0; n]);
    a.step(&PlayedCycle { target, drive: &drive, response: Some(&y2) }, &mut sa);
    b.step(&PlayedCycle { target, drive: &drive, response: Some(&y2) }, &mut sb);
    assert_eq!(sa, sb, "restored law steps differently");
    assert!(b.restore_state(&saved[..saved.len() - 3]).is_err(), "truncated state is refused");
}
