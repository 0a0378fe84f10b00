//! Bad input gives typed errors, never a panic: NaN/inf at index i (named), empty signals, a
//! segment longer than the signal, constant channels, mismatched lengths, bad parameters.

mod common;

use rigloop_durability::*;

fn with_bad(n: usize, at: usize, v: f64) -> Vec<f64> {
    let mut x = common::white_noise(9, n, 0.0, 1.0);
    x[at] = v;
    x
}

fn assert_non_finite<T: std::fmt::Debug>(r: Result<T>, what: &str, at: usize) {
    match r {
        Err(e @ DurabilityError::NonFinite { .. }) => {
            let DurabilityError::NonFinite { what: w, index, .. } = e else { unreachable!() };
            assert_eq!((w, index), (what, at));
            assert!(e.to_string().contains(&format!("sample {at} ")), "{e}");
        }
        other => panic!("expected NonFinite at {at}, got {other:?}"),
    }
}

#[test]
fn nan_and_inf_are_reported_at_their_index() {
    for (at, v) in [(7, f64::NAN), (0, f64::INFINITY), (2047, f64::NEG_INFINITY)] {
        let x = with_bad(2048, at, v);
        assert_non_finite(rainflow(&x), "signal", at);
        assert_non_finite(turning_points(&x, 0.0), "signal", at);
        assert_non_finite(signal_stats(&x), "signal", at);
        assert_non_finite(rms(&x), "signal", at);
        assert_non_finite(level_crossings(&x, &[0.0]), "signal", at);
        assert_non_finite(welch_psd(&x, 1e-3, 256), "signal", at);
        assert_non_finite(fatigue_damage_spectrum(&x, 1e-3, &[10.0], DEFAULT_Q, 5.0), "signal", at);
        assert_non_finite(correlation(&x, &x), "first signal", at);
        let good = common::white_noise(10, 2048, 0.0, 1.0);
        let s = FigureSettings::new(1e-3);
        assert_non_finite(channel_figures(&good, &x, &s), "response", at);
        assert_non_finite(channel_figures(&x, &good, &s), "target", at);
    }
    let e = rainflow(&with_bad(20, 7, f64::NAN)).unwrap_err();
    assert_eq!(e.to_string(), "signal: sample 7 is not finite (NaN)");
}

#[test]
fn empty_signals() {
    let e: &[f64] = &[];
    assert!(matches!(rainflow(e), Err(DurabilityError::Empty { what: "signal" })));
    assert!(matches!(turning_points(e, 0.0), Err(DurabilityError::Empty { .. })));
    assert!(matches!(count_turning_points(e), Err(DurabilityError::Empty { .. })));
    assert!(matches!(signal_stats(e), Err(DurabilityError::Empty { .. })));
    assert!(matches!(mean(e), Err(DurabilityError::Empty { .. })));
    assert!(matches!(level_crossings(e, &[1.0]), Err(DurabilityError::Empty { .. })));
    assert!(matches!(welch_psd(e, 1e-3, 8), Err(DurabilityError::Empty { .. })));
    assert!(matches!(correlation(e, e), Err(DurabilityError::Empty { .. })));
    assert!(matches!(fatigue_damage_spectrum(e, 1e-3, &[1.0], 10.0, 5.0), Err(DurabilityError::Empty { .. })));
    assert!(matches!(
        channel_figures(e, e, &FigureSettings::new(1e-3)),
        Err(DurabilityError::Empty { what: "target" })
    ));
    assert!(matches!(evenly_spaced_levels(e, 4), Err(DurabilityError::Empty { .. })));
}

#[test]
fn segment_longer_than_the_signal() {
    let x = common::white_noise(1, 100, 0.0, 1.0);
    match welch_psd(&x, 1e-3, 256) {
        Err(DurabilityError::SegmentTooLong { segment: 256, len: 100 }) => {}
        other => panic!("{other:?}"),
    }
    assert!(welch_psd(&x, 1e-3, 100).is_ok()); // exactly one segment
    let mut s = FigureSettings::new(1e-3);
    s.segment_len = 128;
    assert!(matches!(channel_figures(&x, &x, &s), Err(DurabilityError::SegmentTooLong { .. })));
}

#[test]
fn constant_channels_where_variation_is_needed() {
    let c = vec![2.0; 1000];
    let z = vec![0.0; 1000];
    let x = common::white_noise(2, 1000, 0.0, 1.0);
    let mut s = FigureSettings::new(1e-3);
    s.segment_len = 256;
    assert!(matches!(channel_figures(&c, &x, &s), Err(DurabilityError::Constant { what: "target", .. })));
    assert!(matches!(channel_figures(&z, &x, &s), Err(DurabilityError::Constant { what: "target", .. })));
    assert!(matches!(correlation(&x, &c), Err(DurabilityError::Constant { what: "second signal", .. })));
    assert!(matches!(crest_factor(&z), Err(DurabilityError::Constant { .. })));
    assert!(matches!(evenly_spaced_levels(&c, 32), Err(DurabilityError::Constant { .. })));
    let cycles = rainflow(&c).unwrap();
    assert!(cycles.is_empty());
    assert!(matches!(
        damage_ratios(&cycles, &rainflow(&x).unwrap(), &DEFAULT_SLOPES),
        Err(DurabilityError::Constant { .. })
    ));
}

#[test]
fn mismatched_lengths_and_bad_parameters() {
    let a = common::white_noise(3, 1000, 0.0, 1.0);
    let b = common::white_noise(4, 999, 0.0, 1.0);
    assert!(matches!(correlation(&a, &b), Err(DurabilityError::LengthMismatch { left: 1000, right: 999, .. })));
    let mut s = FigureSettings::new(1e-3);
    s.segment_len = 256;
    assert!(matches!(channel_figures(&a, &b, &s), Err(DurabilityError::LengthMismatch { .. })));
    s.dt = -1.0;
    assert!(matches!(channel_figures(&a, &a, &s), Err(DurabilityError::InvalidParameter { name: "dt", .. })));
    assert!(matches!(rainflow_with_gate(&a, -1.0), Err(DurabilityError::InvalidParameter { .. })));
    assert!(matches!(rainflow_with_gate(&a, f64::NAN), Err(DurabilityError::InvalidParameter { .. })));
    assert!(matches!(pseudo_damage(&[], -3.0), Err(DurabilityError::InvalidParameter { name: "slope", .. })));
    assert!(matches!(welch_psd(&a, f64::NAN, 64), Err(DurabilityError::InvalidParameter { .. })));
    assert!(matches!(
        fatigue_damage_spectrum(&a, 1e-3, &[600.0], 10.0, 5.0),
        Err(DurabilityError::InvalidParameter { name: "natural frequency", .. })
    ));
    assert!(matches!(level_crossings(&a, &[f64::NAN]), Err(DurabilityError::InvalidEdges { .. })));
    assert!(matches!(range_histogram(&[], &Bins::Edges(vec![1.0])), Err(DurabilityError::InvalidEdges { .. })));
    let p = welch_psd(&a, 1e-3, 64).unwrap();
    let q = welch_psd(&a, 1e-3, 128).unwrap();
    assert!(matches!(psd_band_errors_db(&p, &q, &[1.0, 10.0]), Err(DurabilityError::GridMismatch { .. })));
    assert!(matches!(psd_band_errors_db(&p, &p, &[10.0, 1.0]), Err(DurabilityError::InvalidEdges { .. })));
    assert!(matches!(max_abs_psd_error_db(&p, &p, 600.0, 700.0), Err(DurabilityError::EmptyBand { .. })));
    let zero = Psd { values: vec![0.0; p.values.len()], ..p.clone() };
    assert!(matches!(max_abs_psd_error_db(&zero, &p, 10.0, 20.0), Err(DurabilityError::ZeroTargetPower { .. })));
}
