//! Durability acceptance in the campaign: every cycle's figures per channel, the stop at the
//! first cycle where every channel passes, which criterion held last, and the checkpoint keeping
//! the figures of the cycles before a restart.

mod common;

use common::{prepare, run};
use rigloop_estimator::acceptance::criterion_name;
use rigloop_estimator::{run_campaign, Campaign, LawPlanner, NoObserver, Status};
use rigloop_rig::Rig;
use rigloop_scenario::builtin::load_builtin;
use rigloop_scenario::scenario::{Override, Scenario};

fn scenario(name: &str, sets: &[&str]) -> Scenario {
    let o: Vec<Override> = sets.iter().map(|s| Override::parse_set(s).unwrap()).collect();
    load_builtin(name, &o).unwrap()
}

const CRITERIA: [&str; 3] =
    ["acceptance.damage_ratio=[0.8, 1.25]", "acceptance.max_psd_error_db=3.0", "acceptance.peak_ratio=[0.9, 1.1]"];

#[test]
fn every_cycle_has_figures_and_without_acceptance_nothing_changes() {
    let plain = run(&scenario("thesis-2dof-nl", &[]));
    // the default damage band is reported, never stopped on: the same cycles and drive
    let mut with = CRITERIA.to_vec();
    with.push("acceptance.stop=false");
    let judged = run(&scenario("thesis-2dof-nl", &with));
    assert_eq!(plain.iterations, judged.iterations);
    assert_eq!(plain.final_drive, judged.final_drive);
    for r in &plain.history {
        let a = r.acceptance.as_ref().expect("every finite cycle is assessed");
        assert_eq!(a.channels.len(), 2);
        for ch in &a.channels {
            assert_eq!(ch.figures.damage.len(), 3, "slopes 3, 5, 8");
            assert_eq!(ch.verdict.criteria.len(), 3, "only the default damage band");
            // the figures' RMS error is the campaign's error metric
            assert!(
                (ch.figures.rms_error_percent - r.error_pct[a.channels.iter().position(|c| c == ch).unwrap()]).abs()
                    < 1e-9
            );
        }
    }
    let fin = plain.acceptance.expect("final figures");
    assert!(!fin.stopped && fin.held_last.is_none());
    // an error that converged to under 1 % does the same damage within the default band
    assert!(fin.pass, "{:?}", fin.cycle);
    // the final figures, taken from the best cycle's, are those of the full computation on the
    // final response
    let (setup, _) = prepare(&scenario("thesis-2dof-nl", &[])).unwrap();
    let n_out = setup.n_out;
    for (c, ch) in fin.cycle.channels.iter().enumerate() {
        let t: Vec<f64> = setup.target.values.iter().skip(c).step_by(n_out).copied().collect();
        let y: Vec<f64> = plain.final_response.iter().skip(c).step_by(n_out).copied().collect();
        let full = rigloop_durability::channel_figures(&t, &y, &setup.acceptance.settings).unwrap();
        assert_eq!(format!("{:?}", full.key()), format!("{:?}", ch.figures), "channel {c}");
        let damage: Vec<f64> = full.damage.iter().map(|d| d.target).collect();
        assert_eq!(fin.target_damage[c], damage);
        assert!((fin.rms[c][1] - full.response.rms).abs() <= 1e-12 * full.response.rms);
    }
}

#[test]
fn acceptance_stop_ends_on_the_first_cycle_where_every_channel_passes() {
    let base = scenario("thesis-4dof-nl", &CRITERIA);
    let free = run(&base);
    let first = free
        .history
        .iter()
        .find(|r| r.acceptance.as_ref().is_some_and(|a| a.pass))
        .map(|r| r.iteration)
        .expect("the campaign reaches acceptance");
    assert!(first < free.iterations, "acceptance comes before the RMS tolerance: {first} of {}", free.iterations);

    let mut stop = CRITERIA.to_vec();
    stop.push("acceptance.stop=true");
    let stopped = run(&scenario("thesis-4dof-nl", &stop));
    assert_eq!(stopped.status, Status::Converged);
    assert_eq!(stopped.iterations, first, "stops on the first passing cycle");
    assert_eq!(stopped.best_iteration, first, "and sends that cycle's drive");
    // the same drives up to there
    assert_eq!(
        stopped.history[..first as usize - 1],
        free.history[..first as usize - 1]
            .iter()
            .cloned()
            .map(|mut r| {
                r.correction_ns = stopped.history[r.iteration as usize - 1].correction_ns;
                r.acceptance_ns = stopped.history[r.iteration as usize - 1].acceptance_ns;
                r
            })
            .collect::<Vec<_>>()[..]
    );
    let a = stopped.acceptance.expect("final figures");
    assert!(a.stopped && a.pass);
    let held = a.held_last.expect("a criterion held last");
    assert_eq!(held.since, first, "the last criterion to hold started holding on the stopping cycle");
    // it really failed the cycle before, on that channel
    let before = stopped.history[first as usize - 2].acceptance.as_ref().unwrap();
    let crit = before.channels[held.channel].verdict.criteria.iter().find(|c| c.criterion == held.criterion).unwrap();
    assert!(!crit.pass, "{} passed already at cycle {}", criterion_name(&held.criterion), first - 1);
}

#[test]
fn a_criterion_no_cycle_meets_never_stops_the_campaign() {
    let mut sets = vec!["acceptance.stop=true", "acceptance.max_rms_error_pct=0.0001"];
    sets.push("iteration.max_iterations=3");
    let r = run(&scenario("thesis-2dof-lin", &sets));
    assert_eq!(r.status, Status::MaxIterations);
    let a = r.acceptance.unwrap();
    assert!(!a.pass && !a.stopped && a.held_last.is_none());
}

#[test]
fn a_per_channel_table_names_an_output_of_the_rig() {
    let s = scenario("thesis-2dof-lin", &["acceptance.channel=[{name = \"nope\", max_rms_error_pct = 2.0}]"]);
    let Err(e) = prepare(&s) else { panic!("refused") };
    assert!(e.contains("acceptance.channel[0].name") && e.contains("nope"), "{e}");
    let s = scenario("thesis-2dof-lin", &["acceptance.segment=1000000"]);
    let Err(e) = prepare(&s) else { panic!("refused") };
    assert!(e.contains("acceptance.segment"), "{e}");
}

#[test]
fn per_channel_limits_replace_the_shared_ones() {
    let s = scenario(
        "thesis-2dof-lin",
        &["acceptance.max_rms_error_pct=50.0", "acceptance.channel=[{name = \"zu\", max_rms_error_pct = 0.0001}]"],
    );
    let r = run(&s);
    let a = r.acceptance.unwrap();
    let max = |v: &rigloop_durability::ChannelVerdict| match v.criteria.last().unwrap().limit {
        rigloop_durability::Limit::AtMost { max } => max,
        l => panic!("{l:?}"),
    };
    let (setup, _) = prepare(&s).unwrap();
    let x1 = setup.outputs.iter().position(|o| o == "zu").expect("zu is an output");
    for (c, ch) in a.cycle.channels.iter().enumerate() {
        assert_eq!(max(&ch.verdict), if c == x1 { 0.0001 } else { 50.0 });
    }
    assert!(!a.cycle.channels[x1].verdict.pass);
}

#[test]
fn a_restarted_campaign_keeps_the_figures_of_the_cycles_before() {
    let mut sets = CRITERIA.to_vec();
    sets.push("acceptance.stop=true");
    let s = scenario("thesis-4dof-nl", &sets);
    let (setup, mut rig) = prepare(&s).unwrap();
    let whole = run_campaign(&setup, LawPlanner::from_spec(&s.iteration), &mut rig, &mut NoObserver).unwrap();
    let (setup, mut rig) = prepare(&s).unwrap();
    let mut c = Campaign::new(&setup, LawPlanner::from_spec(&s.iteration));
    let mut events = 0;
    while let Some(play) = c.next_play() {
        let outcome = rig.play(&play.request, play.drive, play.response);
        if c.complete(outcome).unwrap().is_some() {
            events += 1;
            if events == 3 {
                let bytes = c.checkpoint().expect("between plays");
                c = Campaign::resume(&setup, LawPlanner::from_spec(&s.iteration), &bytes).unwrap();
            }
        }
    }
    let resumed = c.finish();
    assert_eq!(resumed.iterations, whole.iterations);
    assert_eq!(resumed.final_drive, whole.final_drive);
    for (a, b) in resumed.history.iter().zip(&whole.history) {
        assert_eq!(a.acceptance, b.acceptance, "cycle {}", a.iteration);
    }
    let (ra, wa) = (resumed.acceptance.unwrap(), whole.acceptance.unwrap());
    assert_eq!(ra.held_last, wa.held_last);
    assert!(ra.stopped);
}

#[test]
fn a_campaign_stopped_before_its_first_cycle_ended_offers_no_drive() {
    let s = scenario("thesis-2dof-lin", &[]);
    let (setup, mut rig) = prepare(&s).unwrap();
    let mut c = Campaign::new(&setup, LawPlanner::from_spec(&s.iteration));
    // identification, then stop with the first drive cycle requested but never completed
    loop {
        let play = c.next_play().unwrap();
        if play.request.phase == rigloop_rig::Phase::Iteration {
            // half of the cycle measured, as a play cut short would leave it
            let half = play.response.len() / 2;
            play.response[..half].fill(1.0);
            break;
        }
        let outcome = rig.play(&play.request, play.drive, play.response);
        c.complete(outcome).unwrap();
    }
    let r = c.finish();
    assert_eq!(r.status, Status::Interrupted);
    assert_eq!((r.iterations, r.best_iteration), (0, 0));
    assert!(r.final_drive.iter().all(|x| *x == 0.0), "no unfinished drive is offered");
    assert!(r.final_response.iter().all(|x| *x == 0.0), "no half-measured response is judged");
    assert!(r.error_pct.iter().all(|e| (*e - 100.0).abs() < 1e-12), "{:?}", r.error_pct);
    assert!(r.acceptance.is_none());
}
