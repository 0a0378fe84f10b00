//! Drives that are safe to send (issue 23), end to end through the `rigloop` binary: the
//! summaries say what the final drive asks of the rig (peak and RMS per input) and whether a
//! drive limit guarded it; a campaign that did not converge marks its `drive.drv` as such, in
//! the file's header and in the summary; the stagnation stop ends a campaign that no longer
//! improves and says so; per-channel tolerances decide convergence; the new keys are checked
//! like every other.

use rigloop_formats::rpc3::{read_rpc3, read_rpc3_header};
use std::path::Path;

mod support;
use support::{default_ipc_root, expect_bad, leftovers, output, rigloop, run_id, solo, solo_output, tmp};

/// This file's tag in the run ids of its `rigloop run`s.
const RUN_ID_TAG: u16 = 0x5afe;

/// The `RIGLOOP_STATUS` record of a run directory's `drive.drv`, if any.
fn drive_status(dir: &Path) -> Option<String> {
    let header = read_rpc3_header(&dir.join("drive.drv")).unwrap();
    let found: Vec<&(String, String)> = header.iter().filter(|(k, _)| k == "RIGLOOP_STATUS").collect();
    assert!(found.len() <= 1, "{found:?}");
    found.first().map(|(_, v)| v.clone())
}

/// The text summary (`solo` without `--json`) of `args` in `out`.
fn solo_text(args: &[&str], out: &Path) -> String {
    let mut a = vec!["solo", "--quiet", "--out", out.to_str().unwrap()];
    a.extend_from_slice(args);
    let o = output(&a);
    assert!(matches!(o.status.code(), Some(0 | 1)), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8(o.stdout).unwrap()
}

#[test]
fn summaries_give_each_inputs_drive_peak_and_rms_and_say_when_no_limit_guarded_it() {
    let d = tmp("drive-summary");
    let j = solo(&["--scenario", "thesis-4dof-nl"], &d.join("json"));
    assert_eq!(j["status"], "converged");
    // One entry per input, in model order, with the figures of drive.drv itself.
    let drv = read_rpc3(&d.join("json/drive.drv")).unwrap();
    let drive = j["drive"].as_array().unwrap();
    assert_eq!(drive.len(), drv.n_channels());
    assert_eq!(drive.iter().map(|c| c["name"].as_str().unwrap()).collect::<Vec<_>>(), ["fa", "fb"]);
    for (c, entry) in drive.iter().enumerate() {
        assert_eq!(entry["name"], drv.channels[c].name.as_str());
        assert_eq!(entry["unit"], drv.channels[c].unit.as_str());
        let x = &drv.data[c];
        let peak = x.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        let rms = (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt();
        // drive.drv holds 32-bit floats
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-6 * b.abs();
        assert!(close(entry["peak"].as_f64().unwrap(), peak), "{entry} vs {peak}");
        assert!(close(entry["rms"].as_f64().unwrap(), rms), "{entry} vs {rms}");
        assert!(peak > rms && rms > 0.0, "{entry}");
        assert!(entry.get("limit").is_none(), "{entry}");
    }
    // No drive_limit: a warning names the largest peak and its input.
    let top = drive.iter().max_by(|a, b| a["peak"].as_f64().unwrap().total_cmp(&b["peak"].as_f64().unwrap())).unwrap();
    let peak_words = format!("{:.0}", top["peak"].as_f64().unwrap());
    let w: Vec<&str> = j["warnings"].as_array().unwrap().iter().map(|w| w.as_str().unwrap()).collect();
    let unguarded: Vec<&&str> = w.iter().filter(|w| w.contains("no iteration.drive_limit guarded the drive")).collect();
    assert_eq!(unguarded.len(), 1, "{w:?}");
    assert!(unguarded[0].contains(&peak_words) && unguarded[0].contains("'fa'"), "{w:?}");
    // A converged drive is not marked, neither in the header nor by a warning.
    assert_eq!(drive_status(&d.join("json")), None);
    assert!(!w.iter().any(|w| w.contains("did not converge")), "{w:?}");
    // The text says the same: a line per input and the warning.
    let text = solo_text(&["--scenario", "thesis-4dof-nl"], &d.join("text"));
    assert!(text.contains("  drive 'fa': peak ") && text.contains("  drive 'fb': peak "), "{text}");
    assert!(text.contains(", rms ") && text.contains(" N"), "{text}");
    assert!(text.contains("  warning: no iteration.drive_limit guarded the drive: its peak is "), "{text}");
    // With a limit: no such warning, and each input's limit beside its peak.
    let limited = ["--scenario", "thesis-4dof-nl", "--set", "iteration.drive_limit=[1.0e6, 2.0e6]"];
    let j = solo(&limited, &d.join("limited"));
    let w = j["warnings"].as_array().unwrap();
    assert!(!w.iter().any(|w| w.as_str().unwrap().contains("drive_limit")), "{w:?}");
    assert_eq!(j["drive"][0]["limit"], 1.0e6);
    assert_eq!(j["drive"][1]["limit"], 2.0e6);
    let text = solo_text(&limited, &d.join("limited-text"));
    assert!(text.contains("(limit 1000000 N)") && text.contains("(limit 2000000 N)"), "{text}");
    assert!(!text.contains("warning:"), "{text}");
    // summary.json is the --json object.
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("limited/summary.json")).unwrap()).unwrap();
    assert_eq!(file["drive"], j["drive"]);
}

#[test]
fn a_campaign_that_did_not_converge_marks_its_drive() {
    let d = tmp("drive-status");
    let warning = |status: &str| {
        format!(
            "drive.drv is the best drive of a campaign that did not converge (status {status}); check it before you play it"
        )
    };
    // The cycle budget ends first: max-iterations.
    let short = ["--scenario", "thesis-2dof-lin", "--set", "iteration.max_iterations=2"];
    let (o, j) = solo_output(&short, &d.join("max"));
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(j["status"], "max-iterations");
    assert_eq!(drive_status(&d.join("max")).as_deref(), Some("max-iterations"));
    assert!(j["warnings"].as_array().unwrap().iter().any(|w| w.as_str().unwrap() == warning("max-iterations")), "{j}");
    let text = solo_text(&short, &d.join("max-text"));
    assert!(text.contains(&format!("  warning: {}", warning("max-iterations"))), "{text}");
    // The drive limit aborts it: aborted.
    let j = solo(&["--scenario", "thesis-2dof-lin", "--set", "iteration.drive_limit=[6000.0]"], &d.join("aborted"));
    assert_eq!(j["status"], "aborted");
    assert_eq!(drive_status(&d.join("aborted")).as_deref(), Some("aborted"));
    assert!(j["warnings"].as_array().unwrap().iter().any(|w| w.as_str().unwrap() == warning("aborted")), "{j}");
    // The file is still an ordinary drive file under its usual name, and its samples are the
    // drive of the digest.
    let drv = read_rpc3(&d.join("aborted/drive.drv")).unwrap();
    assert_eq!(drv.n_channels(), 1);
    assert_eq!(drv.samples(), 1000);
    // Converged: no mark.
    let j = solo(&["--scenario", "thesis-2dof-lin"], &d.join("converged"));
    assert_eq!(j["status"], "converged");
    assert_eq!(drive_status(&d.join("converged")), None);
}

/// The linear quarter car on the noise floor of a 12 dB target: the plain fixed-FRF law stops
/// improving at about 11.7 %.
const NOISY: [&str; 6] =
    ["--scenario", "thesis-2dof-lin", "--set", "target.noise={snr_db=12.0}", "--set", "iteration.law=fixed-frf"];

#[test]
fn the_stagnation_stop_ends_a_campaign_on_its_noise_floor_and_says_why() {
    let d = tmp("stagnation");
    let plain = solo(&NOISY, &d.join("plain"));
    assert_eq!(plain["status"], "max-iterations");
    assert!(plain.get("reason").is_none(), "{plain}");
    let budget = plain["iterations"].as_u64().unwrap();
    let mut args = NOISY.to_vec();
    args.extend(["--set", "iteration.stagnation_cycles=5"]);
    let (o, j) = solo_output(&args, &d.join("stagnated"));
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(j["status"], "max-iterations");
    assert_eq!(j["reason"], "the error stagnated: within 1 % for 5 cycles");
    let n = j["iterations"].as_u64().unwrap();
    assert!((5..budget / 2).contains(&n), "{n} of {budget}");
    assert_eq!(j["history"].as_array().unwrap()[..], plain["history"].as_array().unwrap()[..n as usize]);
    let text = solo_text(&args, &d.join("text"));
    assert!(text.contains("  stopped: the error stagnated: within 1 % for 5 cycles"), "{text}");
    // Another margin is named as given.
    let mut args = NOISY.to_vec();
    args.extend(["--set", "iteration.stagnation_cycles=3", "--set", "iteration.stagnation_margin_pct=2.5"]);
    let j = solo(&args, &d.join("margin"));
    assert_eq!(j["reason"], "the error stagnated: within 2.5 % for 3 cycles");
    // The resolved scenario keeps the keys, so it reruns to the same drive.
    let toml = std::fs::read_to_string(d.join("margin/scenario.toml")).unwrap();
    assert!(toml.contains("stagnation_cycles = 3") && toml.contains("stagnation_margin_pct = 2.5"), "{toml}");
    let again = solo(&["--config", d.join("margin/scenario.toml").to_str().unwrap()], &d.join("again"));
    assert_eq!(again["drive_digest"], j["drive_digest"]);
}

#[test]
fn bad_stagnation_keys_exit_2_naming_the_key() {
    for (set, key) in [
        (vec!["iteration.stagnation_cycles=1"], "iteration.stagnation_cycles"),
        (vec!["iteration.stagnation_cycles=\"five\""], "iteration.stagnation_cycles"),
        (
            vec!["iteration.stagnation_cycles=4", "iteration.stagnation_margin_pct=-0.5"],
            "iteration.stagnation_margin_pct",
        ),
        (vec!["iteration.stagnation_margin_pct=2.0"], "iteration.stagnation_margin_pct"),
    ] {
        let mut args = vec!["solo", "--quiet", "--scenario", "thesis-2dof-lin"];
        for s in &set {
            args.extend(["--set", s]);
        }
        let o = output(&args);
        expect_bad(&o, &[key]);
        let o = output(&[&args[..], &["--json"]].concat());
        assert_eq!(o.status.code(), Some(2));
        let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert!(j["message"].as_str().unwrap().contains(key), "{j}");
    }
}

#[test]
fn channel_tolerances_reach_the_summary_and_a_wrong_count_exits_2() {
    let d = tmp("channel-tolerance");
    let plain = solo(&["--scenario", "thesis-2dof-lin"], &d.join("plain"));
    assert!(plain.get("channel_tolerance_pct").is_none(), "{plain}");
    // Looser than the scenario's tolerance on both channels: converged, in fewer cycles, with
    // every channel within its own tolerance.
    let loose = ["--scenario", "thesis-2dof-lin", "--set", "iteration.channel_tolerance_pct=[5.0, 4.0]"];
    let j = solo(&loose, &d.join("loose"));
    assert_eq!(j["status"], "converged");
    assert_eq!(j["channel_tolerance_pct"], serde_json::json!([5.0, 4.0]));
    assert!(j["iterations"].as_u64() < plain["iterations"].as_u64(), "{} vs {}", j["iterations"], plain["iterations"]);
    let e: Vec<f64> = j["error_pct"].as_array().unwrap().iter().map(|e| e.as_f64().unwrap()).collect();
    assert!(e[0] <= 5.0 && e[1] <= 4.0, "{e:?}");
    let text = solo_text(&loose, &d.join("text"));
    assert!(text.lines().next().unwrap().contains("(channel tolerances [5, 4] %, united)"), "{text}");
    // One per output, or exit 2 naming the key.
    for bad in ["iteration.channel_tolerance_pct=[1.0]", "iteration.channel_tolerance_pct=[1.0, -1.0]"] {
        let o = output(&["solo", "--quiet", "--scenario", "thesis-2dof-lin", "--set", bad]);
        expect_bad(&o, &["iteration.channel_tolerance_pct"]);
    }
}

#[test]
fn run_reports_the_drive_and_marks_it_as_solo_does() {
    let d = tmp("run-drive");
    let args = ["--scenario", "thesis-2dof-lin", "--set", "iteration.max_iterations=2"];
    let solo_j = solo(&args, &d.join("solo"));
    let id = run_id(RUN_ID_TAG);
    let out = d.join("run");
    let o = std::process::Command::new(rigloop())
        .args(["run", "--json", "--quiet", "--wait", "event", "--run-id", &format!("{id:016x}"), "--out"])
        .arg(&out)
        .args(args)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(leftovers(id, &default_ipc_root()), Vec::<String>::new());
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!((&j["status"], j["processes"].as_u64()), (&serde_json::json!("max-iterations"), Some(3)));
    assert_eq!(j["drive_digest"], solo_j["drive_digest"]);
    assert_eq!(j["drive"], solo_j["drive"]);
    assert_eq!(j["warnings"], solo_j["warnings"]);
    assert_eq!(drive_status(&out).as_deref(), Some("max-iterations"));
}

#[test]
fn a_tapered_drive_starts_and_ends_at_rest_and_loses_the_inverses_end_spike() {
    let d = tmp("taper");
    let plain = solo(&["--scenario", "thesis-4dof-nl"], &d.join("plain"));
    let tapered = solo(&["--scenario", "thesis-4dof-nl", "--set", "iteration.taper_s=0.2"], &d.join("tapered"));
    // the untapered drive ends with a spike several times the true force's peak
    let ratio = |j: &serde_json::Value| -> f64 {
        j["drive_peak_ratio"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).fold(0.0, f64::max)
    };
    assert!(ratio(&plain) > 2.0, "{plain}");
    assert!(ratio(&tapered) < 1.1, "the taper left a spike: {tapered}");
    // ... and the tapered one is nearer the true force, although its response error is larger
    let force = |j: &serde_json::Value| -> f64 {
        j["force_error_pct"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).fold(0.0, f64::max)
    };
    assert!(force(&tapered) < force(&plain), "plain {plain}\ntapered {tapered}");
    // every input starts and ends at exactly zero, and is faded over 0.2 s = 20 samples
    let drv = read_rpc3(&d.join("tapered/drive.drv")).unwrap();
    for ch in &drv.data {
        let n = ch.len();
        assert_eq!((ch[0], ch[n - 1]), (0.0, 0.0));
        assert!(ch[1].abs() < ch[..40].iter().fold(0.0_f64, |m, x| m.max(x.abs())), "no fade-in");
    }
    // the weights: 0 at the ends, 1 in the middle, symmetric, rising
    let w = rigloop_estimator::taper_weights(100, 0.01, 0.2);
    assert_eq!((w[0], w[99], w[20], w[50], w[79]), (0.0, 0.0, 1.0, 1.0, 1.0));
    assert!(w[..20].windows(2).all(|p| p[0] < p[1]) && (0..100).all(|i| w[i] == w[99 - i]));
    // periodic cycles have no ends, and a taper longer than half the cycle does not fit
    let o = output(&[
        "solo",
        "--scenario",
        "thesis-1dof-lin-cosine",
        "--set",
        "iteration.taper_s=0.2",
        "--out",
        d.join("p").to_str().unwrap(),
    ]);
    expect_bad(&o, &["iteration.taper_s", "transient cycles only"]);
    let o = output(&[
        "solo",
        "--scenario",
        "thesis-4dof-nl",
        "--set",
        "iteration.taper_s=1e6",
        "--out",
        d.join("q").to_str().unwrap(),
    ]);
    expect_bad(&o, &["iteration.taper_s", "does not fit"]);
}

#[test]
fn clipping_to_the_drive_limit_goes_on_where_reducing_the_gain_aborts() {
    let d = tmp("clip");
    let limit = ["--scenario", "thesis-4dof-nl", "--set", "iteration.drive_limit=[20000.0, 20000.0]"];
    let reduced = solo(&limit, &d.join("reduce"));
    assert_eq!(reduced["status"], "aborted", "{reduced}");
    let mut args = limit.to_vec();
    args.extend(["--set", "iteration.limit_action=\"clip\""]);
    let clipped = solo(&args, &d.join("clip"));
    assert_ne!(clipped["status"], "aborted", "{clipped}");
    assert!(clipped["abort"].is_null());
    // the drive never leaves the limit, and the summary counts what sits at it
    let drv = read_rpc3(&d.join("clip/drive.drv")).unwrap();
    for ch in &drv.data {
        assert!(ch.iter().all(|x| x.abs() <= 20000.0 * (1.0 + 1e-6)), "a sample beyond the limit");
    }
    for entry in clipped["drive"].as_array().unwrap() {
        assert_eq!(entry["limit"], 20000.0);
        assert!(entry["clipped"].is_u64(), "{entry}");
    }
    // the key needs a limit, and names its values
    let o = output(&[
        "solo",
        "--scenario",
        "thesis-4dof-nl",
        "--set",
        "iteration.limit_action=\"clip\"",
        "--out",
        d.join("x").to_str().unwrap(),
    ]);
    expect_bad(&o, &["iteration.limit_action", "drive_limit"]);
    let mut bad = limit.to_vec();
    bad.extend(["--set", "iteration.limit_action=\"chop\"", "--out"]);
    let y = d.join("y");
    bad.push(y.to_str().unwrap());
    let mut a = vec!["solo"];
    a.extend(bad);
    expect_bad(&output(&a), &["iteration.limit_action"]);
    // a limit the identification breaks is refused with readable numbers
    let o = output(&[
        "solo",
        "--scenario",
        "thesis-2dof-lin",
        "--set",
        "iteration.drive_limit=[1.0]",
        "--out",
        d.join("z").to_str().unwrap(),
    ]);
    let err = expect_bad(&o, &["iteration.drive_limit"]);
    assert!(err.contains("driven to 1050 at"), "{err}");
}
