//! Scenario parsing: every built-in parses and re-serialises to itself; overrides apply and are
//! validated; arbitrary text and override values never panic.

use proptest::prelude::*;
use rigloop_scenario::builtin::{builtins, load_builtin};
use rigloop_scenario::scenario::{Override, Scenario, ScenarioError};

#[test]
fn builtins_round_trip_through_toml() {
    for b in builtins() {
        let s = load_builtin(b.name, &[]).unwrap();
        assert_eq!(s.name, b.name);
        let again = Scenario::from_toml_str(&s.to_toml().unwrap(), "round-trip", &[]).unwrap();
        assert_eq!(s, again, "{}", b.name);
    }
}

#[test]
fn set_and_unset_apply_in_order() {
    let s = load_builtin(
        "thesis-4dof-nl",
        &[
            Override::parse_set("iteration.gain=0.8").unwrap(),
            Override::parse_set("iteration.first_gain=0.3").unwrap(),
            Override::parse_set("target.noise.snr_db=20").unwrap(),
            Override::parse_unset("iteration.first_gain").unwrap(),
        ],
    )
    .unwrap();
    assert_eq!(s.iteration.gain, 0.8);
    assert_eq!(s.iteration.first_gain, None);
    // The set of a key the scenario does not have creates it: it must not be dropped.
    let noise = s.target.noise.as_ref().expect("--set target.noise.snr_db creates the noise table");
    assert_eq!(noise.snr_db, 20.0);
    // Order matters both ways: the later of a set and an unset of one key wins.
    let set = |a: &str| Override::parse_set(a).unwrap();
    let unset = |a: &str| Override::parse_unset(a).unwrap();
    let default_gain = rigloop_scenario::scenario::IterationSpec::default().gain;
    assert_ne!(default_gain, 0.8, "the test needs a set value that differs from the default");
    let s = load_builtin("thesis-2dof-lin", &[unset("iteration.gain"), set("iteration.gain=0.8")]).unwrap();
    assert_eq!(s.iteration.gain, 0.8);
    let s = load_builtin("thesis-2dof-lin", &[set("iteration.gain=0.8"), unset("iteration.gain")]).unwrap();
    assert_eq!(s.iteration.gain, default_gain, "the product default after the unset");
}

#[test]
fn unset_knows_the_schema_and_takes_no_value() {
    let e = Override::parse_unset("iteration.nope").unwrap_err().to_string();
    assert!(e.contains("iteration.nope") && e.contains("no such scenario key"), "{e}");
    let e = Override::parse_unset("iteration.gain=0.5").unwrap_err().to_string();
    assert!(e.contains("--set iteration.gain=0.5"), "{e}");
    assert!(Override::parse_unset("model.params.kt").is_ok());
    assert!(Override::parse_unset("identification.dc_offset").is_ok());
    // Out-of-range numbers are named as such, not taken as strings.
    let e = Override::parse_set("model.params.ks=1e400").unwrap_err().to_string();
    assert!(e.contains("out of the range"), "{e}");
}

/// Every dotted key a fully populated scenario serialises to, tables and leaves alike.
fn keys_of(prefix: &str, t: &toml::Table, out: &mut Vec<String>) {
    for (k, v) in t {
        let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
        if let toml::Value::Table(inner) = v {
            if key != "model.params" {
                keys_of(&key, inner, out);
            }
        }
        out.push(key);
    }
}

#[test]
fn the_unset_key_list_is_the_schema() {
    // A scenario with every optional key present (custom-model keys via a second one).
    let full = load_builtin(
        "thesis-2dof-nl-snr12",
        &[
            Override::parse_set("description=\"d\"").unwrap(),
            Override::parse_set("identification.band=[0.0, 40.0]").unwrap(),
            Override::parse_set("identification.realisations=2").unwrap(),
            Override::parse_set("identification.dc_offset=1.0").unwrap(),
            Override::parse_set("identification.samples=512").unwrap(),
            Override::parse_set("iteration.first_gain=0.5").unwrap(),
            Override::parse_set("iteration.drive_limit=[1.0e5]").unwrap(),
            Override::parse_set("iteration.structure=\"sdof-cubic\"").unwrap(),
            Override::parse_set("iteration.stagnation_cycles=5").unwrap(),
            Override::parse_set("iteration.stagnation_margin_pct=2.0").unwrap(),
            Override::parse_set("iteration.channel_tolerance_pct=[1.0, 2.0]").unwrap(),
            Override::parse_set("iteration.taper_s=0.1").unwrap(),
            Override::parse_set("iteration.limit_action=\"clip\"").unwrap(),
            Override::parse_set("iteration.channel_weights=[1.0, 2.0]").unwrap(),
            Override::parse_set("target.file=\"x.rsp\"").unwrap(),
            Override::parse_set("model.params.ks=1.0").unwrap(),
            Override::parse_set("acceptance.stop=true").unwrap(),
            Override::parse_set("acceptance.damage_ratio=[0.8, 1.25]").unwrap(),
            Override::parse_set("acceptance.max_rms_error_pct=5.0").unwrap(),
            Override::parse_set("acceptance.max_psd_error_db=3.0").unwrap(),
            Override::parse_set("acceptance.psd_range=[0.5, 20.0]").unwrap(),
            Override::parse_set("acceptance.peak_ratio=[0.9, 1.1]").unwrap(),
            Override::parse_set("acceptance.segment=512").unwrap(),
            Override::parse_set("acceptance.channel=[{name = \"x1\", max_rms_error_pct = 2.0}]").unwrap(),
        ],
    )
    .unwrap();
    let mut keys = Vec::new();
    keys_of("", &toml::from_str(&full.to_toml().unwrap()).unwrap(), &mut keys);
    for k in ["model.dofs", "model.mass", "model.element", "model.input", "model.output", "model.nonsmooth"] {
        keys.push(k.to_string());
    }
    keys.sort();
    let mut known: Vec<String> = rigloop_scenario::keys::KEYS.iter().map(|k| k.to_string()).collect();
    known.sort();
    assert_eq!(keys, known);
}

#[test]
fn stagnation_keys_are_checked_and_named() {
    let set = |o: &str| Override::parse_set(o).unwrap();
    for (o, key) in [
        (vec![set("iteration.stagnation_cycles=1")], "iteration.stagnation_cycles"),
        (vec![set("iteration.stagnation_cycles=0")], "iteration.stagnation_cycles"),
        (vec![set("iteration.stagnation_cycles=-3")], "iteration.stagnation_cycles"),
        (vec![set("iteration.stagnation_cycles=2.5")], "iteration.stagnation_cycles"),
        (
            vec![set("iteration.stagnation_cycles=5"), set("iteration.stagnation_margin_pct=-1.0")],
            "iteration.stagnation_margin_pct",
        ),
        (
            vec![set("iteration.stagnation_cycles=5"), set("iteration.stagnation_margin_pct=nan")],
            "iteration.stagnation_margin_pct",
        ),
        // a margin without the stop it belongs to would silently do nothing
        (vec![set("iteration.stagnation_margin_pct=2.0")], "iteration.stagnation_margin_pct"),
        (vec![set("iteration.channel_tolerance_pct=[]")], "iteration.channel_tolerance_pct"),
        (vec![set("iteration.channel_tolerance_pct=[1.0, 0.0]")], "iteration.channel_tolerance_pct"),
        (vec![set("iteration.channel_tolerance_pct=[1.0, -2.0]")], "iteration.channel_tolerance_pct"),
        (vec![set("iteration.channel_tolerance_pct=1.0")], "iteration.channel_tolerance_pct"),
    ] {
        let e = load_builtin("thesis-2dof-lin", &o).unwrap_err().to_string();
        assert!(e.contains(key), "{key}: {e}");
    }
    // Off by default, and the resolved scenario does not mention it.
    let s = load_builtin("thesis-2dof-lin", &[]).unwrap();
    assert_eq!(s.iteration.stagnation(), None);
    assert!(!s.to_toml().unwrap().contains("stagnation"));
    // The margin defaults to 1 %; both keys round-trip through the resolved scenario.
    let s = load_builtin("thesis-2dof-lin", &[set("iteration.stagnation_cycles=4")]).unwrap();
    assert_eq!(s.iteration.stagnation(), Some((4, 1.0)));
    let s = load_builtin(
        "thesis-2dof-lin",
        &[set("iteration.stagnation_cycles=2"), set("iteration.stagnation_margin_pct=0.5")],
    )
    .unwrap();
    assert_eq!(s.iteration.stagnation(), Some((2, 0.5)));
    let back = Scenario::from_toml_str(&s.to_toml().unwrap(), "back", &[]).unwrap();
    assert_eq!(back.iteration.stagnation(), Some((2, 0.5)));
}

#[test]
fn unknown_keys_are_named() {
    let e = load_builtin("thesis-2dof-lin", &[Override::parse_set("iteration.gane=1").unwrap()]).unwrap_err();
    assert!(
        matches!(&e, ScenarioError::Invalid { key, .. } if key.contains("gane") || e.to_string().contains("gane")),
        "{e}"
    );
    let e = load_builtin("thesis-2dof-lin", &[Override::parse_set("modle.preset=\"sdof\"").unwrap()]).unwrap_err();
    assert!(e.to_string().contains("modle"), "{e}");
}

proptest! {
    #[test]
    fn arbitrary_text_never_panics(text in "\\PC{0,400}") {
        let _ = Scenario::from_toml_str(&text, "fuzz", &[]);
    }

    #[test]
    fn tomlish_text_never_panics(lines in proptest::collection::vec(
        "(\\[[a-z.]{1,20}\\]|[a-z_]{1,12} ?= ?(-?[0-9.e]{1,8}|\"[a-z-]{0,10}\"|\\[[0-9., ]{0,20}\\]|true|nan|inf))", 0..20)) {
        let _ = Scenario::from_toml_str(&lines.join("\n"), "fuzz", &[]);
    }

    #[test]
    fn arbitrary_overrides_never_panic(key in "[a-z_.]{1,30}", value in "\\PC{0,30}") {
        if let Ok(o) = Override::parse_set(&format!("{key}={value}")) {
            let _ = load_builtin("thesis-2dof-lin", &[o]);
        }
    }

    /// Keys the schema knows with values of every shape: validation itself is reached (the
    /// arbitrary keys above almost never name one), and never panics; an unset always loads or
    /// names its key.
    #[test]
    fn overrides_of_real_keys_reach_validation_and_never_panic(
        key in proptest::sample::select(rigloop_scenario::keys::KEYS),
        value in "(-?[0-9]{1,4}(\\.[0-9]{1,3})?(e[0-9]{1,3})?|nan|inf|-inf|true|\"[a-z-]{0,10}\"|\\[[0-9., ]{0,12}\\])",
        unset in proptest::bool::ANY,
    ) {
        let o = if unset { Override::parse_unset(key) } else { Override::parse_set(&format!("{key}={value}")) };
        let o = match o {
            Ok(o) => o,
            Err(e) => {
                // A value that is not TOML (or out of range) is refused at parse time, naming the key.
                prop_assert!(e.to_string().contains(&format!("--set {key}")), "{}", e);
                return Ok(());
            }
        };
        match load_builtin("thesis-2dof-lin", &[o]) {
            Ok(s) => prop_assert!(s.validate("again").is_ok()),
            Err(e) => prop_assert!(!e.to_string().is_empty()),
        }
    }
}

#[test]
fn acceptance_table_is_checked_key_by_key() {
    let set = |s: &str| Override::parse_set(s).unwrap();
    let ok = load_builtin(
        "thesis-2dof-lin",
        &[set("acceptance.stop=true"), set("acceptance.damage_ratio=[[0.7, 1.4], [0.8, 1.25], [0.5, 2.0]]")],
    )
    .unwrap();
    let a = ok.acceptance.as_ref().expect("the table is kept");
    assert_eq!(a.slopes, vec![3.0, 5.0, 8.0], "default slopes");
    assert_eq!(a.limits_of("x1").damage_ratio.unwrap().band(2), Some([0.5, 2.0]));
    for (o, key) in [
        (vec![set("acceptance.damage_ratio=[[0.7, 1.4]]")], "acceptance.damage_ratio"),
        (vec![set("acceptance.damage_ratio=[1.3, 0.8]")], "acceptance.damage_ratio"),
        (vec![set("acceptance.slopes=[]")], "acceptance.slopes"),
        (vec![set("acceptance.max_rms_error_pct=-1.0")], "acceptance.max_rms_error_pct"),
        (vec![set("acceptance.psd_range=[20.0, 5.0]")], "acceptance.psd_range"),
        (vec![set("acceptance.segment=1")], "acceptance.segment"),
        (vec![set("acceptance.stop=true"), set("acceptance.channel=[]")], "acceptance.stop"),
        (vec![set("acceptance.channel=[{name = \"a\", peak_ratio = [2.0, 1.0]}]")], "acceptance.channel[0].peak_ratio"),
        (vec![set("acceptance.channel=[{name = \"a\"}, {name = \"a\"}]")], "acceptance.channel[1].name"),
        (vec![set("acceptance.stopp=true")], "stopp"),
    ] {
        let e = load_builtin("thesis-2dof-lin", &o).unwrap_err().to_string();
        assert!(e.contains(key), "{key}: {e}");
    }
}
