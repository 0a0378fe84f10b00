//! Odd but well-formed scenarios never panic: they are refused with an error or run to a status.

use proptest::prelude::*;
use rigloop_estimator::campaign::NoObserver;
use rigloop_estimator::{run_campaign, CampaignSetup};
use rigloop_shared::builtin::load_builtin;
use rigloop_shared::scenario::Override;

fn set(k: &str, v: String) -> Override {
    Override::parse_set(&format!("{k}={v}")).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]
    #[test]
    fn odd_scenarios_are_refused_or_run(
        ks in prop_oneof![1 => Just(-1.0e4), 1 => Just(0.0), 8 => 1.0e3..1.0e5f64],
        ks3 in prop_oneof![1 => Just(-1.0e9), 2 => Just(0.0), 6 => 0.0..1.0e8f64],
        mass in prop_oneof![1 => Just(0.0), 1 => Just(-1.0), 8 => 50.0..1.0e3f64],
        samples in prop_oneof![Just(16usize), Just(17), 16usize..600],
        amplitude in prop_oneof![Just(1.0e-12), 1.0..1.0e6f64],
        signal in prop_oneof![Just("schroeder"), Just("multisine"), Just("chirp"), Just("pulse"), Just("random")],
        band_lo in prop_oneof![4 => Just(0.0), 4 => 0.0..45.0f64, 1 => 45.0..60.0f64],
        gain in 0.01..2.0f64,
    ) {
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
        let Ok(s) = load_builtin("thesis-2dof-nl", &overrides) else { return Ok(()) };
        let Ok(setup) = CampaignSetup::new(&s, None) else { return Ok(()) };
        let mut rig = setup.rig();
        let r = run_campaign(&setup, &mut rig, &mut NoObserver).unwrap();
        prop_assert!(r.iterations <= 3);
        prop_assert_eq!(r.final_drive.len(), setup.n);
    }
}
