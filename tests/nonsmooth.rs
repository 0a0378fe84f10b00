//! Non-smooth elements at the command line: the `quarter-car-ns` built-in is listed, shown,
//! validated and runs to an end deterministically; bad `[[model.nonsmooth]]` values exit 2 with
//! one sentence naming the key.

mod support;
use support::{expect_bad, output, solo, stderr, tmp};

#[test]
fn the_non_smooth_quarter_car_is_a_built_in_that_runs_to_an_end() {
    let out = output(&["scenarios"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.lines().any(|l| l.split_whitespace().next() == Some("quarter-car-ns")), "{text}");
    let shown = output(&["scenarios", "--show", "quarter-car-ns"]);
    assert!(shown.status.success());
    let toml = String::from_utf8_lossy(&shown.stdout);
    assert!(toml.contains("preset = \"quarter-car-ns\""), "{toml}");
    // the product default: no law and no gain set
    assert!(!toml.contains("law =") && !toml.contains("gain ="), "{toml}");

    let d = tmp("ns-solo");
    let j = solo(&["--scenario", "quarter-car-ns"], &d.join("a"));
    assert_eq!(j["scenario"], "quarter-car-ns");
    assert_eq!(j["law"], "auto");
    assert_eq!(j["error_pct"].as_array().unwrap().len(), 2);
    let again = solo(&["--scenario", "quarter-car-ns"], &d.join("b"));
    assert_eq!(j["drive_digest"], again["drive_digest"], "not deterministic");
}

/// Every kind of non-smooth element added to the quarter car preset.
const CUSTOM: &str = r#"name = "custom-ns"
dt = 0.005
samples = 2000
cycle = "periodic"
[model]
preset = "quarter-car"
[[model.nonsmooth]]
name = "bump"
kind = "bump-stop"
between = ["z", "zu"]
k = 420000.0
gap_compression = 0.01
gap_rebound = 0.03
[[model.nonsmooth]]
name = "table"
kind = "damper"
between = ["z", "zu"]
table = [[-1.0, -400.0], [0.0, 0.0], [0.3, 500.0], [1.0, 900.0]]
[[model.nonsmooth]]
name = "bw"
kind = "bouc-wen"
between = ["z", "zu"]
k = 5000.0
alpha = 0.3
n = 1.5
[target]
force = [{ kind = "random", amplitude = 3000.0, band = [0.0, 20.0] }]
[identification]
signal = "pulse"
amplitude = 1000.0
"#;

#[test]
fn a_scenario_with_every_kind_of_element_runs_and_its_run_directory_reruns_to_the_same_drive() {
    let d = tmp("ns-custom");
    let f = d.join("custom.toml");
    std::fs::write(&f, CUSTOM).unwrap();
    let o = output(&["validate", f.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let j = solo(&["--config", f.to_str().unwrap()], &d.join("a"));
    assert_eq!(j["error_pct"].as_array().unwrap().len(), 2);
    let resolved = std::fs::read_to_string(d.join("a").join("scenario.toml")).unwrap();
    for key in ["kind = \"bump-stop\"", "kind = \"damper\"", "kind = \"bouc-wen\"", "table = ", "gap_rebound = 0.03"] {
        assert!(resolved.contains(key), "{key} missing from the resolved scenario: {resolved}");
    }
    let again = solo(&["--config", d.join("a").join("scenario.toml").to_str().unwrap()], &d.join("b"));
    assert_eq!(j["drive_digest"], again["drive_digest"]);
}

#[test]
fn bad_non_smooth_values_exit_2_naming_the_key() {
    let d = tmp("ns-bad");
    let base = "name=\"b\"\ndt=0.005\nsamples=1000\n[model]\npreset=\"quarter-car\"\n";
    let write = |name: &str, element: &str| {
        let p = d.join(name);
        std::fs::write(&p, format!("{base}[[model.nonsmooth]]\nname=\"e\"\n{element}\n")).unwrap();
        p.to_str().unwrap().to_string()
    };
    let good = write("good.toml", "kind=\"bump-stop\"\nbetween=[\"z\",\"zu\"]\nk=4.0e5\ngap_compression=0.015");
    let o = output(&["validate", &good]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    for (file, element, key) in [
        (
            "k.toml",
            "kind=\"bump-stop\"\nbetween=[\"z\",\"zu\"]\nk=-4.0e5\ngap_compression=0.015",
            "model.nonsmooth[0].k",
        ),
        (
            "gap.toml",
            "kind=\"bump-stop\"\nbetween=[\"z\",\"zu\"]\nk=4.0e5\ngap_compression=-0.015",
            "model.nonsmooth[0].gap_compression",
        ),
        ("nan.toml", "kind=\"contact\"\nbetween=[\"zu\"]\nk=nan", "model.nonsmooth[0].k"),
        (
            "table.toml",
            "kind=\"damper\"\nbetween=[\"z\",\"zu\"]\ntable=[[0.0,0.0],[1.0,900.0],[0.5,1000.0]]",
            "model.nonsmooth[0].table",
        ),
        ("dof.toml", "kind=\"contact\"\nbetween=[\"wheel\"]\nk=3.2e5", "model.nonsmooth[0].between"),
        ("stray.toml", "kind=\"contact\"\nbetween=[\"zu\"]\nk=3.2e5\nalpha=0.5", "model.nonsmooth[0].alpha"),
        ("unknown.toml", "kind=\"contact\"\nbetween=[\"zu\"]\nk=3.2e5\nstiffness=1.0", "stiffness"),
    ] {
        let f = write(file, element);
        expect_bad(&output(&["validate", &f]), &[&f, key]);
        expect_bad(
            &output(&["solo", "--config", &f, "--json", "--quiet", "--out", d.join(file).to_str().unwrap()]),
            &[key],
        );
    }
    // a preset parameter of the non-smooth quarter car
    expect_bad(
        &output(&[
            "solo",
            "--scenario",
            "quarter-car-ns",
            "--set",
            "model.params.gb=-0.01",
            "--quiet",
            "--out",
            d.join("param").to_str().unwrap(),
        ]),
        &["model.params.gb"],
    );
}
