//! The rig on another host, both sides on this machine over loopback TCP (and TLS, with
//! certificates made by the test): `rigloop rig-host` and `rigloop run --rig`. Needs the release binaries beside `rigloop` (`cargo build --release
//! --workspace --bins`), `rigloop-bridge` included. Each test uses its own free port and
//! iceoryx2 root, and checks that neither side leaves shared memory behind.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::Duration;

mod support;
use support::{
    child_pid, json, leftovers, rigloop_with, run_id, signal, signal_group, stderr, wait_for, wait_for_some,
};

/// Top bits of this file's run ids (`support::run_id`).
const RUN_ID_TAG: u16 = 0x7e59;

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

/// A running rig host and the lines it printed.
struct RigHost {
    child: Child,
    lines: Arc<Mutex<Vec<String>>>,
    locator: String,
}

impl RigHost {
    fn start(port: u16, auth: Option<&Path>, root: &Path) -> RigHost {
        RigHost::start_at(format!("tcp/127.0.0.1:{port}"), auth, root)
    }

    fn start_at(locator: String, auth: Option<&Path>, root: &Path) -> RigHost {
        let mut c = Command::new(rigloop_with(&["rigloop-bridge"]));
        c.args(["rig-host", "--listen", &locator]).env("RIGLOOP_IPC_ROOT", root);
        if let Some(a) = auth {
            c.arg("--auth").arg(a);
        }
        let mut child = c.stdin(Stdio::null()).stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap();
        let lines = Arc::new(Mutex::new(Vec::new()));
        let l = lines.clone();
        let err = child.stderr.take().unwrap();
        std::thread::spawn(move || {
            for line in BufReader::new(err).lines().map_while(Result::ok) {
                l.lock().unwrap().push(line);
            }
        });
        let h = RigHost { child, lines, locator };
        wait_for("the rig host to listen", Duration::from_secs(30), || h.printed("listening on"));
        h
    }

    fn printed(&self, needle: &str) -> bool {
        self.lines.lock().unwrap().iter().any(|l| l.contains(needle))
    }

    fn count(&self, needle: &str) -> usize {
        self.lines.lock().unwrap().iter().filter(|l| l.contains(needle)).count()
    }

    /// The local run ids of the campaigns it served (from its log).
    fn local_runs(&self) -> Vec<u64> {
        self.lines
            .lock()
            .unwrap()
            .iter()
            .filter_map(|l| l.split("over local run ").nth(1))
            .filter_map(|h| u64::from_str_radix(h.trim(), 16).ok())
            .collect()
    }

    /// Asserts that no campaign it served left shared memory in `root`.
    fn assert_left_nothing(&self, root: &Path) {
        for r in self.local_runs() {
            assert_eq!(leftovers(r, root), Vec::<String>::new(), "the rig host left shared memory of {r:016x}");
        }
    }

    fn stop(mut self) -> Vec<String> {
        signal(self.child.id(), libc::SIGTERM);
        let _ = self.child.wait();
        let lines = self.lines.lock().unwrap().clone();
        lines
    }
}

impl Drop for RigHost {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn remote_command(scenario: &str, locator: &str, id: u64, out: &Path, root: &Path, extra: &[&str]) -> Command {
    let mut c = Command::new(rigloop_with(&["rigloop-bridge"]));
    c.args(["run", "--scenario", scenario, "--rig", locator, "--json", "--quiet", "--force"])
        .args(["--run-id", &format!("{id:016x}"), "--out"])
        .arg(out)
        .args(extra)
        .env("RIGLOOP_IPC_ROOT", root)
        .stdin(Stdio::null());
    c
}

/// The options of the slow paced campaigns that are disturbed mid-play.
const SLOW_PACED: [&str; 6] = ["--mode", "paced", "--pace", "20", "--wait", "event"];

/// A slow paced `thesis-4dof-nl` campaign on `host`, started with its output piped, and the run
/// directory and id it uses.
fn start_slow_campaign(host: &RigHost, root: &Path) -> (Child, tempfile::TempDir, u64) {
    let out = tempfile::tempdir().unwrap();
    let id = run_id(RUN_ID_TAG);
    let mut c = remote_command("thesis-4dof-nl", &host.locator, id, out.path(), root, &SLOW_PACED);
    // in its own process group, so the whole workstation side can be killed
    std::os::unix::process::CommandExt::process_group(&mut c, 0);
    let child = c.stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    wait_for("the campaign to start on the host", Duration::from_secs(60), || host.printed("over local run"));
    (child, out, id)
}

fn solo_digest(scenario: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let o = Command::new(rigloop_with(&["rigloop-bridge"]))
        .args(["solo", "--scenario", scenario, "--json", "--quiet", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    j["drive_digest"].as_str().unwrap().to_string()
}

fn write_auth(dir: &Path, name: &str, user: &str, password: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, format!("user = \"{user}\"\npassword = \"{password}\"\n")).unwrap();
    p
}

#[test]
fn a_remote_campaign_equals_solo_and_the_host_serves_the_next_one() {
    let root = tempfile::tempdir().unwrap();
    let host = RigHost::start(free_port(), None, root.path());
    let solo = solo_digest("thesis-2dof-nl");
    for round in 0..2 {
        let out = tempfile::tempdir().unwrap();
        let id = run_id(RUN_ID_TAG);
        let o = remote_command("thesis-2dof-nl", &host.locator, id, out.path(), root.path(), &[]).output().unwrap();
        assert!(matches!(o.status.code(), Some(0 | 1)), "round {round}: {}", stderr(&o));
        let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(j["drive_digest"].as_str().unwrap(), solo, "round {round}: the remote drive differs from solo");
        for name in ["drive_latency", "response_latency", "network_latency"] {
            assert!(j["timing"][name]["count"].as_u64().unwrap_or(0) > 0, "{name} is empty: {}", j["timing"]);
        }
        assert_eq!(j["remote"]["rig"], host.locator.as_str());
        assert!(j["remote"]["clock_offset_ns"].is_i64(), "no clock offset: {}", j["remote"]);
        assert!(j["remote"]["blocks"].as_u64().unwrap() > 0);
        assert_eq!(leftovers(id, root.path()), Vec::<String>::new(), "the workstation left shared memory");
    }
    wait_for("both campaigns to finish on the host", Duration::from_secs(20), || host.count("finished") == 2);
    assert_eq!(host.local_runs().len(), 2);
    host.assert_left_nothing(root.path());
    host.stop();
}

/// After a campaign that failed, `host` serves the next one (the first to finish), and no
/// campaign leaves shared memory on either side.
fn serves_the_next_campaign(host: &RigHost, root: &Path) {
    let out = tempfile::tempdir().unwrap();
    let id = run_id(RUN_ID_TAG);
    let o = remote_command("thesis-2dof-lin", &host.locator, id, out.path(), root, &[]).output().unwrap();
    assert!(matches!(o.status.code(), Some(0 | 1)), "the next campaign failed: {}", stderr(&o));
    wait_for("the second campaign to finish", Duration::from_secs(20), || host.count("finished") == 1);
    host.assert_left_nothing(root);
    assert_eq!(leftovers(id, root), Vec::<String>::new());
}

#[test]
fn the_host_survives_a_workstation_that_dies_mid_play() {
    let root = tempfile::tempdir().unwrap();
    let host = RigHost::start(free_port(), None, root.path());
    let (child, _out, _id) = start_slow_campaign(&host, root.path());
    std::thread::sleep(Duration::from_millis(1500));
    signal_group(child.id(), libc::SIGKILL);
    let mut child = child;
    let _ = child.wait();
    wait_for("the host to end the campaign", Duration::from_secs(30), || host.printed("workstation disconnected"));
    // the next campaign is served
    serves_the_next_campaign(&host, root.path());
    host.stop();
}

#[test]
fn wrong_credentials_are_refused_and_the_host_goes_on() {
    let root = tempfile::tempdir().unwrap();
    let secrets = tempfile::tempdir().unwrap();
    let good = write_auth(secrets.path(), "good.toml", "operator", "right horse battery");
    let bad = write_auth(secrets.path(), "bad.toml", "operator", "wrong");
    let host = RigHost::start(free_port(), Some(&good), root.path());
    for (what, auth) in [("a wrong password", Some(&bad)), ("no credentials", None)] {
        let out = tempfile::tempdir().unwrap();
        let id = run_id(RUN_ID_TAG);
        let mut c = remote_command("thesis-2dof-lin", &host.locator, id, out.path(), root.path(), &[]);
        if let Some(a) = auth {
            c.arg("--auth").arg(a);
        }
        let o = c.output().unwrap();
        assert!(matches!(o.status.code(), Some(2 | 3)), "{what} was not refused: {}", stderr(&o));
        assert!(stderr(&o).contains("cannot connect to the rig host"), "{what}: {}", stderr(&o));
        assert_eq!(leftovers(id, root.path()), Vec::<String>::new());
    }
    let out = tempfile::tempdir().unwrap();
    let id = run_id(RUN_ID_TAG);
    let o = remote_command("thesis-2dof-lin", &host.locator, id, out.path(), root.path(), &[])
        .arg("--auth")
        .arg(&good)
        .output()
        .unwrap();
    assert!(matches!(o.status.code(), Some(0 | 1)), "the right credentials were refused: {}", stderr(&o));
    host.stop();
}

/// TLS material in `dir`: a CA, certificates it signs for the rig host and the workstation
/// (both for `localhost` and `127.0.0.1`), and a rogue certificate signed by another CA, each
/// with its key; then the auth files: `host.toml`, `ws.toml` (the right ones), `ws-other-ca.toml`
/// (trusts the other CA, so it cannot verify the host) and `ws-rogue.toml` (presents the rogue
/// certificate, which the host's mutual TLS refuses).
fn write_tls_material(dir: &Path) {
    use rcgen::{BasicConstraints, CertificateParams, ExtendedKeyUsagePurpose, IsCa, KeyPair, KeyUsagePurpose};
    let ca = |name: &str| {
        let key = KeyPair::generate().unwrap();
        let mut p = CertificateParams::new(Vec::<String>::new()).unwrap();
        p.distinguished_name.push(rcgen::DnType::CommonName, name);
        p.is_ca = IsCa::Ca(BasicConstraints::Unconstrained);
        p.key_usages = vec![KeyUsagePurpose::KeyCertSign, KeyUsagePurpose::CrlSign, KeyUsagePurpose::DigitalSignature];
        let cert = p.self_signed(&key).unwrap();
        (cert, key)
    };
    let write = |name: &str, text: String| std::fs::write(dir.join(name), text).unwrap();
    let (ca_cert, ca_key) = ca("rigloop test CA");
    let (other_cert, other_key) = ca("another CA");
    write("ca.pem", ca_cert.pem());
    write("other-ca.pem", other_cert.pem());
    for (who, issuer, issuer_key) in
        [("host", &ca_cert, &ca_key), ("ws", &ca_cert, &ca_key), ("rogue", &other_cert, &other_key)]
    {
        let key = KeyPair::generate().unwrap();
        let mut p = CertificateParams::new(vec!["localhost".to_string(), "127.0.0.1".to_string()]).unwrap();
        p.distinguished_name.push(rcgen::DnType::CommonName, who);
        p.extended_key_usages = vec![ExtendedKeyUsagePurpose::ServerAuth, ExtendedKeyUsagePurpose::ClientAuth];
        let cert = p.signed_by(&key, issuer, issuer_key).unwrap();
        write(&format!("{who}.pem"), cert.pem());
        write(&format!("{who}.key"), key.serialize_pem());
    }
    let auth = |cert: &str, ca: &str| {
        format!(
            "user = \"operator\"\npassword = \"right horse battery\"\ntls_certificate = \"{cert}.pem\"\n\
             tls_private_key = \"{cert}.key\"\ntls_root_ca = \"{ca}\"\n"
        )
    };
    write("host.toml", auth("host", "ca.pem"));
    write("ws.toml", auth("ws", "ca.pem"));
    write("ws-other-ca.toml", auth("ws", "other-ca.pem"));
    write("ws-rogue.toml", auth("rogue", "ca.pem"));
}

#[test]
fn a_tls_campaign_equals_solo_and_foreign_certificates_are_refused() {
    let root = tempfile::tempdir().unwrap();
    let secrets = tempfile::tempdir().unwrap();
    write_tls_material(secrets.path());
    let host = RigHost::start_at(
        format!("tls/127.0.0.1:{}", free_port()),
        Some(&secrets.path().join("host.toml")),
        root.path(),
    );
    let run = |auth: &str, locator: &str| {
        let out = tempfile::tempdir().unwrap();
        let id = run_id(RUN_ID_TAG);
        let o = remote_command("thesis-2dof-lin", locator, id, out.path(), root.path(), &[])
            .arg("--auth")
            .arg(secrets.path().join(auth))
            .output()
            .unwrap();
        assert_eq!(leftovers(id, root.path()), Vec::<String>::new(), "{auth}: the workstation left shared memory");
        o
    };
    // A workstation that cannot verify the host, one whose certificate the host does not trust,
    // and one that speaks plain TCP to the TLS port: none connects.
    let plain = host.locator.replacen("tls/", "tcp/", 1);
    for (what, auth, locator) in [
        ("a workstation trusting another CA", "ws-other-ca.toml", host.locator.as_str()),
        ("a certificate of another CA", "ws-rogue.toml", host.locator.as_str()),
        ("plain TCP", "ws.toml", plain.as_str()),
    ] {
        let o = run(auth, locator);
        assert_eq!(o.status.code(), Some(3), "{what} was not refused: {}", stderr(&o));
        assert!(stderr(&o).contains("cannot connect to the rig host"), "{what}: {}", stderr(&o));
    }
    assert_eq!(host.count("started"), 0, "a refused workstation started a campaign");
    // The right certificates: the campaign runs over TLS and plays the solo drive.
    let o = run("ws.toml", &host.locator);
    assert!(
        matches!(o.status.code(), Some(0 | 1)),
        "the right certificates were refused: {}\nthe rig host printed: {:?}",
        stderr(&o),
        host.lines.lock().unwrap()
    );
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(
        j["drive_digest"].as_str().unwrap(),
        solo_digest("thesis-2dof-lin"),
        "the drive over TLS differs from solo"
    );
    assert_eq!(j["remote"]["rig"], host.locator.as_str());
    wait_for("the campaign to finish on the host", Duration::from_secs(20), || host.count("finished") == 1);
    host.assert_left_nothing(root.path());
    host.stop();
}

#[test]
fn a_stalled_plant_on_the_rig_host_ends_the_run_with_exit_3_and_the_host_goes_on() {
    let root = tempfile::tempdir().unwrap();
    let host = RigHost::start(free_port(), None, root.path());
    let (child, _out, id) = start_slow_campaign(&host, root.path());
    let plant = wait_for_some("the host's plant process", Duration::from_secs(30), || {
        child_pid(host.child.id(), "rigloop-plant")
    });
    // Stopped mid-play, once it has served blocks (stopped during its start-up, the handshake's
    // own timeout ends the run).
    let local = host.local_runs()[0];
    let beats = root.path().join(format!("rl{local:016x}")).join("heartbeat");
    wait_for("the host's plant to serve blocks", Duration::from_secs(60), || {
        rigloop_runtime::heartbeat::Heartbeat::open_at(&beats).is_ok_and(|h| h.beats(rigloop_launch::Role::Plant) > 20)
    });
    // SIGSTOP: the plant still exists (waitpid sees nothing) but serves no more blocks.
    signal(plant, libc::SIGSTOP);
    // (Before the host watched its plant's heartbeat the run waited until the host was stopped.)
    let mut child = child;
    wait_for("the run to end after its plant stalled", Duration::from_secs(120), || {
        child.try_wait().unwrap().is_some()
    });
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(3), "stderr: {}", stderr(&o));
    assert!(stderr(&o).contains("the plant process stalled"), "{}", stderr(&o));
    let message = json(&o)["message"].as_str().unwrap_or_default().to_string();
    assert!(message.contains("the plant process stalled: its heartbeat has not moved"), "{message:?}");
    wait_for("the host to end the campaign", Duration::from_secs(30), || host.printed("ended: "));
    assert_eq!(leftovers(id, root.path()), Vec::<String>::new(), "the workstation left shared memory");
    // the host killed the stopped plant, removed its local run and serves the next campaign
    serves_the_next_campaign(&host, root.path());
    host.stop();
}

#[test]
fn a_killed_rig_host_ends_the_run_with_exit_3_and_resume_finishes_it() {
    let root = tempfile::tempdir().unwrap();
    let port = free_port();
    let host = RigHost::start(port, None, root.path());
    let (child, out, id) = start_slow_campaign(&host, root.path());
    std::thread::sleep(Duration::from_millis(1500));
    let local = host.local_runs();
    drop(host); // SIGKILL
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(3), "stderr: {}", stderr(&o));
    // The run ended because the bridge noticed the loss (not on some timeout of its own), and
    // `--json`'s message carries the bridge's sentence for it (docs/remote.md).
    let j = json(&o);
    assert_eq!(j["status"], "error", "{j}");
    assert_eq!(j["exit_code"], 3, "{j}");
    let message = j["message"].as_str().unwrap_or_default();
    let lost = format!("the connection to the rig host at tcp/127.0.0.1:{port} was lost while ");
    assert!(message.contains(&lost), "--json's message does not name the lost connection: {message:?}");
    assert!(message.contains("the rigloop-bridge process exited with code 3"), "{message:?}");
    assert_eq!(leftovers(id, root.path()), Vec::<String>::new(), "the workstation left shared memory");
    // a restarted rig host clears what the killed one left, and resume continues the campaign
    let host = RigHost::start(port, None, root.path());
    for r in local {
        assert_eq!(leftovers(r, root.path()), Vec::<String>::new(), "the killed rig host's run was not cleaned");
        let dir = root.path().join("rig-host").join(format!("rl{r:016x}"));
        assert!(!dir.exists(), "the killed rig host's campaign directory {} was not removed", dir.display());
    }
    // the advice names the rig host, and a resume without --rig is refused, never local
    assert!(message.contains(&format!("--rig {}", host.locator)), "the advice does not name --rig: {message:?}");
    let refused = Command::new(rigloop_with(&["rigloop-bridge"]))
        .args(["run", "--resume"])
        .arg(out.path())
        .args(["--json", "--quiet"])
        .env("RIGLOOP_IPC_ROOT", root.path())
        .output()
        .unwrap();
    assert_eq!(refused.status.code(), Some(2), "resumed without --rig: {}", stderr(&refused));
    assert!(stderr(&refused).contains("ran on the rig host"), "{}", stderr(&refused));
    assert!(!out.path().join("summary.json").exists(), "the refused resume ran the campaign");
    let id2 = run_id(RUN_ID_TAG);
    let mut c = Command::new(rigloop_with(&["rigloop-bridge"]));
    c.args(["run", "--resume"])
        .arg(out.path())
        .args(["--rig", &host.locator, "--json", "--quiet", "--run-id", &format!("{id2:016x}")])
        .env("RIGLOOP_IPC_ROOT", root.path());
    let o = c.output().unwrap();
    assert!(matches!(o.status.code(), Some(0 | 1)), "resume failed: {}", stderr(&o));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["drive_digest"].as_str().unwrap(), solo_digest("thesis-4dof-nl"), "the resumed drive differs");
    assert_eq!(leftovers(id2, root.path()), Vec::<String>::new());
    host.stop();
}

#[test]
fn rig_host_errors_speak_as_rigloop() {
    let o =
        Command::new(rigloop_with(&["rigloop-bridge"])).args(["rig-host", "--listen", "tcp/bogus"]).output().unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.starts_with("rigloop: ") && err.contains("tcp/bogus"), "{err}");
}
