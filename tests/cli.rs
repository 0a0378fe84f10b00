//! The command line end to end: scenarios, validate, solo's JSON and run directory, bad input
//! (exit 2, one sentence naming the key), determinism, measured targets, convert and report.

mod support;
use support::{json, output, solo_output as solo, stderr, swap_channel_columns, tmp};

#[test]
fn scenarios_lists_every_thesis_case_and_show_round_trips() {
    let out = output(&["scenarios"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    let names: Vec<&str> = text.lines().filter_map(|l| l.split_whitespace().next()).collect();
    for n in ["thesis-1dof-lin-random", "thesis-2dof-nl-snr12-smallgain", "thesis-4dof-nl", "full-car-nl"] {
        assert!(names.contains(&n), "{n} missing");
    }
    assert_eq!(names.iter().filter(|n| n.starts_with("thesis-")).count(), 14);
    let d = tmp("show");
    for n in names {
        let out = output(&["scenarios", "--show", n]);
        assert!(out.status.success());
        let f = d.join(format!("{n}.toml"));
        std::fs::write(&f, &out.stdout).unwrap();
        let v = output(&["validate", f.to_str().unwrap()]);
        assert!(v.status.success(), "{n}: {}", stderr(&v));
    }
}

#[test]
fn solo_writes_the_contract_json_and_run_directory() {
    let d = tmp("solo");
    let (out, j) = solo(&["--scenario", "thesis-2dof-lin"], &d);
    assert_eq!(out.status.code(), Some(0));
    assert_eq!(j["scenario"], "thesis-2dof-lin");
    assert_eq!(j["status"], "converged");
    assert_eq!(j["processes"], 1);
    assert_eq!(j["criterion"], "united");
    assert_eq!(j["drive_digest"].as_str().unwrap().len(), 64);
    assert_eq!(j["error_pct"].as_array().unwrap().len(), 2);
    assert_eq!(j["history"].as_array().unwrap().len() as u64, j["iterations"].as_u64().unwrap());
    for f in [
        "summary.json",
        "scenario.toml",
        "convergence.csv",
        "frf.csv",
        "target.rsp",
        "drive.drv",
        "response.rsp",
        "plots/convergence.svg",
    ] {
        assert!(d.join(f).exists(), "{f} missing");
    }
    let conv = std::fs::read_to_string(d.join("convergence.csv")).unwrap();
    assert!(conv.starts_with("iteration,channel,error_pct\n1,z,"));
    let frf = std::fs::read_to_string(d.join("frf.csv")).unwrap();
    assert!(frf.starts_with("frequency_hz,output,input,magnitude,phase_deg,coherence\n0,z,f,"));
    // The resolved scenario reruns to the same drive.
    let d2 = tmp("solo-again");
    let (_, j2) = solo(&["--config", d.join("scenario.toml").to_str().unwrap()], &d2);
    assert_eq!(j["drive_digest"], j2["drive_digest"]);
}

#[test]
fn same_scenario_same_digest_and_overrides_change_it() {
    let (_, a) = solo(&["--scenario", "thesis-4dof-nl"], &tmp("d1"));
    let (_, b) = solo(&["--scenario", "thesis-4dof-nl"], &tmp("d2"));
    assert_eq!(a["drive_digest"], b["drive_digest"]);
    let (_, c) = solo(
        &["--scenario", "thesis-4dof-nl", "--set", "iteration.gain=0.8", "--unset", "iteration.first_gain"],
        &tmp("d3"),
    );
    assert_ne!(a["drive_digest"], c["drive_digest"]);
}

/// `rigloop ARGS` must be refused: exit 2 and one sentence naming `names`.
fn expect_bad(args: &[&str], names: &str) {
    support::expect_bad(&output(args), &[names]);
}

#[test]
fn bad_input_exits_2_naming_the_key() {
    let d = tmp("bad");
    let write = |name: &str, text: &str| {
        let p = d.join(name);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };
    let base = "name=\"b\"\ndt=0.01\nsamples=1000\nblock=100\nseed=1\n[model]\npreset=\"quarter-car\"\n";
    let unknown = write("unknown.toml", &format!("{base}[iteration]\ngane=0.5\n"));
    // Each sentence names the file and the full dotted key, as the README promises.
    expect_bad(&["validate", &unknown], &format!("{unknown}: iteration.gane: unknown field"));
    expect_bad(&["solo", "--config", &unknown, "--json"], &format!("{unknown}: iteration.gane"));
    let gain = write("gain.toml", &format!("{base}[iteration]\ngain=-1.0\n"));
    expect_bad(&["validate", &gain], &format!("{gain}: iteration.gain: must be in (0, 2], not -1"));
    let typ = write("type.toml", &format!("{base}[iteration]\ngain=\"fast\"\n"));
    expect_bad(&["validate", &typ], &format!("{typ}: iteration.gain: invalid type"));
    let syntax = write("syntax.toml", "name = \n");
    expect_bad(&["validate", &syntax], &format!("{syntax}: line 1"));
    let dt = write("dt.toml", &base.replace("dt=0.01", "dt=0.05"));
    expect_bad(&["validate", &dt], &format!("{dt}: dt: 0.05 s is too large"));
    let param = write("param.toml", &format!("{base}params = {{ kz = 1.0 }}\n"));
    expect_bad(&["validate", &param], &format!("{param}: model.params.kz"));
    let shape = write(
        "shape.toml",
        "dt=0.01\nsamples=256\n[model]\ndofs=[\"a\",\"b\"]\nmass=[1.0,1.0]\n[[model.element]]\nname=\"s\"\ncoupling=[1.0]\nk=100.0\n[[model.input]]\nname=\"f\"\nvector=[1.0,0.0]\n[[model.output]]\nname=\"a\"\nvector=[1.0,0.0]\n",
    );
    expect_bad(&["validate", &shape], &format!("{shape}: model.element[0].coupling"));
    // Names and units that could not be written into the run's files are refused by validate
    // (they used to fail only after the whole campaign had played).
    let custom = |name: &str, unit: &str| {
        format!(
            "dt=0.01\nsamples=256\n[model]\ndofs=[\"a\"]\nmass=[1.0]\n[[model.element]]\nname=\"s\"\ncoupling=[1.0]\nk=100.0\nc=2.0\n[[model.input]]\nname=\"f\"\nvector=[1.0]\n[[model.output]]\nname={name:?}\nunit={unit:?}\nvector=[1.0]\n"
        )
    };
    let fine = write("fine-names.toml", &custom("Rad Weg/links", "m"));
    assert_eq!(output(&["validate", &fine]).status.code(), Some(0), "a plain name is refused");
    let long = "x".repeat(200);
    for (i, (name, unit, key)) in [
        ("Rad Weg/\u{df}", "m", "model.output[0].name"),
        (long.as_str(), "m", "model.output[0].name"),
        ("a,b", "m", "model.output[0].name"),
        ("z", "[m]", "model.output[0].unit"),
    ]
    .into_iter()
    .enumerate()
    {
        let f = write(&format!("names-{i}.toml"), &custom(name, unit));
        expect_bad(&["validate", &f], &format!("{f}: {key}"));
        expect_bad(&["solo", "--config", &f, "--out", tmp(&format!("names-{i}")).to_str().unwrap()], key);
    }
    // More validation branches, each naming its key.
    for (key, value) in [
        ("samples", "8"),
        ("block", "0"),
        ("settle_cycles", "5000"),
        ("identification.amplitude", "-1.0"),
        ("identification.periods", "0"),
        ("identification.min_coherence", "1.5"),
        ("identification.realisations", "0"),
        ("identification.band", "[30.0, 10.0]"),
        ("iteration.first_gain", "3.0"),
        ("iteration.max_iterations", "0"),
        ("iteration.regularisation", "-1.0"),
        ("target.noise.snr_db", "nan"),
        ("iteration.criterion", "\"best\""),
        ("cycle", "\"sometimes\""),
    ] {
        expect_bad(
            &["solo", "--scenario", "thesis-2dof-lin", "--set", &format!("{key}={value}")],
            &format!("scenario thesis-2dof-lin: {key}:"),
        );
    }
    expect_bad(
        &["solo", "--scenario", "thesis-2dof-lin", "--set", "iteration.drive_limit=[1.0, 2.0]"],
        "iteration.drive_limit",
    );
    expect_bad(&["solo", "--scenario", "thesis-2dof-lin", "--set", "target.force=[]"], "target.force");
    expect_bad(
        &["solo", "--scenario", "thesis-2dof-lin", "--set", "iteration.tolerance_pct=nan"],
        "iteration.tolerance_pct",
    );
    expect_bad(&["solo", "--scenario", "thesis-2dof-lin", "--set", "noequals"], "--set");
    expect_bad(&["solo", "--scenario", "no-such-case"], "no-such-case");
    expect_bad(&["validate", d.join("missing.toml").to_str().unwrap()], "missing.toml");
    expect_bad(&["solo", "--target", d.join("missing.rsp").to_str().unwrap()], "missing.rsp");
    let garbage = write("garbage.rsp", "not an rpc file at all");
    expect_bad(&["solo", "--scenario", "thesis-2dof-lin", "--target", &garbage], "garbage.rsp");
}

#[test]
fn campaign_on_a_measured_rpc3_target_converges_and_writes_a_drive_file() {
    // A simulated campaign's target written as RPC-III becomes the measured target of another.
    let first = tmp("measured-src");
    let (_, a) = solo(&["--scenario", "thesis-2dof-nl"], &first);
    assert_eq!(a["status"], "converged");
    assert!(a["target_channels"].is_null(), "a simulated target has no channel mapping: {a}");
    let target = first.join("target.rsp");
    let second = tmp("measured");
    let (out, b) = solo(&["--scenario", "thesis-2dof-nl", "--target", target.to_str().unwrap()], &second);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert_eq!(b["status"], "converged");
    assert!(b["clean_error_pct"].is_null() && b["force_error_pct"].is_null());
    // The RPC-III file names its channels after the outputs: matched by name, in output order
    // (the columns named without their units). By order, a swapped file would read [zu, z].
    let by_name = serde_json::json!({ "mapped_by": "name", "columns": ["z", "zu"], "unused": [] });
    assert_eq!(b["target_channels"], by_name, "{b}");
    // drive.drv reads back through convert, with the expected sample count.
    let csv = second.join("drive.csv");
    let conv = output(&["convert", second.join("drive.drv").to_str().unwrap(), csv.to_str().unwrap()]);
    assert!(conv.status.success(), "{}", stderr(&conv));
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(text.lines().count(), 1001);
    assert!(text.lines().next().unwrap().contains('f'));
    // The target as CSV, its columns in the file's order (time, z, zu) and swapped (time, zu, z).
    let tcsv = second.join("target.csv");
    assert!(output(&["convert", target.to_str().unwrap(), tcsv.to_str().unwrap()]).status.success());
    let in_order = std::fs::read_to_string(&tcsv).unwrap();
    let header: Vec<&str> = in_order.lines().next().unwrap().split(',').collect();
    assert!(header.len() == 3 && header[1].starts_with("z ") && header[2].starts_with("zu "), "{header:?}");
    let sw = second.join("swapped.csv");
    std::fs::write(&sw, swap_channel_columns(&in_order)).unwrap();
    let (out, c) = solo(&["--scenario", "thesis-2dof-nl", "--target", tcsv.to_str().unwrap()], &tmp("measured-csv"));
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert_eq!(c["target_channels"], by_name, "{c}");
    // Swapped columns with the right names are matched by name: `z` still takes the file's
    // third column (by order it would take `zu`'s), so the mapping and the drive are those of
    // the file in order.
    let (out, d) = solo(&["--scenario", "thesis-2dof-nl", "--target", sw.to_str().unwrap()], &tmp("measured-swapped"));
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert_eq!(d["status"], "converged");
    assert_eq!(d["target_channels"], by_name, "the swapped file is not matched by name: {d}");
    assert_eq!(d["drive_digest"], c["drive_digest"], "the swapped file drives differently from the file in order");
    assert_eq!(d["iterations"], c["iterations"]);
    // The same target in mm, where the model's outputs are in m, is refused before anything
    // plays (it used to be matched by name and replicated a thousand times too large).
    let mm = second.join("target-mm.csv");
    std::fs::write(&mm, in_order.replacen("z [m]", "z [mm]", 1)).unwrap();
    let mm_out = tmp("mm");
    let o = output(&[
        "solo",
        "--scenario",
        "thesis-2dof-nl",
        "--target",
        mm.to_str().unwrap(),
        "--out",
        mm_out.to_str().unwrap(),
    ]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("target-mm.csv") && err.contains("is in mm") && err.contains("in m;"), "{err}");
    assert!(!mm_out.join("drive.drv").exists());
}

#[test]
fn report_regenerates_plots() {
    let d = tmp("report");
    solo(&["--scenario", "thesis-4dof-lin"], &d);
    std::fs::remove_dir_all(d.join("plots")).unwrap();
    let out = output(&["report", d.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    for f in [
        "convergence.svg",
        "overlay_z1.svg",
        "overlay_z4.svg",
        "frf_z1_fa.svg",
        "frf_z3_fb.svg",
        "drive_vs_force_fa.svg",
    ] {
        let text = std::fs::read_to_string(d.join("plots").join(f)).unwrap_or_else(|_| panic!("{f} missing"));
        assert!(text.trim_start().starts_with("<svg") && text.trim_end().ends_with("</svg>"), "{f} is not SVG");
    }
    let bad = output(&["report", d.join("nope").to_str().unwrap()]);
    assert_eq!(bad.status.code(), Some(2));
}

#[test]
fn convert_needs_a_sample_interval_for_csv_without_time() {
    let d = tmp("convert");
    let csv = d.join("a.csv");
    std::fs::write(&csv, "front,rear\n1.0,2.0\n3.0,4.0\n").unwrap();
    let rsp = d.join("a.rsp");
    expect_bad(&["convert", csv.to_str().unwrap(), rsp.to_str().unwrap()], "a.csv");
    let out = output(&["convert", csv.to_str().unwrap(), rsp.to_str().unwrap(), "--dt", "0.01"]);
    assert!(out.status.success(), "{}", stderr(&out));
    expect_bad(&["convert", csv.to_str().unwrap(), d.join("a.xyz").to_str().unwrap(), "--dt", "0.01"], "xyz");
}

#[test]
fn scenario_file_target_is_relative_to_the_scenario_and_checks_dt() {
    let src = tmp("file-target-src");
    solo(&["--scenario", "thesis-2dof-lin"], &src);
    let d = tmp("file-target");
    std::fs::copy(src.join("target.rsp"), d.join("road.rsp")).unwrap();
    let show = output(&["scenarios", "--show", "thesis-2dof-lin"]);
    let base = String::from_utf8_lossy(&show.stdout)
        .replace("source = \"simulated\"", "source = \"file\"\nfile = \"road.rsp\"");
    let good = d.join("good.toml");
    std::fs::write(&good, &base).unwrap();
    let (out, j) = solo(&["--config", good.to_str().unwrap()], &d.join("run"));
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert_eq!(j["status"], "converged");
    let bad = d.join("bad.toml");
    std::fs::write(&bad, base.replace("dt = 0.01", "dt = 0.005")).unwrap();
    expect_bad(&["solo", "--config", bad.to_str().unwrap()], "DELTA_T");
}

#[test]
fn the_law_is_a_scenario_key_shown_reported_and_checked() {
    for name in ["thesis-2dof-lin", "thesis-4dof-nl", "full-car-nl"] {
        let out = output(&["scenarios", "--show", name]);
        assert!(String::from_utf8_lossy(&out.stdout).contains("law = \"fixed-frf\""), "{name} does not show its law");
    }
    let d = tmp("law");
    let (_, j) = solo(&["--scenario", "thesis-2dof-lin", "--set", "iteration.law=\"fixed-frf\""], &d);
    assert_eq!(j["law"], "fixed-frf");
    let out = output(&["solo", "--scenario", "thesis-2dof-lin", "--set", "iteration.law=\"newton\"", "--quiet"]);
    assert_eq!(out.status.code(), Some(2));
    let err = stderr(&out);
    assert!(err.contains("iteration.law") && err.contains("newton") && err.contains("fixed-frf"), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "one sentence: {err}");
}

#[test]
fn compare_runs_every_law_side_by_side_and_auto_is_the_default_law() {
    let dir = tmp("compare");
    let d = dir.to_str().unwrap();
    let out = output(&[
        "compare",
        "--scenario",
        "thesis-2dof-lin",
        "--laws",
        "fixed-frf,auto",
        "--json",
        "--quiet",
        "--out",
        d,
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let j = json(&out);
    let rows = j["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2);
    assert_eq!(rows[0]["law"], "fixed-frf");
    assert_eq!(rows[1]["law"], "auto");
    // The linear-convolution step reaches the tolerance in fewer cycles than the thesis' loop.
    assert!(rows[1]["iterations"].as_u64().unwrap() < rows[0]["iterations"].as_u64().unwrap(), "{j}");
    assert!(dir.join("compare.svg").is_file());
    expect_bad(&["compare", "--scenario", "thesis-2dof-lin", "--laws", "fixed-frf,magic"], "--laws");
    // A scenario that sets no law runs the product default (its own, fresh run directory:
    // a non-empty --out is refused).
    let solo_dir = dir.join("solo");
    let out = output(&[
        "solo",
        "--scenario",
        "thesis-2dof-lin",
        "--unset",
        "iteration.law",
        "--json",
        "--quiet",
        "--out",
        solo_dir.to_str().unwrap(),
    ]);
    assert_eq!(json(&out)["law"], "auto", "{}", stderr(&out));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn restoring_force_structure_is_checked_naming_the_key() {
    let law = "iteration.law=\"restoring-force\"";
    for (sets, says) in [
        (vec![law], "is required by law = \"restoring-force\""),
        (vec![law, "iteration.structure=[\"a\", \"y^4\"]"], "unknown term 'y^4'"),
        (vec![law, "iteration.structure=\"sdof-quintic\""], "unknown preset 'sdof-quintic'"),
        (vec![law, "iteration.structure=[\"y\", \"y\"]"], "listed twice"),
    ] {
        let mut args = vec!["solo", "--scenario", "thesis-1dof-nl-cosine", "--quiet"];
        for s in &sets {
            args.extend(["--set", s]);
        }
        let out = output(&args);
        assert_eq!(out.status.code(), Some(2), "{sets:?}");
        let err = stderr(&out);
        assert!(err.contains("iteration.structure") && err.contains(says), "{sets:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "one sentence: {err}");
    }
    // a lumped one-input, one-output structure on the two-output quarter car
    let out =
        output(&["solo", "--scenario", "thesis-2dof-nl", "--quiet", "--set", "iteration.structure=\"sdof-cubic\""]);
    assert_eq!(out.status.code(), Some(2));
    let err = stderr(&out);
    assert!(err.contains("iteration.structure") && err.contains("2 outputs"), "{err}");
}

#[test]
fn the_summary_names_the_law_that_ran_beside_the_one_asked_for() {
    let d = tmp("law-ran");
    // the thesis law asked for and run
    let (_, j) = solo(&["--scenario", "thesis-2dof-nl"], &d.join("fixed"));
    assert_eq!((j["law"].as_str(), j["law_ran"].as_str()), (Some("fixed-frf"), Some("fixed-frf")), "{j}");
    // auto with a declared structure runs the restoring-force law, and says so in text too
    let args = [
        "--scenario",
        "thesis-1dof-nl-cosine",
        "--set",
        "cycle=\"transient\"",
        "--set",
        "iteration.law=\"auto\"",
        "--set",
        "iteration.structure=\"sdof-cubic\"",
        "--unset",
        "iteration.gain",
    ];
    let (_, j) = solo(&args, &d.join("auto"));
    assert_eq!((j["law"].as_str(), j["law_ran"].as_str()), (Some("auto"), Some("restoring-force")), "{j}");
    let mut text_args = vec!["solo", "--quiet", "--out"];
    let text_dir = d.join("text");
    text_args.push(text_dir.to_str().unwrap());
    text_args.extend_from_slice(&args);
    let o = output(&text_args);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("law auto running restoring-force"), "{text}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn acceptance_figures_are_reported_every_cycle_and_can_stop_the_iteration() {
    // Without [acceptance]: figures under the default damage band, the same campaign.
    let d = tmp("acceptance-default");
    let plain = support::solo(&["--scenario", "thesis-4dof-nl"], &d);
    let a = &plain["acceptance"];
    assert_eq!(a["configured"], false);
    assert_eq!(a["stopped"], false);
    assert_eq!(a["cycle"], plain["best_iteration"]);
    assert_eq!(a["channels"].as_array().unwrap().len(), 4);
    assert_eq!(a["channels"][0]["channel"], "z1");
    assert_eq!(a["channels"][0]["damage_ratio"].as_array().unwrap().len(), 3);
    assert!(plain.get("reason").is_none());
    let table = std::fs::read_to_string(d.join("acceptance.csv")).unwrap();
    let mut lines = table.lines();
    assert_eq!(
        lines.next().unwrap(),
        "iteration,channel,rms_error_pct,damage_ratio_m3,damage_ratio_m5,damage_ratio_m8,psd_max_error_db,psd_worst_hz,peak_ratio,correlation,pass,failed"
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len() as u64, 4 * plain["iterations"].as_u64().unwrap(), "one row per cycle and channel");
    // the table's RMS error is the history's error
    let h = &plain["history"][0]["error_pct"][0];
    assert_eq!(rows[0][2].parse::<f64>().unwrap(), h.as_f64().unwrap());

    // With [acceptance] stop: ends on the first cycle where every channel passes.
    let crit = ["--set", "acceptance.damage_ratio=[0.8, 1.25]", "--set", "acceptance.max_psd_error_db=3.0"];
    let mut args = vec!["--scenario", "thesis-4dof-nl"];
    args.extend_from_slice(&crit);
    let free_dir = tmp("acceptance-free");
    let free = support::solo(&args, &free_dir);
    let free_rows = std::fs::read_to_string(free_dir.join("acceptance.csv")).unwrap();
    let first_pass = (1..=free["iterations"].as_u64().unwrap())
        .find(|k| {
            let cycle: Vec<&str> = free_rows.lines().filter(|l| l.starts_with(&format!("{k},"))).collect();
            cycle.len() == 4 && cycle.iter().all(|l| l.split(',').nth(10) == Some("true"))
        })
        .expect("some cycle passes");
    args.extend_from_slice(&["--set", "acceptance.stop=true"]);
    let d = tmp("acceptance-stop");
    let stopped = support::solo(&args, &d);
    assert_eq!(stopped["status"], "converged");
    assert_eq!(stopped["iterations"].as_u64(), Some(first_pass));
    assert_eq!(stopped["acceptance"]["stopped"], true);
    assert_eq!(stopped["acceptance"]["pass"], true);
    let held = &stopped["acceptance"]["held_last"];
    assert_eq!(held["since_cycle"].as_u64(), Some(first_pass));
    let reason = stopped["reason"].as_str().expect("a reason");
    assert!(reason.contains("acceptance") && reason.contains(held["criterion"].as_str().unwrap()), "{reason}");
    assert!(stopped["united_error_pct"].as_f64().unwrap() > stopped["tolerance_pct"].as_f64().unwrap());
    // the text summary says so too
    let o = output(&[
        "solo",
        "--quiet",
        "--out",
        tmp("acceptance-text").to_str().unwrap(),
        "--scenario",
        "thesis-4dof-nl",
        "--set",
        "acceptance.damage_ratio=[0.8, 1.25]",
        "--set",
        "acceptance.max_psd_error_db=3.0",
        "--set",
        "acceptance.stop=true",
    ]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("stopped by acceptance") && text.contains("4 of 4 channel(s) pass"), "{text}");

    // Bad acceptance input names its key.
    expect_bad(
        &[
            "solo",
            "--scenario",
            "thesis-4dof-nl",
            "--set",
            "acceptance.channel=[{name = \"zz\", peak_ratio = [0.9, 1.1]}]",
        ],
        "acceptance.channel[0].name",
    );
    expect_bad(&["solo", "--scenario", "thesis-4dof-nl", "--set", "acceptance.stop=true"], "acceptance.stop");
    expect_bad(
        &["solo", "--scenario", "thesis-4dof-nl", "--set", "acceptance.damage_ratio=[[0.8, 1.25]]"],
        "acceptance.damage_ratio",
    );
}

#[test]
fn force_never_deletes_a_users_files_and_an_unwritable_out_fails_before_playing() {
    // A user's folder with their scenario in it: `--out . --force` must refuse and remove nothing.
    let d = tmp("users-folder");
    std::fs::create_dir_all(d.join("sub")).unwrap();
    std::fs::write(d.join("thesis.docx"), "mine").unwrap();
    std::fs::write(d.join("sub/data.bin"), "mine").unwrap();
    let toml = output(&["scenarios", "--show", "thesis-2dof-lin"]).stdout;
    std::fs::write(d.join("my.toml"), &toml).unwrap();
    let o = support::output_in(Some(&d), &["solo", "--config", "my.toml", "--out", ".", "--force", "--quiet"]);
    support::expect_bad(&o, &["my.toml", "an input of this run"]);
    let outside = tmp("users-scenario");
    let cfg = outside.join("my.toml");
    std::fs::write(&cfg, &toml).unwrap();
    let o = output(&["solo", "--config", cfg.to_str().unwrap(), "--out", d.to_str().unwrap(), "--force", "--quiet"]);
    support::expect_bad(&o, &["not a rigloop run directory"]);
    for f in ["thesis.docx", "sub/data.bin", "my.toml"] {
        assert!(d.join(f).exists(), "{f} was deleted");
    }
    // A previous run's directory is cleared of rigloop's files only, and reused.
    let run = tmp("rerun");
    support::solo(&["--scenario", "thesis-2dof-lin"], &run);
    std::fs::write(run.join("notes.txt"), "mine").unwrap();
    let again = support::solo(&["--scenario", "thesis-2dof-lin", "--force"], &run);
    assert_eq!(again["status"], "converged");
    assert!(run.join(".rigloop-run").is_file() && run.join("summary.json").is_file());
    assert_eq!(std::fs::read_to_string(run.join("notes.txt")).unwrap(), "mine");
    // An --out that cannot be created fails at once (exit 2), before any play.
    let blocker = tmp("blocker");
    std::fs::write(blocker.join("file"), "x").unwrap();
    let target = blocker.join("file/run");
    let o = output(&["solo", "--scenario", "full-car-nl", "--out", target.to_str().unwrap(), "--quiet"]);
    support::expect_bad(&o, &["cannot create it"]);
}

#[test]
fn json_promises_one_object_on_command_line_errors_too() {
    for args in [
        &["solo", "--json", "--no-such-flag"][..],
        &["run", "--json", "--mode", "fast"],
        &["run", "--json", "--rt-priority", "150"],
        &["run", "--json", "--inject", "kill-plant"],
        &["offline", "next", "--json"],
    ] {
        let o = output(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        let j = json(&o);
        assert_eq!(j["status"], "error", "{args:?}");
        assert_eq!(j["exit_code"], 2, "{args:?}");
        assert!(!j["message"].as_str().unwrap().is_empty(), "{args:?}");
        assert!(!stderr(&o).is_empty(), "{args:?}: clap's message is kept on stderr");
    }
    // help is not an error
    let o = output(&["solo", "--help", "--json"]);
    assert_eq!(o.status.code(), Some(0));
}

#[test]
fn first_day_papercuts_are_gone() {
    let d = tmp("papercuts");
    // --set errors say the value came from --set; a top-level unknown key is named once
    let o = output(&[
        "solo",
        "--scenario",
        "thesis-2dof-lin",
        "--set",
        "iteration.gain=5",
        "--out",
        d.join("a").to_str().unwrap(),
    ]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("iteration.gain: must be in (0, 2], not 5 (set by --set iteration.gain=5)"), "{err}");
    let o = output(&[
        "solo",
        "--scenario",
        "thesis-2dof-lin",
        "--set",
        "unknown.key=1",
        "--out",
        d.join("a").to_str().unwrap(),
    ]);
    let err = stderr(&o);
    assert!(err.contains(": unknown: unknown field") && !err.contains("unknown.unknown"), "{err}");
    // thesis --out and compare --out do not write into a directory that holds something
    let full = d.join("full");
    std::fs::create_dir_all(&full).unwrap();
    std::fs::write(full.join("thesis.docx"), "mine").unwrap();
    for args in [
        &["thesis", "--quiet", "--out", full.to_str().unwrap()][..],
        &["compare", "--scenario", "thesis-2dof-lin", "--laws", "fixed-frf", "--out", full.to_str().unwrap()],
    ] {
        let o = output(args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains("is not empty"), "{err}");
    }
    assert_eq!(std::fs::read_dir(&full).unwrap().count(), 1);
    // the compare table keeps its columns for long law names
    let o = output(&[
        "compare",
        "--scenario",
        "thesis-1dof-nl-cosine",
        "--laws",
        "fixed-frf,restoring-force",
        "--set",
        "iteration.structure=\"sdof-cubic\"",
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    let lines: Vec<&str> = text.lines().skip(1).collect();
    let col = |l: &str| {
        l.find(|c: char| c.is_whitespace()).unwrap()
            + l[l.find(' ').unwrap()..].find(|c: char| !c.is_whitespace()).unwrap()
    };
    let starts: Vec<usize> = lines.iter().map(|l| col(l)).collect();
    assert!(starts.windows(2).all(|w| w[0] == w[1]), "the status column moves: {text}");
    // a noise-aware law that stops at the noise floor says so
    let o = output(&[
        "solo",
        "--scenario",
        "thesis-2dof-nl-snr30",
        "--set",
        "iteration.law=\"auto\"",
        "--unset",
        "iteration.gain",
        "--unset",
        "iteration.first_gain",
        "--quiet",
        "--out",
        d.join("floor").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(text.contains("error % [z ") && text.contains("stopped at the target's noise floor"), "{text}");
    // resuming a finished campaign says it has finished
    let done = d.join("done");
    solo(&["--scenario", "thesis-2dof-lin"], &done);
    let o = output(&["run", "--resume", done.to_str().unwrap()]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("has finished already (status converged)"), "{err}");
    // --rt-priority without --rt is not silently dropped
    let o = output(&[
        "run",
        "--scenario",
        "thesis-2dof-lin",
        "--rt-priority",
        "50",
        "--json",
        "--quiet",
        "--out",
        d.join("rt").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let j = json(&o);
    assert!(j["warnings"].to_string().contains("--rt-priority 50 is ignored"), "{j}");
}
