//! Channel figures and acceptance verdicts.

mod common;

use rigloop_durability::*;

fn settings() -> FigureSettings {
    let mut s = FigureSettings::new(1e-3);
    s.segment_len = 1024;
    s.band_edges = vec![2.0, 10.0, 50.0, 200.0];
    s.psd_range = Some([2.0, 200.0]);
    s
}

fn all_criteria() -> AcceptanceCriteria {
    AcceptanceCriteria {
        damage_ratio: Some([0.8, 1.25]),
        slope_bands: Vec::new(),
        max_rms_error_percent: Some(15.0),
        max_psd_error_db: Some(1.0),
        peak_ratio: Some([0.9, 1.1]),
    }
}

fn target() -> Vec<f64> {
    common::multisine(21, 1 << 16, 1e-3, 1.0, 250.0, 60)
}

#[test]
fn a_response_equal_to_its_target() {
    let t = target();
    let f = channel_figures(&t, &t, &settings()).unwrap();
    assert_eq!(f.samples, t.len());
    assert_eq!(f.rms_error_percent, 0.0);
    assert_eq!(f.damage.iter().map(|d| d.slope).collect::<Vec<_>>(), DEFAULT_SLOPES.to_vec());
    assert!(f.damage.iter().all(|d| d.ratio == 1.0));
    assert_eq!(f.psd_bands.len(), 3);
    assert!(f.psd_bands.iter().all(|b| b.error_db == 0.0 && b.lines > 0));
    assert_eq!(f.psd_max_abs_error_db, 0.0);
    assert_eq!(f.peak_ratio, 1.0);
    assert!((f.correlation.unwrap() - 1.0).abs() < 1e-12);
    assert_eq!(f.levels.len(), DEFAULT_LEVEL_COUNT);
    assert_eq!(f.target_crossings, f.response_crossings);
    assert!(f.target_crossings.iter().all(|&c| c > 0));
    assert_eq!(f.target.crest_factor, f.response.crest_factor);
    let v = evaluate(&all_criteria(), &f);
    assert!(v.pass);
    assert_eq!(v.criteria.len(), 3 + 3);
    assert_eq!(v.failures().count(), 0);
}

/// A response 10 % too large: every figure moves by the known amount.
#[test]
fn a_response_ten_percent_high() {
    let t = target();
    let y: Vec<f64> = t.iter().map(|v| 1.1 * v).collect();
    let f = channel_figures(&t, &y, &settings()).unwrap();
    assert!((f.rms_error_percent - 10.0).abs() < 1e-9);
    for d in &f.damage {
        assert!((d.ratio / 1.1f64.powf(d.slope) - 1.0).abs() < 1e-12, "{d:?}");
    }
    let db = 20.0 * 1.1f64.log10();
    assert!(f.psd_bands.iter().all(|b| (b.error_db - db).abs() < 1e-9));
    assert!((f.psd_max_abs_error_db - db).abs() < 1e-9);
    assert!((f.peak_ratio - 1.1).abs() < 1e-12);
    assert!((f.correlation.unwrap() - 1.0).abs() < 1e-12);
    let crest = |s: &SignalStats| s.crest_factor.unwrap();
    assert!((crest(&f.target) - crest(&f.response)).abs() < 1e-12);
    let v = evaluate(&all_criteria(), &f);
    assert!(!v.pass);
    // 1.1^3 = 1.331, 1.1^5, 1.1^8 are above 1.25; rms error 10 % <= 15 %; 0.83 dB <= 1 dB; 1.1 <= 1.1.
    let failed: Vec<Criterion> = v.failures().map(|c| c.criterion).collect();
    assert_eq!(
        failed,
        vec![
            Criterion::DamageRatio { slope: 3.0 },
            Criterion::DamageRatio { slope: 5.0 },
            Criterion::DamageRatio { slope: 8.0 }
        ]
    );
    let psd = v.criteria.iter().find(|c| matches!(c.criterion, Criterion::PsdErrorDb { .. })).unwrap();
    assert_eq!(psd.criterion, Criterion::PsdErrorDb { lo: 2.0, hi: 200.0 });
    assert!(psd.pass);
    // A wider damage band [0.5, 1.5] passes m = 3 only (1.331; 1.1^5 = 1.61); with no criterion
    // at all the channel passes vacuously.
    let wide = AcceptanceCriteria { damage_ratio: Some([0.5, 1.5]), ..AcceptanceCriteria::default() };
    let v = evaluate(&wide, &f);
    assert_eq!(v.criteria.iter().map(|c| c.pass).collect::<Vec<_>>(), vec![true, false, false]);
    let none = AcceptanceCriteria { damage_ratio: None, ..AcceptanceCriteria::default() };
    let v = evaluate(&none, &f);
    assert!(v.pass && v.criteria.is_empty());
}

/// A dead (all-zero) response is assessed, not refused, and fails every criterion.
#[test]
fn a_dead_response_fails_rather_than_errors() {
    let t = target();
    let y = vec![0.0; t.len()];
    let f = channel_figures(&t, &y, &settings()).unwrap();
    assert!((f.rms_error_percent - 100.0).abs() < 1e-12);
    assert!(f.damage.iter().all(|d| d.ratio == 0.0));
    assert_eq!(f.psd_max_abs_error_db, f64::INFINITY);
    assert_eq!(f.correlation, None);
    assert_eq!(f.response.crest_factor, None);
    assert!(f.response_crossings.iter().all(|&c| c == 0));
    let v = evaluate(&all_criteria(), &f);
    assert!(!v.pass);
    assert_eq!(v.failures().count(), v.criteria.len());
    // Serialises (non-finite numbers as null).
    let json = serde_json::to_value(&f).unwrap();
    assert!(json["psd_max_abs_error_db"].is_null());
    assert!(json["correlation"].is_null());
}

#[test]
fn results_serialise_to_json() {
    let t = target();
    let y: Vec<f64> = t.iter().zip(common::white_noise(5, t.len(), 0.0, 0.1)).map(|(a, b)| a + b).collect();
    let f = channel_figures(&t, &y, &settings()).unwrap();
    let v = evaluate(&all_criteria(), &f);
    let json = serde_json::to_value(&v).unwrap();
    assert_eq!(json["criteria"][0]["criterion"]["kind"], "damage_ratio");
    assert_eq!(json["criteria"][0]["criterion"]["slope"], 3.0);
    assert_eq!(json["criteria"][0]["limit"]["kind"], "within");
    let fj = serde_json::to_value(&f).unwrap();
    for key in ["rms_error_percent", "damage", "psd_bands", "psd_worst_line", "peak_ratio", "target", "correlation"] {
        assert!(fj.get(key).is_some(), "{key}");
    }
    assert!(fj["target"]["crest_factor"].as_f64().unwrap() > 1.0);
    let c: AcceptanceCriteria = serde_json::from_value(serde_json::to_value(all_criteria()).unwrap()).unwrap();
    assert_eq!(c, all_criteria());
    c.check().unwrap();
    let bad = AcceptanceCriteria { damage_ratio: Some([1.25, 0.8]), ..AcceptanceCriteria::default() };
    assert!(bad.check().is_err());
    serde_json::to_string(&rainflow(&t[..1000]).unwrap()).unwrap();
    serde_json::to_string(&welch_psd(&t, 1e-3, 256).unwrap()).unwrap();
    serde_json::to_string(&fatigue_damage_spectrum(&t[..5000], 1e-3, &[10.0, 20.0], DEFAULT_Q, 5.0).unwrap()).unwrap();
    serde_json::to_string(
        &range_mean_histogram(&rainflow(&t[..1000]).unwrap(), &Bins::Count(8), &Bins::Count(8)).unwrap(),
    )
    .unwrap();
}

/// Given levels are used as given (for the response too), and the default criteria apply the
/// damage band [0.8, 1.25] only.
#[test]
fn given_levels_and_default_criteria() {
    let t = target();
    let mut s = settings();
    s.levels = Levels::Given(vec![-1.0, 0.0, 1.0]);
    let f = channel_figures(&t, &t, &s).unwrap();
    assert_eq!(f.levels, vec![-1.0, 0.0, 1.0]);
    assert_eq!(f.target_crossings, level_crossings(&t, &[-1.0, 0.0, 1.0]).unwrap());
    let v = evaluate(&AcceptanceCriteria::default(), &f);
    assert_eq!(v.criteria.len(), 3);
    assert!(v.criteria.iter().all(|c| c.limit == Limit::Within { lo: 0.8, hi: 1.25 }));
}

#[test]
fn a_slope_band_replaces_the_shared_band_for_its_slope_only() {
    let t: Vec<f64> = (0..4096).map(|i| (i as f64 * 0.05).sin() + 0.3 * (i as f64 * 0.31).sin()).collect();
    let r: Vec<f64> = t.iter().map(|x| 1.1 * x).collect();
    let f = channel_figures(&t, &r, &FigureSettings::new(0.01)).unwrap();
    // 1.1^m: 1.33 (m=3), 1.61 (m=5), 2.14 (m=8)
    let shared = AcceptanceCriteria { damage_ratio: Some([0.5, 1.5]), ..AcceptanceCriteria::default() };
    let v = evaluate(&shared, &f);
    assert_eq!(v.criteria.iter().map(|c| c.pass).collect::<Vec<_>>(), vec![true, false, false]);
    let own = AcceptanceCriteria { slope_bands: vec![SlopeBand { slope: 8.0, band: [2.0, 2.2] }], ..shared.clone() };
    let v = evaluate(&own, &f);
    assert_eq!(v.criteria.iter().map(|c| c.pass).collect::<Vec<_>>(), vec![true, false, true]);
    assert_eq!(v.criteria[2].limit, Limit::Within { lo: 2.0, hi: 2.2 });
    // the key figures give the same verdict as the full figures
    assert_eq!(evaluate_key(&own, &f.key()), v);
    let bad = AcceptanceCriteria { slope_bands: vec![SlopeBand { slope: 3.0, band: [1.2, 1.0] }], ..shared };
    assert!(bad.check().is_err());
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(40))]
    /// The per-cycle path gives exactly the key figures of the full computation.
    #[test]
    fn target_figures_give_the_key_figures_bit_for_bit(
        seed in 0u64..1000,
        gain in 0.5f64..1.5,
        len in 300usize..3000,
        segment in proptest::sample::select(vec![64usize, 128, 256]),
        range in proptest::option::of((0.0f64..20.0, 30.0f64..400.0)),
    ) {
        let mut x = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        let mut next = || { x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407); (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5 };
        let t: Vec<f64> = (0..len).map(|i| (i as f64 * 0.07).sin() + 0.5 * next()).collect();
        let r: Vec<f64> = t.iter().map(|v| gain * v + 0.1 * next()).collect();
        let mut s = FigureSettings::new(1e-3);
        s.segment_len = segment;
        s.psd_range = range.map(|(lo, hi)| [lo, hi]);
        let full = channel_figures(&t, &r, &s).unwrap().key();
        let mut plan = WelchPlan::new(segment, 1e-3).unwrap();
        let tf = TargetFigures::new(&t, &s, &mut plan).unwrap();
        let fast = tf.key_figures(&t, &r, &mut plan).unwrap();
        proptest::prop_assert_eq!(format!("{full:?}"), format!("{fast:?}"));
    }
}
