//! The campaign checkpoint: a campaign resumed from a checkpoint taken after identification or
//! after any cycle plays the same drives bit for bit as one that never stopped, and a corrupt or
//! foreign checkpoint is an error, never a panic.

mod common;

use common::prepare;
use proptest::prelude::*;
use rigloop_estimator::{Campaign, CampaignResult, LawPlanner};
use rigloop_rig::Rig;
use rigloop_scenario::builtin::load_builtin;
use rigloop_scenario::scenario::Override;

/// Runs the campaign to its end, resuming a fresh `Campaign` from the checkpoint after the
/// event number `stop_after` (0 = identification), as a restarted estimator would.
fn run_with_restart(name: &str, stop_after: Option<usize>) -> (CampaignResult, usize) {
    run_with_restart_overridden(name, &[], stop_after)
}

/// [`run_with_restart`] of `name` with `--unset`/`--set` style overrides (`"-KEY"` unsets).
fn run_with_restart_overridden(name: &str, overrides: &[&str], stop_after: Option<usize>) -> (CampaignResult, usize) {
    let overrides: Vec<Override> = overrides
        .iter()
        .map(|o| match o.strip_prefix('-') {
            Some(key) => Override::parse_unset(key).unwrap(),
            None => Override::parse_set(o).unwrap(),
        })
        .collect();
    let s = load_builtin(name, &overrides).unwrap();
    let (setup, mut rig) = prepare(&s).unwrap();
    let planner = LawPlanner::from_spec(&s.iteration);
    let mut campaign = Campaign::new(&setup, planner);
    let mut events = 0usize;
    let mut restarted = 0;
    while let Some(play) = campaign.next_play() {
        let outcome = rig.play(&play.request, play.drive, play.response);
        if campaign.complete(outcome).unwrap().is_some() {
            if Some(events) == stop_after {
                let bytes = campaign.checkpoint().expect("a checkpoint after an event");
                drop(campaign);
                campaign = Campaign::resume(&setup, planner, &bytes).expect("resume");
                restarted += 1;
            }
            events += 1;
        }
    }
    (campaign.finish(), restarted)
}

#[test]
fn resumed_campaigns_play_the_same_drives() {
    let (whole, _) = run_with_restart("thesis-2dof-nl", None);
    assert!(whole.iterations >= 3, "the case needs a few cycles: {}", whole.iterations);
    for stop in [0, 1, whole.iterations as usize - 1, whole.iterations as usize] {
        let (resumed, restarted) = run_with_restart("thesis-2dof-nl", Some(stop));
        assert_eq!(restarted, 1, "stop after event {stop}");
        assert_eq!(resumed.status, whole.status, "stop after event {stop}");
        assert_eq!(resumed.iterations, whole.iterations, "stop after event {stop}");
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&resumed.final_drive), bits(&whole.final_drive), "stop after event {stop}");
        // everything but the measured correction wall time
        let errors = |r: &CampaignResult| {
            r.history
                .iter()
                .map(|h| (h.iteration, h.error_pct.clone(), h.united_error_pct, h.gain_used))
                .collect::<Vec<_>>()
        };
        assert_eq!(errors(&resumed), errors(&whole), "stop after event {stop}");
        // the rig time played before the restart is carried by the checkpoint
        assert_eq!(resumed.rig_time, whole.rig_time, "stop after event {stop}");
    }
}

/// A drive eight identification periods long (its FRF on 1024-sample periods, corrected frame
/// by frame) resumes as bit for bit as a short one, under the fixed-FRF and the auto law: the
/// checkpoint holds the FRF on the identification period's lines.
#[test]
fn resumed_long_drives_play_the_same_drives() {
    let long = ["samples=8192", "identification.samples=1024"];
    let auto = [
        "samples=8192",
        "identification.samples=1024",
        "-iteration.law",
        "-iteration.gain",
        "iteration.tolerance_pct=0.05",
        "iteration.max_iterations=5",
    ];
    for overrides in [&long[..], &auto[..]] {
        let (whole, _) = run_with_restart_overridden("thesis-2dof-nl", overrides, None);
        assert!(whole.iterations >= 2, "{overrides:?}: {} cycles", whole.iterations);
        assert_eq!(whole.frf.n, 1024, "{overrides:?}");
        for stop in [0, 1, whole.iterations as usize - 1] {
            let (resumed, restarted) = run_with_restart_overridden("thesis-2dof-nl", overrides, Some(stop));
            assert_eq!(restarted, 1);
            assert_eq!(resumed.iterations, whole.iterations, "{overrides:?}: stop after event {stop}");
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&resumed.final_drive), bits(&whole.final_drive), "{overrides:?}: stop after event {stop}");
            assert_eq!(resumed.rig_time, whole.rig_time, "{overrides:?}: stop after event {stop}");
        }
    }
}

/// The rig time is what the plays cost: every identification play and every cycle in full,
/// lead-in repetitions included.
#[test]
fn the_rig_time_counts_every_play_in_full() {
    let (whole, _) = run_with_restart("thesis-2dof-nl", None);
    let scenario = rigloop_scenario::builtin::load_builtin("thesis-2dof-nl", &[]).unwrap();
    let cycle_s = scenario.samples() as f64 * scenario.dt();
    let lead_in = match scenario.cycle {
        rigloop_scenario::scenario::CycleKind::Transient => 0,
        rigloop_scenario::scenario::CycleKind::Periodic => scenario.settle_cycles,
    };
    let expect_cycles = whole.iterations as f64 * f64::from(lead_in + 1) * cycle_s;
    assert!((whole.rig_time.cycles_s - expect_cycles).abs() < 1e-9 * expect_cycles, "{:?}", whole.rig_time);
    let id = &scenario.identification;
    let realisations = f64::from(id.realisations.unwrap_or(1).max(1));
    let per_play = f64::from(scenario.settle_cycles + id.periods) * cycle_s;
    let plays = whole.rig_time.identification_s / per_play;
    assert!(plays >= realisations - 1e-9 && (plays - plays.round()).abs() < 1e-9, "{:?} {plays}", whole.rig_time);
    assert!((whole.rig_time.total_s() - whole.rig_time.identification_s - whole.rig_time.cycles_s).abs() < 1e-12);
}

/// The product's default law (auto: padded step, noise floor, line search) carries state across
/// cycles and derives a denoised target; a resumed campaign must still play the same drives and
/// stop at the same noise-floor cycle.
#[test]
fn resumed_campaigns_under_the_auto_law_play_the_same_drives() {
    for (name, overrides) in [
        ("thesis-2dof-nl-snr12", &["-iteration.law", "-iteration.gain", "-iteration.first_gain"][..]),
        (
            "thesis-4dof-nl",
            &["-iteration.law", "-iteration.gain", "-iteration.first_gain", "iteration.tolerance_pct=0.05"][..],
        ),
    ] {
        let (whole, _) = run_with_restart_overridden(name, overrides, None);
        assert_eq!(whole.law, rigloop_scenario::scenario::LawKind::Auto, "{name}");
        for stop in 0..=whole.iterations as usize {
            let (resumed, restarted) = run_with_restart_overridden(name, overrides, Some(stop));
            assert_eq!(restarted, 1, "{name}: stop after event {stop}");
            assert_eq!(resumed.status, whole.status, "{name}: stop after event {stop}");
            assert_eq!(resumed.iterations, whole.iterations, "{name}: stop after event {stop}");
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&resumed.final_drive), bits(&whole.final_drive), "{name}: stop after event {stop}");
            assert_eq!(resumed.noise_floor_pct, whole.noise_floor_pct, "{name}: stop after event {stop}");
        }
    }
}

fn checkpoint_of(name: &str) -> Vec<u8> {
    let s = load_builtin(name, &[]).unwrap();
    let (setup, mut rig) = prepare(&s).unwrap();
    let mut campaign = Campaign::new(&setup, LawPlanner::from_spec(&s.iteration));
    assert!(campaign.checkpoint().is_none(), "nothing to save before identification");
    while !campaign.identified() {
        let play = campaign.next_play().unwrap();
        let outcome = rig.play(&play.request, play.drive, play.response);
        campaign.complete(outcome).unwrap();
    }
    campaign.checkpoint().unwrap()
}

#[test]
fn a_foreign_or_corrupt_checkpoint_is_refused() {
    let bytes = checkpoint_of("thesis-2dof-lin");
    let other = load_builtin("thesis-4dof-lin", &[]).unwrap();
    let (setup, _) = prepare(&other).unwrap();
    let planner = LawPlanner::from_spec(&other.iteration);
    let e = Campaign::resume(&setup, planner, &bytes).err().expect("a quarter-car checkpoint for a half car");
    assert!(e.to_string().contains("campaign checkpoint"), "{e}");
    let s = load_builtin("thesis-2dof-lin", &[]).unwrap();
    let (setup, _) = prepare(&s).unwrap();
    let planner = LawPlanner::from_spec(&s.iteration);
    assert!(Campaign::resume(&setup, planner, &bytes).is_ok());
    let mut flipped = bytes.clone();
    flipped[100] ^= 1;
    assert!(Campaign::resume(&setup, planner, &flipped).is_err(), "a flipped bit passed the checksum");
    assert!(Campaign::resume(&setup, planner, &bytes[..bytes.len() / 2]).is_err());
    assert!(Campaign::resume(&setup, planner, b"").is_err());
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: std::env::var("RIGLOOP_FUZZ_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(64),
        ..ProptestConfig::default()
    })]

    /// Random bytes, and a valid checkpoint with random bytes overwritten or cut: an error or a
    /// campaign, never a panic (the checksum is recomputed so the parser itself is exercised).
    #[test]
    fn mutated_checkpoints_never_panic(
        edits in proptest::collection::vec((any::<usize>(), any::<u8>()), 0..8),
        cut in any::<usize>(),
        random in proptest::collection::vec(any::<u8>(), 0..256),
    ) {
        let s = load_builtin("thesis-1dof-lin-random", &[]).unwrap();
        let (setup, _) = prepare(&s).unwrap();
        let planner = LawPlanner::from_spec(&s.iteration);
        let _ = Campaign::resume(&setup, planner, &random);
        let mut bytes = checkpoint_of("thesis-1dof-lin-random");
        let body_len = bytes.len() - 16;
        for (at, b) in edits {
            bytes[8 + at % body_len] = b;
        }
        let keep = 16 + cut % (body_len + 1);
        let mut body = bytes[8..8 + keep - 16].to_vec();
        // the checkpoint's own magic, so the parser behind it is what gets exercised
        let mut fixed = bytes[..8].to_vec();
        fixed.append(&mut body);
        let sum = u64::from(crc32fast::hash(&fixed[8..]));
        fixed.extend_from_slice(&sum.to_le_bytes());
        let _ = Campaign::resume(&setup, planner, &fixed);
    }
}

/// The fuzz test's recomputed checksum is the one the parser checks: an unmutated checkpoint
/// rebuilt its way resumes (so the mutated ones reach the parser, not the magic or the checksum).
#[test]
fn a_checkpoint_rebuilt_with_its_checksum_resumes() {
    let s = load_builtin("thesis-1dof-lin-random", &[]).unwrap();
    let (setup, _) = prepare(&s).unwrap();
    let bytes = checkpoint_of("thesis-1dof-lin-random");
    let mut fixed = bytes[..bytes.len() - 8].to_vec();
    let h = u64::from(crc32fast::hash(&fixed[8..]));
    fixed.extend_from_slice(&h.to_le_bytes());
    assert_eq!(fixed, bytes);
    assert!(Campaign::resume(&setup, LawPlanner::from_spec(&s.iteration), &fixed).is_ok());
}

/// What a progress display reads before every play: the samples played so far never fall,
/// the most the campaign may play never grows, and an ended campaign has nothing left; the
/// samples played are the rig time.
#[test]
fn rig_samples_count_what_was_played_and_bound_what_is_left() {
    let overrides =
        [Override::parse_set("samples=8192").unwrap(), Override::parse_set("identification.samples=1024").unwrap()];
    let s = load_builtin("thesis-2dof-nl", &overrides).unwrap();
    let (setup, mut rig) = prepare(&s).unwrap();
    let mut campaign = Campaign::new(&setup, LawPlanner::from_spec(&s.iteration));
    let (played, at_most) = campaign.rig_samples();
    assert_eq!(played, 0);
    // one SIMO play of 1 lead-in and 2 measured periods of 1024, then the cycle budget of
    // 8192-sample transient cycles
    assert_eq!(at_most, 3 * 1024 + u64::from(s.iteration.max_iterations) * 8192);
    let mut last = (played, at_most);
    loop {
        let now = campaign.rig_samples();
        assert!(now.0 >= last.0 && now.1 <= last.1 && now.0 <= now.1, "{now:?} after {last:?}");
        last = now;
        let Some(play) = campaign.next_play() else { break };
        let outcome = rig.play(&play.request, play.drive, play.response);
        campaign.complete(outcome).unwrap();
    }
    let (played, at_most) = campaign.rig_samples();
    assert_eq!(played, at_most, "an ended campaign has nothing left");
    let total = campaign.finish().rig_time.total_s();
    assert!((played as f64 * s.dt() - total).abs() < 1e-9 * total, "{played} samples, {total} s");
}
