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
    assert!(s.target.noise.is_none() || s.target.noise.as_ref().unwrap().snr_db == 20.0);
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
}
