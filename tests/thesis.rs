//! `rigloop thesis` shows every thesis case under the thesis' law and under the product default,
//! each row played the way its thesis result implies; `rigloop run`/`solo` without a scenario
//! run the default case under the product default, the thesis' own loop one flag away.

mod support;
use support::{json, output, solo, stderr, tmp};

#[test]
fn every_row_has_the_thesis_the_thesis_law_and_the_product_default() {
    let o = output(&["thesis", "--json", "--quiet"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let j = json(&o);
    let rows = j["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 14);
    let row = |name: &str| rows.iter().find(|r| r["scenario"] == name).unwrap_or_else(|| panic!("{name} missing"));
    for r in rows {
        let name = r["scenario"].as_str().unwrap();
        let p = &r["product"];
        assert_eq!(p["law"], "auto", "{name}: the product default asks for auto");
        for key in ["iterations", "error_pct", "united_error_pct", "status", "converged", "force_error_pct"] {
            assert!(!p[key].is_null(), "{name}: product.{key} missing: {p}");
        }
        assert!(r["drive_peak_ratio"].is_array(), "{name}: the thesis-law drive peak ratio is missing");
        // a declared structure on the 1-DOF rows only, and it runs the restoring-force fit
        let one_dof = name.starts_with("thesis-1dof");
        assert_eq!(p["structure"].is_string(), one_dof, "{name}: {p}");
        if one_dof {
            assert_eq!(p["law_ran"], "restoring-force", "{name}");
        }
    }
    // The cubic 1-DOF rows play from rest: under the product default, with the structure
    // declared, each converges within the thesis' tolerance in no more cycles than the thesis.
    for name in ["thesis-1dof-nl-random", "thesis-1dof-nl-chirp", "thesis-1dof-nl-cosine"] {
        let r = row(name);
        let p = &r["product"];
        assert_eq!(p["status"], "converged", "{name}: {p}");
        assert!(p["iterations"].as_u64().unwrap() <= r["thesis_iterations"].as_u64().unwrap(), "{name}: {p}");
        assert!(p["united_error_pct"].as_f64().unwrap() <= 10.0, "{name}: {p}");
    }
    // where the drive is a rig's: the cubic random row's drive is within 10 % of the true force
    // at a peak of at most 1.2 times the true force's
    let p = &row("thesis-1dof-nl-random")["product"];
    assert!(p["force_error_pct"][0].as_f64().unwrap() < 10.0, "{p}");
    assert!(p["drive_peak_ratio"][0].as_f64().unwrap() <= 1.2, "{p}");
    // the linear rows keep the thesis' one iteration under its own law (periodic play)
    for name in ["thesis-1dof-lin-random", "thesis-1dof-lin-chirp", "thesis-1dof-lin-cosine"] {
        let r = row(name);
        assert_eq!((r["status"].as_str(), r["iterations"].as_u64()), (Some("converged"), Some(1)), "{name}");
    }
}

#[test]
fn the_periodic_cubic_row_is_its_own_scenario_and_stays_out_of_reach() {
    let d = tmp("thesis-periodic");
    let periodic = solo(&["--scenario", "sdof-cubic-random-periodic"], &d.join("periodic"));
    let from_rest = solo(&["--scenario", "thesis-1dof-nl-random"], &d.join("rest"));
    assert_ne!(periodic["drive_digest"], from_rest["drive_digest"]);
    // no periodic drive reaches the target: the thesis law diverges, and so does the product
    // default with the structure declared
    assert_eq!(periodic["status"], "diverged", "{periodic}");
    let product = solo(
        &[
            "--scenario",
            "sdof-cubic-random-periodic",
            "--unset",
            "iteration.law",
            "--unset",
            "iteration.gain",
            "--set",
            "iteration.structure=\"sdof-cubic\"",
        ],
        &d.join("product"),
    );
    assert_ne!(product["status"], "converged", "{product}");
}

#[test]
fn the_default_job_runs_the_product_default_and_the_thesis_loop_is_one_flag_away() {
    let d = tmp("thesis-default");
    let default = solo(&[], &d.join("default"));
    assert_eq!(default["scenario"], "thesis-4dof-nl");
    assert_eq!(default["law"], "auto", "{default}");
    assert_eq!(default["status"], "converged");
    // the drive the product default sends: close to the true force, no taller than it
    for e in default["force_error_pct"].as_array().unwrap() {
        assert!(e.as_f64().unwrap() < 3.0, "{default}");
    }
    for p in default["drive_peak_ratio"].as_array().unwrap() {
        assert!(p.as_f64().unwrap() <= 1.2, "{default}");
    }
    // where the drive's error lies: per input, bands whose squares add up to its force error
    let bands = default["force_error_bands"].as_array().expect("force_error_bands");
    assert_eq!(bands.len(), 2);
    for (input, f) in bands.iter().zip(default["force_error_pct"].as_array().unwrap()) {
        let sum: f64 =
            input["bands"].as_array().unwrap().iter().map(|b| b["error_pct"].as_f64().unwrap().powi(2)).sum();
        let f = f.as_f64().unwrap();
        assert!((sum.sqrt() - f).abs() < 1e-6 * f, "{input} vs {f}");
        let share: f64 =
            input["bands"].as_array().unwrap().iter().map(|b| b["force_energy_pct"].as_f64().unwrap()).sum();
        assert!((share - 100.0).abs() < 1e-6, "{input}");
    }
    let thesis = solo(&["--scenario", "thesis-4dof-nl"], &d.join("thesis"));
    assert_eq!(thesis["law"], "fixed-frf", "{thesis}");
    assert_ne!(thesis["drive_digest"], default["drive_digest"]);
    // the user's own overrides still apply over the product default
    let own = solo(&["--set", "iteration.law=\"fixed-frf\"", "--set", "iteration.gain=1.0"], &d.join("own"));
    assert_eq!(own["law"], "fixed-frf", "{own}");
    // and the text summary names the law, the force error, the peak ratio and the rig time
    let out = d.join("text");
    let o = output(&["solo", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    for needle in ["law auto", "drive against the true force", "x the true force's", "rig time:"] {
        assert!(text.contains(needle), "{needle:?} not in the summary:\n{text}");
    }
}

/// Under 12 dB of target noise the product default leaves the lines under the noise undriven:
/// the summary says that most of the drive's error is the force above 10 Hz.
#[test]
fn the_summary_says_which_band_of_the_force_a_noisy_target_leaves_unrecovered() {
    let j = solo(
        &["--scenario", "thesis-2dof-nl-snr12", "--unset", "iteration.law", "--unset", "iteration.gain"],
        &tmp("thesis-bands-snr12"),
    );
    let bands = j["force_error_bands"][0]["bands"].as_array().unwrap();
    let above_10: f64 = bands
        .iter()
        .filter(|b| b["band_hz"][0].as_f64().unwrap() >= 10.0)
        .map(|b| b["error_pct"].as_f64().unwrap().powi(2))
        .sum();
    let all: f64 = bands.iter().map(|b| b["error_pct"].as_f64().unwrap().powi(2)).sum();
    assert!(above_10 > 0.9 * all, "{bands:?}");
}
