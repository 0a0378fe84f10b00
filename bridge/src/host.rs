//! `rigloop rig-host`: the rig side of remote campaigns. It listens on its Zenoh locator and
//! serves campaigns one after another: a campaign arrives as a query on
//! [`keys::CAMPAIGN`](crate::session::keys::CAMPAIGN) carrying the resolved scenario, the
//! hand-over files and the run settings; the host writes them into a private run directory,
//! starts `rigloop-plant` over a local iceoryx2 run of its own (fresh run id, isolated prefix
//! and root path, like the supervisor does) and relays drive blocks from Zenoh to the plant and
//! the plant's response blocks and statistics back. A client that disconnects, a plant that
//! fails or a stop signal ends only the campaign: the plant is killed, the run's shared memory
//! and directory removed, and the host waits for the next one. Clock queries on
//! [`keys::CLOCK`](crate::session::keys::CLOCK) are answered at any time.

use crate::auth::AuthFile;
use crate::session::{keys, open, Side, LOSS_DEADLINE};
use crate::wire::{decode_block, decode_bundle, encode_block, Stamps};
use crate::{wait_matching, zerr, RemoteError};
use rigloop_launch::{Mode, ProcessArgs, Role, WaitMode};
use rigloop_protocol::{BlockKind, Channel, ServiceSpec};
use rigloop_rundir::RunDir;
use rigloop_runtime::heartbeat::{stall_deadline, BeatWatch, Heartbeat};
use rigloop_runtime::process::HANDSHAKE_TIMEOUT;
use rigloop_runtime::{monotonic_ns, wait_any, IpcError, RunIpc};
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use zenoh::qos::CongestionControl;
use zenoh::sample::SampleKind;
use zenoh::{Session, Wait};

/// How often the relay loops look at their stop flag.
const POLL: Duration = Duration::from_millis(100);

/// How long a new campaign waits for the previous one to wind down before the host says busy.
const HANDOVER_GRACE: Duration = Duration::from_secs(3);

/// The run settings a campaign request carries (`settings.json` of the bundle).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CampaignSettings {
    /// The workstation's run id: it names the campaign's key expressions.
    pub run_id: u64,
    /// free or paced.
    pub mode: Mode,
    /// Paced mode: multiple of real time.
    pub pace: f64,
    /// spin or event (the plant's wait).
    pub wait: WaitMode,
    /// SCHED_FIFO priority for the plant, if real-time hardening is asked for.
    pub rt_priority: Option<i32>,
}

/// The answer to a campaign request.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CampaignReply {
    /// True when the campaign runs.
    pub ok: bool,
    /// Exit code the workstation should report when refused (2 bad input, 3 otherwise).
    pub code: u8,
    /// The refusal's sentence.
    pub message: String,
}

/// Names of hand-over files a campaign may carry (below `pipeline/`), besides `scenario.toml`.
pub const HANDOVER_FILES: [&str; 5] =
    ["channels.json", "target.f64", "clean_target.f64", "force.f64", "sensor_noise.f64"];

static STOP: AtomicI32 = AtomicI32::new(0);

extern "C" fn on_stop(sig: libc::c_int) {
    STOP.store(sig, Ordering::SeqCst);
}

fn install_stop_handlers() {
    rigloop_runtime::stop::on_stop_signals(on_stop);
}

/// Serves campaigns on `listen` until SIGINT/SIGTERM; `bin_dir` holds `rigloop-plant`.
pub fn serve(listen: &str, auth: Option<&AuthFile>, bin_dir: &Path) -> Result<(), RemoteError> {
    let plant = bin_dir.join("rigloop-plant");
    if !plant.is_file() {
        return Err(RemoteError::Usage(format!(
            "{} is missing: build the pipeline binaries with `cargo build --release --workspace --bins`",
            plant.display()
        )));
    }
    install_stop_handlers();
    // what a crashed rig host left behind (its claimed local runs whose owner is dead)
    if let Err(e) = rigloop_runtime::cleanup_stale_runs() {
        eprintln!("rigloop rig-host: warning: stale runs not cleaned: {e}");
    }
    remove_dead_campaign_dirs();
    let (session, _dictionary) = match open(Side::Host, listen, auth) {
        Ok(s) => s,
        Err(crate::session::SessionError::Open(detail)) => {
            return Err(RemoteError::Listen { listen: listen.to_string(), detail })
        }
        Err(e) => return Err(e.into()),
    };
    let clock = session.declare_queryable(keys::CLOCK).wait().map_err(zerr("declare_queryable"))?;
    let campaigns = session.declare_queryable(keys::CAMPAIGN).wait().map_err(zerr("declare_queryable"))?;
    let clock_stop = Arc::new(AtomicBool::new(false));
    let clock_thread = {
        let stop = clock_stop.clone();
        std::thread::spawn(move || {
            while !stop.load(Ordering::SeqCst) {
                if let Ok(Some(q)) = clock.recv_timeout(POLL) {
                    let now = monotonic_ns();
                    let _ = q.reply(keys::CLOCK, now.to_le_bytes().to_vec()).wait();
                }
            }
        })
    };
    eprintln!(
        "rigloop rig-host: listening on {listen}{}; serving campaigns until SIGINT/SIGTERM",
        if auth.is_some() { " (user/password required)" } else { "" }
    );
    let mut current: Option<(u64, Arc<AtomicBool>, std::thread::JoinHandle<()>)> = None;
    while STOP.load(Ordering::SeqCst) == 0 {
        if current.as_ref().is_some_and(|c| c.2.is_finished()) {
            if let Some((_, _, h)) = current.take() {
                let _ = h.join();
            }
        }
        let query = match campaigns.recv_timeout(POLL) {
            Ok(Some(q)) => q,
            Ok(None) => continue,
            Err(e) => return Err(RemoteError::Zenoh { op: "campaign queryable", detail: e.to_string() }),
        };
        let refuse = |code: u8, message: String| {
            eprintln!("rigloop rig-host: campaign refused: {message}");
            let r = CampaignReply { ok: false, code, message };
            let _ = query.reply(keys::CAMPAIGN, serde_json::to_vec(&r).unwrap_or_default()).wait();
        };
        // The previous campaign's workstation may ask again while its plant here is still
        // winding down: give it a moment to end before calling the host busy.
        let winding_down = Instant::now();
        while current.as_ref().is_some_and(|c| !c.2.is_finished()) && winding_down.elapsed() < HANDOVER_GRACE {
            std::thread::sleep(Duration::from_millis(20));
        }
        if current.as_ref().is_some_and(|c| c.2.is_finished()) {
            if let Some((_, _, h)) = current.take() {
                let _ = h.join();
            }
        }
        if let Some((run, _, _)) = &current {
            refuse(3, format!("it is busy with campaign {run:016x}; try again when that one ends"));
            continue;
        }
        let bytes = query.payload().map(|p| p.to_bytes().into_owned()).unwrap_or_default();
        let request = match parse_request(&bytes) {
            Ok(r) => r,
            Err(message) => {
                refuse(2, message);
                continue;
            }
        };
        let stop = Arc::new(AtomicBool::new(false));
        let run = request.settings.run_id;
        let (s, st, p) = (session.clone(), stop.clone(), plant.clone());
        let handle = std::thread::spawn(move || {
            eprintln!("rigloop rig-host: campaign {run:016x} started");
            match campaign(&s, request, &p, &st, query) {
                Ok(()) => eprintln!("rigloop rig-host: campaign {run:016x} finished"),
                // this host's own failures carry the sentence the workstation gets; here it
                // stands without the "the rig host at ..." that workstation reads
                Err(RemoteError::Host { message, .. }) => {
                    eprintln!("rigloop rig-host: campaign {run:016x} ended: {message}")
                }
                Err(e) => eprintln!("rigloop rig-host: campaign {run:016x} ended: {e}"),
            }
        });
        current = Some((run, stop, handle));
    }
    if let Some((_, stop, h)) = current.take() {
        stop.store(true, Ordering::SeqCst);
        let _ = h.join();
    }
    clock_stop.store(true, Ordering::SeqCst);
    let _ = clock_thread.join();
    let _ = session.close().wait();
    eprintln!("rigloop rig-host: stopped by signal {}", STOP.load(Ordering::SeqCst));
    Ok(())
}

/// Where the campaigns' private run directories go: `rig-host/` below the iceoryx2 base
/// directory (`RIGLOOP_IPC_ROOT`), beside the owner files that say which runs are live.
pub fn campaigns_dir() -> PathBuf {
    rigloop_runtime::base_root_dir().join("rig-host")
}

/// Removes the private run directories a killed rig host left (those of no live run).
fn remove_dead_campaign_dirs() {
    let live: Vec<u64> = rigloop_runtime::owner::find_runs()
        .map(|runs| {
            runs.into_iter().filter(|r| r.state == rigloop_runtime::owner::RunState::Live).map(|r| r.run_id).collect()
        })
        .unwrap_or_default();
    let Ok(entries) = std::fs::read_dir(campaigns_dir()) else { return };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let id = name.strip_prefix("rl").and_then(|h| u64::from_str_radix(h, 16).ok());
        if id.is_some_and(|id| !live.contains(&id)) {
            let _ = std::fs::remove_dir_all(e.path());
        }
    }
}

/// A decoded campaign request.
#[derive(Debug)]
pub struct CampaignRequest {
    /// Run settings.
    pub settings: CampaignSettings,
    /// `scenario.toml` and the hand-over files, by name.
    pub files: Vec<(String, Vec<u8>)>,
}

/// Decodes and checks a campaign request bundle; the error is one sentence.
pub fn parse_request(bytes: &[u8]) -> Result<CampaignRequest, String> {
    let files = decode_bundle(bytes).map_err(|e| e.to_string())?;
    let mut settings = None;
    let mut rest = Vec::new();
    for (name, body) in files {
        if name == "settings.json" {
            settings = Some(
                serde_json::from_slice::<CampaignSettings>(&body)
                    .map_err(|e| format!("campaign bundle: settings.json: {e}"))?,
            );
        } else if name == "scenario.toml" || HANDOVER_FILES.iter().any(|f| name == format!("pipeline/{f}")) {
            rest.push((name, body));
        } else {
            return Err(format!("campaign bundle: unexpected file {name:?}"));
        }
    }
    let settings = settings.ok_or("campaign bundle: settings.json is missing")?;
    for needed in ["scenario.toml", "pipeline/channels.json"] {
        if !rest.iter().any(|(n, _)| n == needed) {
            return Err(format!("campaign bundle: {needed} is missing"));
        }
    }
    Ok(CampaignRequest { settings, files: rest })
}

/// Removes a campaign's local state whatever happens: kills the plant if it still runs, removes
/// the local run's shared memory and the private run directory.
struct CampaignGuard {
    local_run: u64,
    dir: PathBuf,
    child: Option<std::process::Child>,
}

impl Drop for CampaignGuard {
    fn drop(&mut self) {
        if let Some(c) = &mut self.child {
            if c.try_wait().ok().flatten().is_none() {
                let _ = c.kill();
            }
            let _ = c.wait();
        }
        let _ = rigloop_runtime::cleanup(self.local_run);
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// Shared between the two relay threads: when each drive block was sent (workstation clock)
/// and received (this host's clock), in order, so each response can carry them back.
type Stamped = Arc<Mutex<VecDeque<(u64, u64)>>>;

fn campaign(
    session: &Session,
    request: CampaignRequest,
    plant: &Path,
    stop: &Arc<AtomicBool>,
    query: zenoh::query::Query,
) -> Result<(), RemoteError> {
    let s = &request.settings;
    let run = s.run_id;
    let local_run = RunIpc::fresh_run_id();
    let dir = campaigns_dir().join(format!("rl{local_run:016x}"));
    let mut guard = CampaignGuard { local_run, dir: dir.clone(), child: None };
    eprintln!("rigloop rig-host: campaign {run:016x} runs its plant over local run {local_run:016x}");
    let io = |op, path: &Path| {
        let path = path.to_path_buf();
        move |source| RemoteError::Io { op, path, source }
    };
    std::fs::create_dir_all(dir.join("pipeline")).map_err(io("creating", &dir))?;
    let _owner = rigloop_runtime::owner::RunOwner::claim(local_run, &dir)?;
    for (name, body) in &request.files {
        let p = dir.join(name);
        std::fs::write(&p, body).map_err(io("writing", &p))?;
    }
    let rundir = RunDir::new(&dir);
    let reply = |r: CampaignReply| {
        let _ = query.reply(keys::CAMPAIGN, serde_json::to_vec(&r).unwrap_or_default()).wait();
    };
    let refuse = |code, message: String| {
        reply(CampaignReply { ok: false, code, message: message.clone() });
        RemoteError::Host { rig: "this host".into(), code, message }
    };
    let scenario = match rundir.read_scenario() {
        Ok(sc) => sc,
        Err(e) => return Err(refuse(2, e.to_string())),
    };
    let channels = match rundir.read_channels() {
        Ok(c) => c,
        Err(e) => return Err(refuse(2, e.to_string())),
    };
    let args = ProcessArgs {
        run_id: local_run,
        run_dir: dir.clone(),
        mode: s.mode,
        pace: s.pace,
        wait: s.wait,
        quiet: true,
        skip_sequence: None,
        rt_priority: s.rt_priority,
        inject: Vec::new(),
    };
    let drive_spec = ServiceSpec::signal(scenario.block, channels.inputs.len());
    let response_spec = ServiceSpec::signal(scenario.block, channels.outputs.len());

    let lost = Arc::new(AtomicBool::new(false));
    let _token = session.liveliness().declare_token(keys::rig_alive(run)).wait().map_err(zerr("declare_token"))?;
    let lost_cb = lost.clone();
    let _watch = session
        .liveliness()
        .declare_subscriber(keys::workstation_alive(run))
        .callback(move |sample| {
            if sample.kind() == SampleKind::Delete {
                lost_cb.store(true, Ordering::SeqCst);
            }
        })
        .wait()
        .map_err(zerr("liveliness subscriber"))?;
    let drive_sub = session.declare_subscriber(keys::drive(run)).wait().map_err(zerr("declare_subscriber"))?;
    let publisher = |key: String| {
        session
            .declare_publisher(key)
            .congestion_control(CongestionControl::Block)
            .express(true)
            .wait()
            .map_err(zerr("declare_publisher"))
    };
    let response_pub = publisher(keys::response(run))?;
    let stats_pub = publisher(keys::plant_stats(run))?;
    let status_pub = publisher(keys::status(run))?;
    let rt_pub = publisher(keys::rt_grant(run))?;
    let rt_grant = rundir.rt_grant_json("plant");

    // The plant beats in this heartbeat file, and a plant whose beats stop (SIGSTOP, a hang) ends
    // the campaign as a local run's supervisor would: `waitpid` cannot tell a stalled plant.
    let heartbeat = Heartbeat::create(local_run)?;
    let stall_after = stall_deadline(scenario.block, scenario.dt(), (args.mode == Mode::Paced).then_some(args.pace));
    let mut watch = BeatWatch::new(Instant::now());

    let child = std::process::Command::new(plant)
        .args(args.to_args())
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .spawn()
        .map_err(|e| refuse(3, format!("cannot start {}: {e}", plant.display())))?;
    guard.child = Some(child);

    let stamped: Stamped = Arc::new(Mutex::new(VecDeque::with_capacity(64)));
    let halt = Arc::new(AtomicBool::new(false));
    let mut down = Some({
        let (halt, stamped) = (halt.clone(), stamped.clone());
        std::thread::spawn(move || relay_drive(local_run, drive_spec, &drive_sub, &stamped, &halt))
    });
    let mut up = Some({
        let (halt, stamped) = (halt.clone(), stamped.clone());
        std::thread::spawn(move || -> Result<(), RemoteError> {
            wait_matching(&response_pub, LOSS_DEADLINE);
            wait_matching(&stats_pub, LOSS_DEADLINE);
            relay_response(local_run, response_spec, &response_pub, &stats_pub, &stamped, &halt)?;
            // with --rt, the plant left what it was granted before it served a block
            if let Ok(grant) = std::fs::read(&rt_grant) {
                wait_matching(&rt_pub, LOSS_DEADLINE);
                rt_pub.put(grant).wait().map_err(zerr("put rt grant"))?;
            }
            Ok(())
        })
    });
    reply(CampaignReply { ok: true, code: 0, message: String::new() });
    // dropping the query ends it (its final message), so the answer is not held back
    drop(query);
    wait_matching(&status_pub, LOSS_DEADLINE);

    // Watch the plant, the client and the two relays.
    let mut failure: Option<(u8, String)> = None;
    let mut up_result = None;
    let mut down_result = None;
    let mut plant_status = None;
    loop {
        if plant_status.is_none() {
            if let Some(c) = guard.child.as_mut() {
                plant_status = c.try_wait().ok().flatten();
            }
            if let Some(st) = plant_status {
                if !st.success() && failure.is_none() {
                    let code = if st.code() == Some(2) { 2 } else { 3 };
                    let detail = rundir
                        .read_process_error("plant")
                        .unwrap_or_else(|| format!("the plant process ended with {st}"));
                    failure = Some((code, format!("the plant process failed: {detail}")));
                }
            }
        }
        if plant_status.is_none() && failure.is_none() {
            if let Some(silent) = watch.stalled(heartbeat.beats(Role::Plant), stall_after, Instant::now()) {
                failure = Some((
                    3,
                    format!("the plant process stalled: its heartbeat has not moved for {:.1} s", silent.as_secs_f64()),
                ));
            }
        }
        if down.as_ref().is_some_and(|h| h.is_finished()) {
            let h = down.take().expect("checked");
            down_result = Some(h.join().unwrap_or_else(|_| Err(RemoteError::Usage("drive relay panicked".into()))));
            break_on(&mut failure, down_result.as_ref());
        }
        if up.as_ref().is_some_and(|h| h.is_finished()) {
            let h = up.take().expect("checked");
            up_result = Some(h.join().unwrap_or_else(|_| Err(RemoteError::Usage("response relay panicked".into()))));
            break_on(&mut failure, up_result.as_ref());
        }
        if stop.load(Ordering::SeqCst) {
            failure = Some((3, "the rig host was stopped".into()));
        } else if lost.load(Ordering::SeqCst) && up_result.is_none() && failure.is_none() {
            failure = Some((3, "the workstation disconnected".into()));
        }
        if failure.is_some() || (up_result.is_some() && down_result.is_some() && plant_status.is_some()) {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    halt.store(true, Ordering::SeqCst);
    if let Some((code, message)) = &failure {
        let body =
            serde_json::to_vec(&CampaignReply { ok: false, code: *code, message: message.clone() }).unwrap_or_default();
        let _ = status_pub.put(body).wait();
    }
    // the guard kills the plant (if alive), removes its shared memory and the run directory
    if let Some(c) = guard.child.as_mut() {
        if failure.is_some() {
            let _ = c.kill();
        }
    }
    // threads still running see `halt` within POLL; their iceoryx2 ports must be gone before
    // the guard removes the local run's shared memory
    for h in [down.take(), up.take()].into_iter().flatten() {
        let _ = h.join();
    }
    let deadline = Instant::now() + Duration::from_secs(2);
    while Instant::now() < deadline && guard.child.as_mut().is_some_and(|c| c.try_wait().ok().flatten().is_none()) {
        std::thread::sleep(Duration::from_millis(10));
    }
    drop(guard);
    match failure {
        Some((code, message)) => Err(RemoteError::Host { rig: "this host".into(), code, message }),
        None => Ok(()),
    }
}

fn break_on(failure: &mut Option<(u8, String)>, result: Option<&Result<(), RemoteError>>) {
    if let Some(Err(e)) = result {
        if failure.is_none() {
            *failure = Some((e.exit_code(), e.to_string()));
        }
    }
}

/// Waits (checking `halt`) until `connect(timeout)` succeeds, up to the handshake timeout.
fn handshake(
    halt: &AtomicBool,
    mut connect: impl FnMut(Duration) -> Result<(), IpcError>,
) -> Result<bool, RemoteError> {
    let start = Instant::now();
    loop {
        match connect(POLL) {
            Ok(()) => return Ok(true),
            Err(IpcError::HandshakeTimeout { .. })
                if !halt.load(Ordering::SeqCst) && start.elapsed() < HANDSHAKE_TIMEOUT => {}
            Err(IpcError::HandshakeTimeout { .. }) if halt.load(Ordering::SeqCst) => return Ok(false),
            Err(e) => return Err(e.into()),
        }
    }
}

/// Drive blocks from Zenoh to the local plant, checking the workstation's sequence numbers.
fn relay_drive(
    local_run: u64,
    spec: ServiceSpec,
    sub: &zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
    stamped: &Stamped,
    halt: &AtomicBool,
) -> Result<(), RemoteError> {
    let run = RunIpc::new(local_run, "rig-host-drive")?;
    let mut drive = run.publisher(Channel::Drive, spec)?;
    if !handshake(halt, |t| drive.wait_for_peers(1, t))? {
        return Ok(());
    }
    let key = sub.key_expr().to_string();
    let mut expected = 0u64;
    while !halt.load(Ordering::SeqCst) {
        let sample = match sub.recv_timeout(POLL) {
            Ok(Some(s)) => s,
            Ok(None) => continue,
            Err(e) => return Err(RemoteError::Zenoh { op: "drive subscriber", detail: e.to_string() }),
        };
        let recv_ns = monotonic_ns();
        let bytes = sample.payload().to_bytes();
        let m = decode_block(&bytes).map_err(|source| RemoteError::Wire { key: key.clone(), source })?;
        if m.header.sequence != expected {
            return Err(IpcError::SequenceGap { service: key, expected, got: m.header.sequence }.into());
        }
        expected += 1;
        let eos = m.header.kind().ok() == Some(BlockKind::EndOfStream);
        if !eos {
            stamped.lock().map(|mut q| q.push_back((m.stamps.sent_ns, recv_ns))).ok();
        }
        drive.publish_with(|h, out| {
            *h = m.header;
            m.copy_to(out);
        })?;
        if eos {
            break;
        }
    }
    Ok(())
}

/// Response blocks and the plant's statistics from the local plant to Zenoh, until the plant
/// ends its statistics stream.
fn relay_response(
    local_run: u64,
    spec: ServiceSpec,
    response_pub: &zenoh::pubsub::Publisher<'_>,
    stats_pub: &zenoh::pubsub::Publisher<'_>,
    stamped: &Stamped,
    halt: &AtomicBool,
) -> Result<(), RemoteError> {
    let run = RunIpc::new(local_run, "rig-host-response")?;
    let mut response = run.subscriber(Channel::Response, spec)?;
    let mut stats = run.subscriber(Channel::PlantStats, ServiceSpec::records())?;
    if !handshake(halt, |t| response.wait_for_peers(1, t))? || !handshake(halt, |t| stats.wait_for_peers(1, t))? {
        return Ok(());
    }
    let mut buf = Vec::with_capacity(crate::wire::PREFIX_BYTES + spec.slice_len() * 8);
    while !halt.load(Ordering::SeqCst) {
        wait_any(&[&response, &stats], POLL)?;
        while let Some(b) = response.try_receive()? {
            let (echo_sent_ns, echo_recv_ns) = stamped.lock().ok().and_then(|mut q| q.pop_front()).unwrap_or((0, 0));
            let stamps = Stamps { sent_ns: monotonic_ns(), echo_sent_ns, echo_recv_ns };
            encode_block(&mut buf, b.header(), &stamps, b.samples());
            response_pub.put(buf.clone()).wait().map_err(zerr("put response"))?;
        }
        while let Some(b) = stats.try_receive()? {
            let stamps = Stamps { sent_ns: monotonic_ns(), ..Stamps::default() };
            encode_block(&mut buf, b.header(), &stamps, b.samples());
            stats_pub.put(buf.clone()).wait().map_err(zerr("put stats"))?;
            if b.header().kind().ok() == Some(BlockKind::EndOfStream) {
                return Ok(());
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::encode_bundle;

    #[test]
    fn requests_are_checked() {
        let settings =
            CampaignSettings { run_id: 5, mode: Mode::Free, pace: 1.0, wait: WaitMode::Spin, rt_priority: None };
        let s = serde_json::to_vec(&settings).unwrap();
        let ok = encode_bundle(&[
            ("settings.json".into(), s.clone()),
            ("scenario.toml".into(), b"x".to_vec()),
            ("pipeline/channels.json".into(), b"{}".to_vec()),
        ]);
        let r = parse_request(&ok).unwrap();
        assert_eq!(r.settings, settings);
        assert_eq!(r.files.len(), 2);
        let evil = encode_bundle(&[("settings.json".into(), s.clone()), ("../../etc/passwd".into(), vec![])]);
        assert!(parse_request(&evil).unwrap_err().contains("unexpected file"));
        let missing = encode_bundle(&[("settings.json".into(), s)]);
        assert!(parse_request(&missing).unwrap_err().contains("scenario.toml is missing"));
        assert!(parse_request(b"garbage").is_err());
    }
}
