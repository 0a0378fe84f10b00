//! An FMU as the plant, end to end through the CLI (issue 21): the example quarter-car FMU's
//! campaign against the built-in preset's in one and three processes under both interfaces,
//! `rigloop fmu inspect/example`, every bad FMU refused at validation with one sentence, an
//! FMU failing or crashing mid-play, and the rig host's `--fmu-dir`. Needs the release binaries
//! beside `rigloop` (`cargo build --release --workspace --bins`).

use std::io::{BufRead, BufReader, Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::{Arc, Mutex};
use std::time::Duration;

mod support;
use support::{expect_bad, json, leftovers, rigloop, rigloop_with, run_id, stderr, wait_for};

/// Top bits of this file's run ids (`support::run_id`).
const RUN_ID_TAG: u16 = 0xf301;

/// `thesis-2dof-nl` (the thesis' cubic quarter car) with its `[model]` replaced by `model`.
fn scenario(model: &str, target: &str) -> String {
    format!(
        r#"name = "fmu-quarter-car"
dt = 0.01
samples = 1000
block = 250
seed = 1
cycle = "transient"
settle_cycles = 1

[model]
{model}

[target]
{target}

[identification]
signal = "chirp"
amplitude = 1000.0
band = [0.0, 50.0]
periods = 2
mode = "simo"

[iteration]
law = "fixed-frf"
gain = 0.5
tolerance_pct = 1.0
criterion = "united"
max_iterations = 50
"#
    )
}

const SIMULATED: &str = r#"source = "simulated"
force = [{ kind = "random", amplitude = 12000.0, band = [0.0, 50.0] }]"#;

const THESIS_NL: &str = "ks = 10500.0, ks_3 = 31500.0, kt = 80000.0, kt_3 = 240000.0";

fn fmu_model(file: &str, extra: &str) -> String {
    format!("fmu = \"{file}\"\ninputs = [\"f\"]\noutputs = [\"z\", \"zu\"]\nparameters = {{ {THESIS_NL} }}\n{extra}")
}

/// Writes example `name` as `dir/file` with `rigloop fmu example`.
fn example(dir: &Path, name: &str, file: &str) -> PathBuf {
    let out = dir.join(file);
    let o = Command::new(rigloop()).args(["fmu", "example", name, "--out"]).arg(&out).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    out
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// `rigloop MODE --config FILE --json --quiet --out OUT ARGS`.
fn campaign(mode: &str, config: &Path, out: &Path, args: &[&str]) -> Output {
    Command::new(rigloop())
        .arg(mode)
        .arg("--config")
        .arg(config)
        .args(["--json", "--quiet", "--force", "--out"])
        .arg(out)
        .args(args)
        .output()
        .unwrap()
}

fn converged(o: &Output, what: &str) -> serde_json::Value {
    assert_eq!(o.status.code(), Some(0), "{what}: {}", stderr(o));
    let j = json(o);
    assert_eq!(j["status"], "converged", "{what}: {j}");
    j
}

/// `rigloop run` with its own run id and iceoryx2 root; checks that it left nothing.
fn run_clean(config: &Path, out: &Path, args: &[&str]) -> Output {
    let root = tempfile::tempdir().unwrap();
    let id = run_id(RUN_ID_TAG);
    let mut a = vec!["--run-id".to_string(), format!("{id:016x}")];
    a.extend(args.iter().map(|s| s.to_string()));
    let a: Vec<&str> = a.iter().map(String::as_str).collect();
    let o = Command::new(rigloop())
        .arg("run")
        .arg("--config")
        .arg(config)
        .args(["--json", "--quiet", "--force", "--out"])
        .arg(out)
        .args(&a)
        .env("RIGLOOP_IPC_ROOT", root.path())
        .output()
        .unwrap();
    assert_eq!(leftovers(id, root.path()), Vec::<String>::new(), "the run left shared memory behind");
    o
}

#[test]
fn inspect_lists_the_example_fmus_variables_and_interfaces() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["quarter-car", "quarter-car-ns", "quarter-car-fmi3"] {
        let fmu = example(dir.path(), name, &format!("{name}.fmu"));
        let o = Command::new(rigloop()).args(["fmu", "inspect", "--json"]).arg(&fmu).output().unwrap();
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        let j = json(&o);
        let fmi3 = name == "quarter-car-fmi3";
        assert_eq!(j["fmi_version"], if fmi3 { "3.0" } else { "2.0" });
        assert_eq!(j["platform"], if fmi3 { "x86_64-linux" } else { "linux64" });
        assert_eq!(j["instantiation_token"].is_string(), fmi3);
        let binary = format!("binaries/{}/", j["platform"].as_str().unwrap());
        assert!(j["interfaces"].as_array().unwrap().iter().all(|i| i["binary"].as_str().unwrap().starts_with(&binary)));
        assert_eq!(j["continuous_states"], 4);
        let interfaces: Vec<&str> =
            j["interfaces"].as_array().unwrap().iter().map(|i| i["interface"].as_str().unwrap()).collect();
        assert_eq!(interfaces, ["model-exchange", "co-simulation"]);
        assert!(j["interfaces"].as_array().unwrap().iter().all(|i| i["binary"].is_string()));
        let var = |n: &str| j["variables"].as_array().unwrap().iter().find(|v| v["name"] == n).cloned().unwrap();
        assert_eq!(var("f")["causality"], "input");
        assert_eq!(var("f")["type"], if fmi3 { "Float64" } else { "Real" });
        assert_eq!(var("f")["unit"], "N");
        assert_eq!(var("zu")["causality"], "output");
        assert_eq!(var("M")["causality"], "parameter");
        assert_eq!(var("M")["start"], "240.0");
        // The text listing too.
        let o = Command::new(rigloop()).args(["fmu", "inspect"]).arg(&fmu).output().unwrap();
        let text = String::from_utf8_lossy(&o.stdout);
        assert!(text.contains("interface co-simulation") && text.contains("zu"), "{text}");
        let version = if fmi3 { "FMI 3.0 model" } else { "FMI 2.0 model" };
        assert!(text.contains(version), "{text}");
    }
    let o = Command::new(rigloop())
        .args(["fmu", "example", "nope", "--out"])
        .arg(dir.path().join("x.fmu"))
        .output()
        .unwrap();
    expect_bad(&o, &["nope", "quarter-car"]);
    let existing = dir.path().join("quarter-car.fmu");
    let o = Command::new(rigloop()).args(["fmu", "example", "quarter-car", "--out"]).arg(&existing).output().unwrap();
    expect_bad(&o, &["exists"]);
}

#[test]
fn a_campaign_on_the_quarter_car_fmu_converges_like_the_preset_in_one_and_three_processes() {
    let dir = tempfile::tempdir().unwrap();
    example(dir.path(), "quarter-car", "car.fmu");
    let preset = write(
        dir.path(),
        "preset.toml",
        &scenario(&format!("preset = \"quarter-car\"\nparams = {{ {THESIS_NL} }}"), SIMULATED),
    );
    let p = converged(&campaign("solo", &preset, &dir.path().join("p"), &[]), "preset solo");
    for interface in ["model-exchange", "co-simulation"] {
        let config = write(
            dir.path(),
            &format!("{interface}.toml"),
            &scenario(&fmu_model("car.fmu", &format!("interface = \"{interface}\"")), SIMULATED),
        );
        let solo = converged(&campaign("solo", &config, &dir.path().join(format!("s-{interface}")), &[]), interface);
        let run = converged(&run_clean(&config, &dir.path().join(format!("r-{interface}")), &[]), interface);
        assert_eq!(solo["drive_digest"], run["drive_digest"], "{interface}: run and solo differ");
        assert_eq!(solo["iterations"], p["iterations"], "{interface}: converges unlike the preset");
        if interface == "model-exchange" {
            // rigloop's RK4 on the FMU's derivatives gives the preset's bits.
            assert_eq!(solo["drive_digest"], p["drive_digest"], "Model Exchange differs from the preset");
        }
    }
}

/// The FMI 3.0 quarter car (`quarter-car-fmi3`) runs the same campaign as its FMI 2.0 twin:
/// Model Exchange with the FMI 2.0 FMU's (and so the preset's) drive digest, in one process
/// and in three; Co-Simulation converges too, one process and three giving the same drive, a
/// drive of its own (FMI 3.0 holds the input over a step where the FMI 2.0 FMU ramps it).
#[test]
fn a_campaign_on_the_fmi3_quarter_car_converges_like_its_fmi2_twin_in_one_and_three_processes() {
    let dir = tempfile::tempdir().unwrap();
    example(dir.path(), "quarter-car", "car2.fmu");
    example(dir.path(), "quarter-car-fmi3", "car3.fmu");
    for interface in ["model-exchange", "co-simulation"] {
        let twin = write(
            dir.path(),
            &format!("fmi2-{interface}.toml"),
            &scenario(&fmu_model("car2.fmu", &format!("interface = \"{interface}\"")), SIMULATED),
        );
        let two = converged(&campaign("solo", &twin, &dir.path().join(format!("two-{interface}")), &[]), interface);
        let config = write(
            dir.path(),
            &format!("fmi3-{interface}.toml"),
            &scenario(&fmu_model("car3.fmu", &format!("interface = \"{interface}\"")), SIMULATED),
        );
        let solo = converged(&campaign("solo", &config, &dir.path().join(format!("s3-{interface}")), &[]), interface);
        let run = converged(&run_clean(&config, &dir.path().join(format!("r3-{interface}")), &[]), interface);
        assert_eq!(solo["drive_digest"], run["drive_digest"], "FMI 3.0 {interface}: run and solo differ");
        if interface == "model-exchange" {
            assert_eq!(solo["drive_digest"], two["drive_digest"], "FMI 3.0 Model Exchange differs from FMI 2.0");
            assert_eq!(solo["iterations"], two["iterations"]);
        } else {
            assert_ne!(solo["drive_digest"], two["drive_digest"], "the held input should show in the drive");
        }
    }
}

#[test]
fn a_killed_fmu_plant_process_is_restarted_and_the_campaign_ends_with_the_undisturbed_drive() {
    let dir = tempfile::tempdir().unwrap();
    example(dir.path(), "quarter-car", "car.fmu");
    let config = write(dir.path(), "car.toml", &scenario(&fmu_model("car.fmu", ""), SIMULATED));
    let solo = converged(&campaign("solo", &config, &dir.path().join("solo"), &[]), "solo");
    let inject =
        ["--wait", "event", "--inject", "kill-plant@cycle=0,block=3", "--inject", "kill-plant@cycle=3,block=2"];
    let j = converged(&run_clean(&config, &dir.path().join("run"), &inject), "run with faults");
    assert_eq!(j["drive_digest"], solo["drive_digest"], "the restarted FMU plant changed the drive");
    let faults = j["faults"].as_array().unwrap();
    assert_eq!(faults.len(), 2, "{faults:?}");
    assert!(faults.iter().all(|f| f["process"] == "plant" && f["recovered"] == true), "{faults:?}");
}

/// Copies the FMU `src` to `dst` through `edit` (entry name, bytes) -> kept entry or none.
fn rewrite(src: &Path, dst: &Path, mut edit: impl FnMut(&str, Vec<u8>) -> Option<(String, Vec<u8>)>) {
    let mut zin = zip::ZipArchive::new(std::fs::File::open(src).unwrap()).unwrap();
    let mut zout = zip::ZipWriter::new(std::fs::File::create(dst).unwrap());
    for i in 0..zin.len() {
        let mut e = zin.by_index(i).unwrap();
        let mut bytes = Vec::new();
        e.read_to_end(&mut bytes).unwrap();
        let name = e.name().to_string();
        if let Some((name, bytes)) = edit(&name, bytes) {
            zout.start_file(name, zip::write::SimpleFileOptions::default()).unwrap();
            zout.write_all(&bytes).unwrap();
        }
    }
    zout.finish().unwrap();
}

fn replace_in_description<'a>(
    from: &'a str,
    to: &'a str,
) -> impl FnMut(&str, Vec<u8>) -> Option<(String, Vec<u8>)> + 'a {
    move |name, bytes| {
        if name == "modelDescription.xml" {
            let text = String::from_utf8(bytes).unwrap();
            assert!(text.contains(from), "{from}");
            Some((name.into(), text.replace(from, to).into_bytes()))
        } else {
            Some((name.into(), bytes))
        }
    }
}

#[test]
fn bad_fmus_are_refused_at_validation_with_one_sentence() {
    let dir = tempfile::tempdir().unwrap();
    let good = example(dir.path(), "quarter-car", "car.fmu");
    std::fs::write(dir.path().join("text.fmu"), "not a zip archive").unwrap();
    rewrite(&good, &dir.path().join("nobinary.fmu"), |n, b| (!n.starts_with("binaries/")).then(|| (n.into(), b)));
    rewrite(&good, &dir.path().join("fmi4.fmu"), replace_in_description("fmiVersion=\"2.0\"", "fmiVersion=\"4.0\""));
    rewrite(&good, &dir.path().join("fmi1.fmu"), replace_in_description("fmiVersion=\"2.0\"", "fmiVersion=\"1.0\""));
    // FMI 3.0: a non-Float64 input, no binary at all, the binary under the FMI 2.0 platform
    // directory instead of the 3.0 platform tuple, a 2.0 guid where 3.0 wants its token.
    let good3 = example(dir.path(), "quarter-car-fmi3", "car3.fmu");
    rewrite(
        &good3,
        &dir.path().join("int3.fmu"),
        replace_in_description(
            "<Float64 name=\"f\" valueReference=\"0\" causality=\"input\" variability=\"continuous\" unit=\"N\"",
            "<Int32 name=\"f\" valueReference=\"0\" causality=\"input\" variability=\"discrete\"",
        ),
    );
    rewrite(&good3, &dir.path().join("nobinary3.fmu"), |n, b| (!n.starts_with("binaries/")).then(|| (n.into(), b)));
    rewrite(&good3, &dir.path().join("linux64.fmu"), |n, b| Some((n.replace("x86_64-linux", "linux64"), b)));
    rewrite(&good3, &dir.path().join("guid3.fmu"), replace_in_description("instantiationToken=", "guid="));
    rewrite(&good, &dir.path().join("nodesc.fmu"), |n, b| (n != "modelDescription.xml").then(|| (n.into(), b)));
    rewrite(&good, &dir.path().join("garbage.fmu"), |n, b| {
        Some((n.into(), if n.starts_with("binaries/") { b"not a shared object".to_vec() } else { b }))
    });
    rewrite(&good, &dir.path().join("mecs.fmu"), replace_in_description("<ModelExchange modelIdentifier=\"quarter_car\" canGetAndSetFMUstate=\"false\" canSerializeFMUstate=\"false\"/>", ""));
    let model = |file: &str, inputs: &str, outputs: &str, extra: &str| {
        format!("fmu = \"{file}\"\ninputs = {inputs}\noutputs = {outputs}\n{extra}")
    };
    let io = r#"["z", "zu"]"#;
    let cases: Vec<(&str, String, Vec<&str>)> = vec![
        ("missing file", model("absent.fmu", r#"["f"]"#, io, ""), vec!["model.fmu", "absent.fmu", "no such file"]),
        ("not a zip", model("text.fmu", r#"["f"]"#, io, ""), vec!["model.fmu", "text.fmu", "not a zip"]),
        ("no description", model("nodesc.fmu", r#"["f"]"#, io, ""), vec!["model.fmu", "modelDescription.xml"]),
        (
            "no binary",
            model("nobinary.fmu", r#"["f"]"#, io, ""),
            vec!["model.fmu", "no binary for this platform", "binaries/linux64/quarter_car.so"],
        ),
        (
            "FMI 4.0",
            model("fmi4.fmu", r#"["f"]"#, io, ""),
            vec!["model.fmu", "fmi4.fmu", "FMI 4.0", "FMI 2.0 and FMI 3.0"],
        ),
        ("FMI 1.0", model("fmi1.fmu", r#"["f"]"#, io, ""), vec!["model.fmu", "FMI 1.0", "FMI 2.0 and FMI 3.0"]),
        (
            "FMI 3.0 input that is not Float64",
            model("int3.fmu", r#"["f"]"#, io, ""),
            vec!["model.inputs", "'f'", "int3.fmu", "Int32", "Float64"],
        ),
        (
            "FMI 3.0 without a binary",
            model("nobinary3.fmu", r#"["f"]"#, io, ""),
            vec!["model.fmu", "no binary for this platform", "binaries/x86_64-linux/quarter_car.so"],
        ),
        (
            "FMI 3.0 with its binary under binaries/linux64",
            model("linux64.fmu", r#"["f"]"#, io, "interface = \"co-simulation\""),
            vec!["model.fmu", "linux64.fmu", "binaries/x86_64-linux/quarter_car.so"],
        ),
        (
            "FMI 3.0 without instantiationToken",
            model("guid3.fmu", r#"["f"]"#, io, ""),
            vec!["model.fmu", "guid3.fmu", "no instantiationToken"],
        ),
        (
            "FMI 3.0 output that is local",
            model("car3.fmu", r#"["f"]"#, r#"["z", "vz"]"#, ""),
            vec!["model.outputs", "'vz'", "\"local\""],
        ),
        (
            "binary that does not load",
            model("garbage.fmu", r#"["f"]"#, io, ""),
            vec!["model.fmu", "garbage.fmu", "its binary cannot be loaded"],
        ),
        (
            "interface not offered",
            model("mecs.fmu", r#"["f"]"#, io, "interface = \"model-exchange\""),
            vec!["model.interface", "model-exchange", "co-simulation"],
        ),
        ("unknown input", model("car.fmu", r#"["force"]"#, io, ""), vec!["model.inputs", "no variable 'force'"]),
        (
            "unknown output",
            model("car.fmu", r#"["f"]"#, r#"["z", "zs"]"#, ""),
            vec!["model.outputs", "no variable 'zs'"],
        ),
        (
            "input that is an output",
            model("car.fmu", r#"["z"]"#, io, ""),
            vec!["model.inputs", "'z'", "causality \"output\"", "\"input\""],
        ),
        (
            "output that is a parameter",
            model("car.fmu", r#"["f"]"#, r#"["z", "M"]"#, ""),
            vec!["model.outputs", "'M'", "\"parameter\""],
        ),
        (
            "output that is local",
            model("car.fmu", r#"["f"]"#, r#"["z", "vz"]"#, ""),
            vec!["model.outputs", "'vz'", "\"local\""],
        ),
        (
            "parameter that is an input",
            model("car.fmu", r#"["f"]"#, io, "parameters = { f = 1.0 }"),
            vec!["model.parameters.f", "causality \"input\"", "\"parameter\""],
        ),
        (
            "unknown parameter",
            model("car.fmu", r#"["f"]"#, io, "parameters = { mass = 1.0 }"),
            vec!["model.parameters.mass", "no variable 'mass'"],
        ),
        (
            "preset too",
            format!("preset = \"sdof\"\n{}", model("car.fmu", r#"["f"]"#, io, "")),
            vec!["model.fmu", "cannot be combined"],
        ),
        (
            "FMU keys without an FMU",
            "preset = \"sdof\"\ninputs = [\"f\"]".into(),
            vec!["model.inputs", "only to an FMU plant"],
        ),
    ];
    for (what, model, words) in cases {
        let config = write(dir.path(), "bad.toml", &scenario(&model, SIMULATED));
        for command in [&["validate"][..], &["solo", "--quiet", "--out"][..]] {
            let mut c = Command::new(rigloop());
            c.args(command);
            if command.len() > 1 {
                c.arg(dir.path().join("out"));
                c.arg("--config");
            }
            let o = c.arg(&config).output().unwrap();
            let line = expect_bad(&o, &words);
            assert!(!line.contains("panicked"), "{what}: {line}");
        }
        assert!(!dir.path().join("out").exists(), "{what}: something played");
    }
}

/// A measured target for the FMU-failure runs (so that the target is not simulated on the FMU
/// that is to fail): the preset's simulated target.
fn measured_target(dir: &Path) -> String {
    let preset = write(
        dir,
        "preset.toml",
        &scenario(&format!("preset = \"quarter-car\"\nparams = {{ {THESIS_NL} }}"), SIMULATED),
    );
    converged(&campaign("solo", &preset, &dir.join("p"), &[]), "preset solo");
    std::fs::copy(dir.join("p/target.rsp"), dir.join("target.rsp")).unwrap();
    "source = \"file\"\nfile = \"target.rsp\"".into()
}

#[test]
fn an_fmu_error_mid_play_ends_the_run_with_exit_3_and_its_message() {
    let dir = tempfile::tempdir().unwrap();
    example(dir.path(), "quarter-car", "car.fmu");
    let target = measured_target(dir.path());
    for interface in ["model-exchange", "co-simulation"] {
        let config = write(
            dir.path(),
            "fail.toml",
            &scenario(&fmu_model("car.fmu", &format!("interface = \"{interface}\"")), &target),
        );
        for mode in ["solo", "run"] {
            let set = ["--set", "model.parameters.fail_time=3.0"];
            let out = dir.path().join(format!("{mode}-{interface}"));
            let o = if mode == "run" { run_clean(&config, &out, &set) } else { campaign(mode, &config, &out, &set) };
            assert_eq!(o.status.code(), Some(3), "{mode} {interface}: {}", stderr(&o));
            let j = json(&o);
            let message = j["message"].as_str().unwrap();
            assert!(message.contains("fmi2Error") && message.contains("injected failure at t = 3 s"), "{message}");
            assert!(!stderr(&o).contains("panicked"));
        }
    }
}

#[test]
fn an_fmu_that_crashes_the_plant_process_is_a_crashed_plant() {
    let dir = tempfile::tempdir().unwrap();
    example(dir.path(), "quarter-car", "car.fmu");
    let target = measured_target(dir.path());
    let config = write(dir.path(), "crash.toml", &scenario(&fmu_model("car.fmu", ""), &target));
    let o = run_clean(&config, &dir.path().join("r"), &["--set", "model.parameters.crash_time=3.0"]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let message = json(&o)["message"].as_str().unwrap().to_string();
    assert!(message.contains("rigloop-plant") && message.contains("signal 6"), "{message}");
}

/// A rig host started with `args`, and the lines it printed.
struct Host {
    child: std::process::Child,
    lines: Arc<Mutex<Vec<String>>>,
    locator: String,
}

impl Host {
    fn start(root: &Path, args: &[&std::ffi::OsStr]) -> Host {
        let port = std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
        let locator = format!("tcp/127.0.0.1:{port}");
        let mut child = Command::new(rigloop_with(&["rigloop-bridge"]))
            .args(["rig-host", "--listen", &locator])
            .args(args)
            .env("RIGLOOP_IPC_ROOT", root)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let lines = Arc::new(Mutex::new(Vec::new()));
        let l = lines.clone();
        let err = child.stderr.take().unwrap();
        std::thread::spawn(move || {
            for line in BufReader::new(err).lines().map_while(Result::ok) {
                l.lock().unwrap().push(line);
            }
        });
        let h = Host { child, lines, locator };
        wait_for("the rig host to listen", Duration::from_secs(30), || {
            h.lines.lock().unwrap().iter().any(|l| l.contains("listening on"))
        });
        h
    }
}

impl Drop for Host {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn remote(config: &Path, host: &Host, out: &Path, root: &Path) -> Output {
    Command::new(rigloop_with(&["rigloop-bridge"]))
        .arg("run")
        .arg("--config")
        .arg(config)
        .args(["--rig", &host.locator, "--json", "--quiet", "--force", "--out"])
        .arg(out)
        .env("RIGLOOP_IPC_ROOT", root)
        .stdin(Stdio::null())
        .output()
        .unwrap()
}

#[test]
fn the_rig_host_loads_fmus_only_from_its_fmu_dir_by_name_and_refuses_others() {
    let root = tempfile::tempdir().unwrap();
    let rig = tempfile::tempdir().unwrap();
    let work = tempfile::tempdir().unwrap();
    example(rig.path(), "quarter-car", "car.fmu");
    example(work.path(), "quarter-car", "car.fmu");
    // The workstation's other.fmu is not in the host's directory; its ns.fmu is, with other bytes.
    example(work.path(), "quarter-car", "other.fmu");
    example(rig.path(), "quarter-car-ns", "ns.fmu");
    example(work.path(), "quarter-car", "ns.fmu");
    let config = |file: &str| write(work.path(), &format!("{file}.toml"), &scenario(&fmu_model(file, ""), SIMULATED));

    let solo = converged(&campaign("solo", &config("car.fmu"), &work.path().join("solo"), &[]), "solo");
    let host = Host::start(root.path(), &["--fmu-dir".as_ref(), rig.path().as_os_str()]);
    let o = remote(&config("car.fmu"), &host, &work.path().join("remote"), root.path());
    let j = converged(&o, "remote");
    assert_eq!(j["drive_digest"], solo["drive_digest"], "the remote FMU campaign differs from solo");
    for (file, words) in
        [("other.fmu", "no such FMU in this rig host's --fmu-dir"), ("ns.fmu", "differs from the workstation's")]
    {
        let o = remote(&config(file), &host, &work.path().join("refused"), root.path());
        refused(&o, &["model.fmu", file, words]);
    }
    drop(host);

    // A host its operator started without --fmu-dir runs no FMU.
    let host = Host::start(root.path(), &[]);
    let o = remote(&config("car.fmu"), &host, &work.path().join("refused"), root.path());
    refused(&o, &["model.fmu", "loads no FMUs", "--fmu-dir"]);
}

/// A remote campaign the rig host refused as bad input: exit 2, and the one-sentence JSON
/// message names every one of `words`.
fn refused(o: &Output, words: &[&str]) {
    assert_eq!(o.status.code(), Some(2), "{}", stderr(o));
    let j = json(o);
    let message = j["message"].as_str().unwrap();
    for w in words {
        assert!(message.contains(w), "{w:?} not in {message}");
    }
    assert_eq!(message.lines().count(), 1, "{message}");
}
