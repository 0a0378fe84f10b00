//! Nothing a user touches may mislead: channel mapping of measured targets, drive limits, run
//! directories, overrides and the smaller promises of `docs/cli.md`, each checked end to end
//! through the `rigloop` binary. Every test here fails on a build that silently does the wrong
//! thing (falls back to order, plays over a limit, mixes runs, drops an override).

use std::path::{Path, PathBuf};
use std::time::Duration;

mod support;
use support::{
    bin, children, cmdline, expect_bad, json, output, output_in, shm_of, signal, solo, stderr, swap_channel_columns,
    tmp, wait_for, wait_for_some,
};

/// A measured quarter-car target as CSV with a time column and the given header names for the
/// two outputs (z, zu), written from a simulated campaign's target.
fn quarter_car_csv(dir: &Path, file: &str, names: [&str; 2], time: bool) -> PathBuf {
    let src = dir.join("src");
    if !src.join("target.rsp").exists() {
        solo(&["--scenario", "thesis-2dof-lin"], &src);
    }
    let csv = dir.join("src.csv");
    if !csv.exists() {
        let c = output(&["convert", src.join("target.rsp").to_str().unwrap(), csv.to_str().unwrap()]);
        assert!(c.status.success(), "{}", stderr(&c));
    }
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    assert_eq!(header.split(',').count(), 3, "{header}");
    let mut out =
        if time { format!("time,{},{}\n", names[0], names[1]) } else { format!("{},{}\n", names[0], names[1]) };
    for l in lines {
        let c: Vec<&str> = l.split(',').collect();
        out += &if time { format!("{},{},{}\n", c[0], c[1], c[2]) } else { format!("{},{}\n", c[1], c[2]) };
    }
    let p = dir.join(file);
    std::fs::write(&p, out).unwrap();
    p
}

#[test]
fn channel_mapping_by_name_by_order_or_refused() {
    let d = tmp("mapping");
    // By name: the digest of a correctly named file.
    let named = quarter_car_csv(&d, "named.csv", ["z", "zu"], true);
    let a = solo(&["--scenario", "thesis-2dof-lin", "--target", named.to_str().unwrap()], &d.join("a"));
    assert_eq!(a["target_channels"]["mapped_by"], "name");
    assert_eq!(a["target_channels"]["columns"], serde_json::json!(["z", "zu"]));
    // The case: one column names another output, one names none. Refused, naming the
    // file, its columns and the outputs (it used to become the target of `z` by order).
    let partial = quarter_car_csv(&d, "partial.csv", ["zu", "z_body"], true);
    let o = output(&["solo", "--quiet", "--scenario", "thesis-2dof-lin", "--target", partial.to_str().unwrap()]);
    expect_bad(&o, &["partial.csv", "'zu', 'z_body'", "'z', 'zu'"]);
    // No column names an output: by order, which here is the right order, so the same drive.
    let anon = quarter_car_csv(&d, "anon.csv", ["a", "b"], true);
    let o = output(
        &["solo", "--json", "--scenario", "thesis-2dof-lin", "--target", anon.to_str().unwrap(), "--out"]
            .iter()
            .copied()
            .chain([d.join("b").to_str().unwrap()])
            .collect::<Vec<_>>(),
    );
    let b = json(&o);
    assert_eq!(b["target_channels"]["mapped_by"], "order");
    assert_eq!(a["drive_digest"], b["drive_digest"]);
    // The mapping is printed (not --quiet).
    assert!(stderr(&o).contains("target channels by order: z <- 'a', zu <- 'b'"), "{}", stderr(&o));
    // Columns in another order are matched by name: the same drive again.
    let text = std::fs::read_to_string(&named).unwrap();
    let sw = d.join("swapped.csv");
    std::fs::write(&sw, swap_channel_columns(&text)).unwrap();
    let c = solo(&["--scenario", "thesis-2dof-lin", "--target", sw.to_str().unwrap()], &d.join("c"));
    assert_eq!(c["target_channels"]["columns"], serde_json::json!(["z", "zu"]));
    assert_eq!(a["drive_digest"], c["drive_digest"]);
    // Three columns for two outputs, none named: refused (a count mismatch).
    let three: String = text.lines().skip(1).map(|l| format!("{l},0.0\n")).collect();
    let three_p = d.join("three.csv");
    std::fs::write(&three_p, format!("time,p,q,r\n{three}")).unwrap();
    let o = output(&["solo", "--quiet", "--scenario", "thesis-2dof-lin", "--target", three_p.to_str().unwrap()]);
    expect_bad(&o, &["three.csv", "3 channels for 2"]);
}

#[test]
fn measured_target_samples_dt_and_noise_are_applied_or_named() {
    let d = tmp("samples");
    let named = quarter_car_csv(&d, "named.csv", ["z", "zu"], true);
    let t = named.to_str().unwrap();
    // More samples than the file holds: refused.
    let o = output(&["solo", "--quiet", "--scenario", "thesis-2dof-lin", "--target", t, "--set", "samples=5000"]);
    expect_bad(&o, &["samples", "5000", "named.csv"]);
    // Fewer: applied (it used to be discarded by --target), with a warning in text and JSON.
    let o = output(&[
        "solo",
        "--json",
        "--quiet",
        "--scenario",
        "thesis-2dof-lin",
        "--target",
        t,
        "--set",
        "samples=500",
        "--out",
        d.join("half").to_str().unwrap(),
    ]);
    let j = json(&o);
    let w = j["warnings"].as_array().unwrap();
    assert!(w.iter().any(|w| w.as_str().unwrap().contains("first 500 of the 1000 samples")), "{w:?}");
    assert!(stderr(&o).contains("warning: samples = 500"), "{}", stderr(&o));
    let resolved = std::fs::read_to_string(d.join("half/scenario.toml")).unwrap();
    assert!(resolved.contains("samples = 500"), "{resolved}");
    // Noise is not added to a measured target: said, not silently dropped.
    let j = solo(
        &["--scenario", "thesis-2dof-nl-snr12", "--target", t, "--set", "iteration.max_iterations=2"],
        &d.join("noise"),
    );
    assert!(j["warnings"].as_array().unwrap().iter().any(|w| w.as_str().unwrap().contains("target.noise")), "{j}");
    // A CSV without a time column takes --dt on solo (it was not accepted there).
    let no_time = quarter_car_csv(&d, "no_time.csv", ["z", "zu"], false);
    let o = output(&["solo", "--quiet", "--scenario", "thesis-2dof-lin", "--target", no_time.to_str().unwrap()]);
    expect_bad(&o, &["no_time.csv", "--dt"]);
    let j =
        solo(&["--scenario", "thesis-2dof-lin", "--target", no_time.to_str().unwrap(), "--dt", "0.01"], &d.join("dt"));
    let named_run = solo(&["--scenario", "thesis-2dof-lin", "--target", t], &d.join("named"));
    assert_eq!(j["drive_digest"], named_run["drive_digest"]);
    // --dt that disagrees with a file's time column, or with no file target at all: refused.
    let o = output(&["solo", "--quiet", "--scenario", "thesis-2dof-lin", "--target", t, "--dt", "0.02"]);
    expect_bad(&o, &["named.csv", "0.02"]);
    let o = output(&["solo", "--quiet", "--scenario", "thesis-2dof-lin", "--dt", "0.01"]);
    expect_bad(&o, &["--dt"]);
    // Nothing was asked that was not applied: no warning but the one every campaign without
    // an iteration.drive_limit gets (issue 23).
    let w = named_run["warnings"].as_array().unwrap();
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(w[0].as_str().unwrap().starts_with("no iteration.drive_limit guarded the drive"), "{w:?}");
}

/// Text-mode `solo` of thesis-2dof-lin with the one input's drive limit `limit`.
fn limited_solo(limit: &str, out: &Path) -> std::process::Output {
    let set = format!("iteration.drive_limit=[{limit}]");
    output(&["solo", "--quiet", "--scenario", "thesis-2dof-lin", "--set", &set, "--out", out.to_str().unwrap()])
}

#[test]
fn drive_limits_are_checked_before_anything_plays_and_aborts_say_why() {
    let d = tmp("limit");
    // Identification (a 1000 N chirp plus its DC offset) over a 1 N limit: refused up front,
    // naming the input, amplitude and limit; no run directory is written.
    let out = d.join("never");
    let o = limited_solo("1.0", &out);
    expect_bad(&o, &["iteration.drive_limit", "input 'f'", "identification.amplitude = 1000", "limit 1"]);
    assert!(!out.exists(), "nothing may be written for a refused campaign");
    // A limit under the force's peak but over identification: the campaign aborts and says
    // which input, sample, peak and limit, in JSON and in text.
    let j = solo(&["--scenario", "thesis-2dof-lin", "--set", "iteration.drive_limit=[6000.0]"], &d.join("json"));
    assert_eq!(j["status"], "aborted");
    let a = &j["abort"];
    assert_eq!(a["input"], "f");
    assert_eq!(a["limit"], 6000.0);
    assert!(a["peak"].as_f64().unwrap().abs() > 6000.0, "{a}");
    assert!(a["sample"].as_u64().unwrap() < 1000 && a["gain"].as_f64().unwrap() > 0.0, "{a}");
    let o = limited_solo("6000.0", &d.join("text"));
    assert_eq!(o.status.code(), Some(1));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("aborted by the drive limit: input 'f'") && text.contains("(limit 6000)"), "{text}");
    // A converged campaign has no abort object.
    let j = solo(&["--scenario", "thesis-2dof-lin"], &d.join("ok"));
    assert!(j.get("abort").is_none(), "{j}");
}

#[test]
fn out_directory_is_never_mixed_with_another_run() {
    let d = tmp("out");
    let out = d.join("run");
    let first = solo(&["--scenario", "thesis-2dof-lin"], &out);
    // A leftover of another run that this one would not overwrite.
    std::fs::create_dir_all(out.join("histograms")).unwrap();
    std::fs::write(out.join("histograms/drive_latency.hgrm"), "stale").unwrap();
    let o = output(&["solo", "--quiet", "--scenario", "thesis-4dof-lin", "--out", out.to_str().unwrap()]);
    expect_bad(&o, &[out.to_str().unwrap(), "not empty", "--force"]);
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(summary.contains(first["drive_digest"].as_str().unwrap()), "a refused run must not touch the directory");
    // --force empties it first: nothing of the earlier run survives.
    let o = output(&[
        "solo",
        "--json",
        "--quiet",
        "--force",
        "--scenario",
        "thesis-4dof-lin",
        "--out",
        out.to_str().unwrap(),
    ]);
    let j = json(&o);
    assert_eq!(j["scenario"], "thesis-4dof-lin");
    assert!(!out.join("histograms").exists(), "the old run's histograms survived --force");
    assert!(!out.join("plots/overlay_z.svg").exists(), "the old run's plots survived --force");
    assert!(out.join("plots/overlay_z1.svg").exists());
}

#[test]
fn scenario_names_cannot_escape_and_run_dir_is_absolute() {
    let d = tmp("names");
    for bad in ["\"../../../escaped\"", "\"\"", "\"a/b\"", "\"..\""] {
        let o =
            output_in(Some(&d), &["solo", "--quiet", "--scenario", "thesis-2dof-lin", "--set", &format!("name={bad}")]);
        expect_bad(&o, &["name", "plain file name"]);
    }
    assert!(!d.join("runs").exists() && !d.parent().unwrap().join("escaped").exists());
    // A relative --out from a working directory: run_dir names it absolutely.
    let o = output_in(Some(&d), &["solo", "--json", "--quiet", "--scenario", "thesis-2dof-lin", "--out", "rel/run"]);
    let j = json(&o);
    let run_dir = PathBuf::from(j["run_dir"].as_str().unwrap());
    assert!(run_dir.is_absolute(), "{}", run_dir.display());
    assert_eq!(run_dir.canonicalize().unwrap(), d.join("rel/run").canonicalize().unwrap());
    // The default location too.
    let o = output_in(Some(&d), &["solo", "--json", "--quiet", "--scenario", "thesis-1dof-lin-random"]);
    let run_dir = PathBuf::from(json(&o)["run_dir"].as_str().unwrap().to_string());
    assert!(
        run_dir.is_absolute() && run_dir.starts_with(d.canonicalize().unwrap().join("runs")),
        "{}",
        run_dir.display()
    );
}

#[test]
fn the_runs_scenario_toml_reproduces_a_measured_target_run_from_anywhere() {
    let d = tmp("repro");
    let here = d.join("here");
    let elsewhere = d.join("elsewhere");
    std::fs::create_dir_all(&here).unwrap();
    std::fs::create_dir_all(&elsewhere).unwrap();
    quarter_car_csv(&here, "road.csv", ["z", "zu"], true);
    // The target by a relative path, from `here`.
    let o = output_in(
        Some(&here),
        &["solo", "--json", "--quiet", "--scenario", "thesis-2dof-nl", "--target", "road.csv", "--out", "run"],
    );
    let first = json(&o);
    // From another directory, the run's own scenario.toml gives the same drive.
    let cfg = here.join("run/scenario.toml");
    let o = output_in(
        Some(&elsewhere),
        &["solo", "--json", "--quiet", "--config", cfg.to_str().unwrap(), "--out", "again"],
    );
    assert!(o.status.code().is_some_and(|c| c < 2), "{}", stderr(&o));
    assert_eq!(json(&o)["drive_digest"], first["drive_digest"]);
    // A scenario file's target path relative to the scenario is kept absolute as well.
    let toml = std::fs::read_to_string(&cfg).unwrap();
    let abs = here.join("road.csv");
    assert!(toml.contains(&format!("file = \"{}\"", std::path::absolute(&abs).unwrap().display())), "{toml}");
}

#[test]
fn overrides_apply_in_command_line_order_and_unset_checks_its_key() {
    let d = tmp("order");
    let base = ["--scenario", "thesis-2dof-lin"];
    let with = |extra: &[&str], dir: &str| {
        let mut a: Vec<&str> = base.to_vec();
        a.extend_from_slice(extra);
        solo(&a, &d.join(dir))["drive_digest"].as_str().unwrap().to_string()
    };
    let default = with(&[], "default");
    let set = with(&["--set", "iteration.gain=1.0"], "set");
    assert_ne!(default, set);
    // The later one wins, whichever kind it is (unset used to win always).
    assert_eq!(with(&["--unset", "iteration.gain", "--set", "iteration.gain=1.0"], "unset-set"), set);
    assert_eq!(
        with(&["--set", "iteration.gain=1.0", "--unset", "iteration.gain"], "set-unset"),
        with(&["--unset", "iteration.gain"], "unset")
    );
    // Unknown keys and values given to --unset are refused, as --set refuses them.
    let o = output(&["solo", "--quiet", "--scenario", "thesis-2dof-lin", "--unset", "iteration.nope"]);
    expect_bad(&o, &["--unset iteration.nope", "no such scenario key"]);
    let o = output(&["solo", "--quiet", "--scenario", "thesis-2dof-lin", "--unset", "iteration.gain=0.5"]);
    expect_bad(&o, &["--unset iteration.gain=0.5", "--set"]);
    // A number out of f64's range is named as such, not called a string.
    let o = output(&["solo", "--quiet", "--scenario", "thesis-2dof-lin", "--set", "model.params.ks=1e400"]);
    let e = expect_bad(&o, &["model.params.ks", "out of the range"]);
    assert!(!e.contains("string"), "{e}");
}

#[test]
fn json_failures_print_one_error_object() {
    let o = output(&["solo", "--json", "--quiet", "--scenario", "no-such-case"]);
    assert_eq!(o.status.code(), Some(2));
    let j = json(&o);
    assert_eq!(j["status"], "error");
    assert_eq!(j["exit_code"], 2);
    assert!(j["message"].as_str().unwrap().contains("no-such-case"), "{j}");
    // The sentence is still on stderr.
    assert!(stderr(&o).contains("no-such-case"));
}

#[test]
fn smaller_promises_tolerance_rigid_body_grammar_and_report() {
    let d = tmp("small");
    // tolerance_pct = 0 can never be met in floating point: refused (it ran to `diverged`).
    let o = output(&["solo", "--quiet", "--scenario", "thesis-2dof-lin", "--set", "iteration.tolerance_pct=0.0"]);
    expect_bad(&o, &["iteration.tolerance_pct", "positive"]);
    // A custom model with no element to ground it is a rigid-body mode, not "unstable".
    let free = d.join("free.toml");
    std::fs::write(
        &free,
        "dt=0.01\nsamples=256\n[model]\ndofs=[\"a\",\"b\"]\nmass=[1.0,1.0]\n[[model.element]]\nname=\"s\"\ncoupling=[1.0,-1.0]\nk=100.0\n[[model.input]]\nname=\"f\"\nvector=[1.0,0.0]\n[[model.output]]\nname=\"a\"\nvector=[1.0,0.0]\n",
    )
    .unwrap();
    let e = expect_bad(&output(&["validate", free.to_str().unwrap()]), &["rigid-body mode", "a + "]);
    assert!(!e.contains("unstable"), "{e}");
    // "1 iteration", not "1 iterations".
    let o =
        output(&["solo", "--quiet", "--scenario", "thesis-1dof-lin-random", "--out", d.join("one").to_str().unwrap()]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("converged after 1 iteration (best 1"), "{text}");
    // report on an empty directory: exit 2, and no plots/ created in it.
    let empty = d.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    expect_bad(&output(&["report", empty.to_str().unwrap()]), &["not a run directory"]);
    assert!(!empty.join("plots").exists(), "report created plots/ in a directory that is not a run");
}

#[test]
fn bench_latency_runs_and_sigint_stops_its_pong_and_removes_its_shared_memory() {
    // As a command: the JSON shape of docs/cli.md, iceoryx2 then uds, every round trip counted.
    let o = output(&["bench", "latency", "--sizes", "1KiB", "--iterations", "50", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j = json(&o);
    let rows = j["results"].as_array().unwrap();
    assert_eq!(rows.len(), 2);
    assert_eq!((rows[0]["transport"].as_str(), rows[1]["transport"].as_str()), (Some("iceoryx2"), Some("uds")));
    assert!(rows.iter().all(|r| r["count"] == 50 && r["size_bytes"] == 1024 && r["p50_ns"].as_u64().unwrap() > 0));
    // Interrupted mid-run: the pong child is killed at once and the run's memory removed.
    let mut c = std::process::Command::new(bin())
        .args(["bench", "latency", "--sizes", "1KiB", "--iterations", "1000000000"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let parent = c.id();
    let (pong, run_id) = wait_for_some("the pong process", Duration::from_secs(30), || {
        children(parent).into_iter().find_map(|p| {
            let args = cmdline(p)?;
            let i = args.iter().position(|a| a == "--run-id")?;
            Some((p, u64::from_str_radix(args.get(i + 1)?, 16).ok()?))
        })
    });
    // Wait until the ping-pong is under way (its shared memory exists), then Ctrl-C.
    wait_for("the benchmark's shared memory", Duration::from_secs(30), || !shm_of(run_id).is_empty());
    std::thread::sleep(Duration::from_millis(200));
    signal(parent, libc::SIGINT);
    // Generous: it used to take the pong's 10 s peer timeout and more.
    let status = wait_for_some("bench latency to stop on SIGINT", Duration::from_secs(60), || c.try_wait().unwrap());
    let mut err = String::new();
    std::io::Read::read_to_string(c.stderr.as_mut().unwrap(), &mut err).unwrap();
    assert_eq!(status.code(), Some(3), "{err}");
    assert!(err.contains("interrupted"), "{err}");
    // The pong is gone (reaped by its parent: no /proc entry), and so is its memory.
    assert!(!Path::new(&format!("/proc/{pong}")).exists(), "the pong process outlived the benchmark");
    assert_eq!(shm_of(run_id), Vec::<String>::new(), "shared memory left after SIGINT");
    let root = support::ipc_dir_of(run_id, &support::default_ipc_root());
    assert!(!root.exists(), "{} left after SIGINT", root.display());
}

#[test]
fn thesis_runs_as_a_command_with_a_run_directory_per_case() {
    let d = tmp("thesis");
    let o = output(&["thesis", "--json", "--quiet", "--out", d.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let j = json(&o);
    let rows = j["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 14);
    for r in rows {
        let name = r["scenario"].as_str().unwrap();
        assert!(name.starts_with("thesis-"), "{name}");
        // Each row is the summary of its own run directory.
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join(name).join("summary.json")).unwrap()).unwrap();
        assert_eq!(summary["iterations"], r["iterations"], "{name}");
        assert_eq!(summary["status"], r["status"], "{name}");
        assert_eq!(r["thesis_error_pct"].as_array().map(|a| a.is_empty()), Some(false), "{name}");
    }
}
