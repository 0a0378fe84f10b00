//! One campaign on the rig host: its private run directory written from the request, the
//! plant started over a local iceoryx2 run of its own, the two relays, and the watch that ends
//! the campaign when the plant fails or stalls, a relay fails, the workstation disconnects or
//! the host is stopped. Whatever ends it, the plant is killed and the local run removed.

use super::campaigns_dir;
use super::relay::{relay_drive, relay_response, Stamped};
use super::request::{CampaignReply, CampaignRequest, CampaignSettings};
use crate::session::{keys, LOSS_DEADLINE};
use crate::{wait_matching, zerr, RemoteError};
use rigloop_latency::zenoh::block_publisher;
use rigloop_launch::{ProcessArgs, Role};
use rigloop_protocol::ServiceSpec;
use rigloop_rundir::RunDir;
use rigloop_runtime::heartbeat::{stall_deadline, BeatWatch, Heartbeat};
use rigloop_runtime::RunIpc;
use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use zenoh::pubsub::Publisher;
use zenoh::sample::SampleKind;
use zenoh::{Session, Wait};

/// Why a campaign ended early: the exit code the workstation should report and its sentence.
type Failure = (u8, String);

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

/// Runs campaign `request` with the plant binary `plant`, answering `query` once it runs;
/// `stop` is set when the host is stopped. An FMU plant is loaded only from `fmu_dir`
/// ([`super::fmu::resolve`]). A failure is the sentence the workstation got too.
pub(super) fn campaign(
    session: &Session,
    request: CampaignRequest,
    plant: &Path,
    fmu_dir: Option<&Path>,
    stop: &Arc<AtomicBool>,
    query: zenoh::query::Query,
) -> Result<(), RemoteError> {
    let run = request.settings.run_id;
    let local_run = RunIpc::fresh_run_id();
    let dir = campaigns_dir().join(format!("rl{local_run:016x}"));
    let mut guard = CampaignGuard { local_run, dir: dir.clone(), child: None };
    eprintln!("rigloop rig-host: campaign {run:016x} runs its plant over local run {local_run:016x}");
    let _owner = write_run_dir(&dir, local_run, &request.files)?;
    let rundir = RunDir::new(&dir);
    let reply = |r: CampaignReply| {
        let _ = query.reply(keys::CAMPAIGN, serde_json::to_vec(&r).unwrap_or_default()).wait();
    };
    let refuse = |code, message: String| {
        reply(CampaignReply { ok: false, code, message: message.clone() });
        RemoteError::Host { rig: "this host".into(), code, message }
    };
    let mut scenario = rundir.read_scenario().map_err(|e| refuse(2, e.to_string()))?;
    if scenario.model.fmu.is_some() {
        super::fmu::resolve(&mut scenario, fmu_dir, request.settings.fmu_sha256.as_deref())
            .map_err(|m| refuse(2, m))?;
        let text = toml::to_string(&scenario).map_err(|e| refuse(3, format!("scenario.toml: {e}")))?;
        let path = dir.join("scenario.toml");
        std::fs::write(&path, text).map_err(|e| refuse(3, format!("writing {}: {e}", path.display())))?;
    }
    let channels = rundir.read_channels().map_err(|e| refuse(2, e.to_string()))?;
    let args = plant_args(&request.settings, local_run, &dir);
    let links = Links::declare(session, run)?;

    // The plant beats in this heartbeat file, and a plant whose beats stop (SIGSTOP, a hang) ends
    // the campaign as a local run's supervisor would: `waitpid` cannot tell a stalled plant.
    let heartbeat = Heartbeat::create(local_run)?;
    let stall_after = stall_deadline(scenario.block, scenario.dt(), args.mode.pace(args.pace));
    let beats = BeatWatch::new(Instant::now());
    let child = std::process::Command::new(plant)
        .args(args.to_args())
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .spawn()
        .map_err(|e| refuse(3, format!("cannot start {}: {e}", plant.display())))?;
    guard.child = Some(child);

    let specs = (
        ServiceSpec::signal(scenario.block, channels.inputs.len()),
        ServiceSpec::signal(scenario.block, channels.outputs.len()),
    );
    let mut relays = Relays::start(local_run, specs, links.drive_sub, links.up, rundir.rt_grant_json("plant"));
    reply(CampaignReply { ok: true, code: 0, message: String::new() });
    // dropping the query ends it (its final message), so the answer is not held back
    drop(query);
    wait_matching(&links.status_pub, LOSS_DEADLINE);

    let mut plant = PlantWatch { guard: &mut guard, rundir: &rundir, heartbeat: &heartbeat, stall_after, beats };
    let failure = watch(&mut plant, &mut relays, stop, &links.lost);
    wind_down(&mut guard, relays, &links.status_pub, failure.as_ref());
    drop(guard);
    match failure {
        Some((code, message)) => Err(RemoteError::Host { rig: "this host".into(), code, message }),
        None => Ok(()),
    }
}

/// Writes the request's files into the campaign's private run directory `dir` and claims the
/// local run (the claim is dropped with the returned owner).
fn write_run_dir(
    dir: &Path,
    local_run: u64,
    files: &[(String, Vec<u8>)],
) -> Result<rigloop_runtime::owner::RunOwner, RemoteError> {
    let io = |op, path: &Path| {
        let path = path.to_path_buf();
        move |source| RemoteError::Io { op, path, source }
    };
    std::fs::create_dir_all(dir.join("pipeline")).map_err(io("creating", dir))?;
    let owner = rigloop_runtime::owner::RunOwner::claim(local_run, dir)?;
    for (name, body) in files {
        let p = dir.join(name);
        std::fs::write(&p, body).map_err(io("writing", &p))?;
    }
    Ok(owner)
}

/// The plant's command line for campaign settings `s` over local run `local_run` in `dir`.
fn plant_args(s: &CampaignSettings, local_run: u64, dir: &Path) -> ProcessArgs {
    ProcessArgs {
        run_id: local_run,
        run_dir: dir.to_path_buf(),
        mode: s.mode,
        pace: s.pace,
        wait: s.wait,
        quiet: true,
        skip_sequence: None,
        rt_priority: s.rt_priority,
        inject: Vec::new(),
    }
}

/// The publishers the response relay sends on.
struct UpLinks {
    response_pub: Publisher<'static>,
    stats_pub: Publisher<'static>,
    rt_pub: Publisher<'static>,
}

/// The campaign's Zenoh declarations: this host's liveliness token, the watch on the
/// workstation's, the drive subscriber and the publishers back.
struct Links {
    _token: zenoh::liveliness::LivelinessToken,
    _watch: zenoh::pubsub::Subscriber<()>,
    /// Set when the workstation's liveliness token disappears.
    lost: Arc<AtomicBool>,
    drive_sub: zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
    up: UpLinks,
    status_pub: Publisher<'static>,
}

impl Links {
    fn declare(session: &Session, run: u64) -> Result<Links, RemoteError> {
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
        let publisher = |key: String| block_publisher(session, key).map_err(zerr("declare_publisher"));
        let up = UpLinks {
            response_pub: publisher(keys::response(run))?,
            stats_pub: publisher(keys::plant_stats(run))?,
            rt_pub: publisher(keys::rt_grant(run))?,
        };
        let status_pub = publisher(keys::status(run))?;
        Ok(Links { _token, _watch, lost, drive_sub, up, status_pub })
    }
}

/// The two relay threads and what they came to.
struct Relays {
    halt: Arc<AtomicBool>,
    down: Option<JoinHandle<Result<(), RemoteError>>>,
    up: Option<JoinHandle<Result<(), RemoteError>>>,
    down_result: Option<Result<(), RemoteError>>,
    up_result: Option<Result<(), RemoteError>>,
}

impl Relays {
    /// Starts the drive relay (`specs.0`) and the response relay (`specs.1`), which, with
    /// --rt, also sends on what the plant left in `rt_grant`.
    fn start(
        local_run: u64,
        specs: (ServiceSpec, ServiceSpec),
        drive_sub: zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
        up: UpLinks,
        rt_grant: PathBuf,
    ) -> Relays {
        let stamped: Stamped = Arc::new(Mutex::new(VecDeque::with_capacity(64)));
        let halt = Arc::new(AtomicBool::new(false));
        let down = {
            let (halt, stamped) = (halt.clone(), stamped.clone());
            std::thread::spawn(move || relay_drive(local_run, specs.0, &drive_sub, &stamped, &halt))
        };
        let up = {
            let halt = halt.clone();
            std::thread::spawn(move || -> Result<(), RemoteError> {
                wait_matching(&up.response_pub, LOSS_DEADLINE);
                wait_matching(&up.stats_pub, LOSS_DEADLINE);
                relay_response(local_run, specs.1, &up.response_pub, &up.stats_pub, &stamped, &halt)?;
                // with --rt, the plant left what it was granted before it served a block
                if let Ok(grant) = std::fs::read(&rt_grant) {
                    wait_matching(&up.rt_pub, LOSS_DEADLINE);
                    up.rt_pub.put(grant).wait().map_err(zerr("put rt grant"))?;
                }
                Ok(())
            })
        };
        Relays { halt, down: Some(down), up: Some(up), down_result: None, up_result: None }
    }

    /// Collects the relays that ended; the first failure of one is the campaign's.
    fn poll(&mut self, failure: &mut Option<Failure>) {
        if self.down.as_ref().is_some_and(|h| h.is_finished()) {
            let h = self.down.take().expect("checked");
            let r = h.join().unwrap_or_else(|_| Err(RemoteError::Usage("drive relay panicked".into())));
            break_on(failure, &r);
            self.down_result = Some(r);
        }
        if self.up.as_ref().is_some_and(|h| h.is_finished()) {
            let h = self.up.take().expect("checked");
            let r = h.join().unwrap_or_else(|_| Err(RemoteError::Usage("response relay panicked".into())));
            break_on(failure, &r);
            self.up_result = Some(r);
        }
    }

    /// Both relays have ended.
    fn done(&self) -> bool {
        self.up_result.is_some() && self.down_result.is_some()
    }
}

fn break_on(failure: &mut Option<Failure>, result: &Result<(), RemoteError>) {
    if let Err(e) = result {
        if failure.is_none() {
            *failure = Some((e.exit_code(), e.to_string()));
        }
    }
}

/// The local plant of a campaign, watched for an exit and for a stall.
struct PlantWatch<'a> {
    guard: &'a mut CampaignGuard,
    rundir: &'a RunDir,
    heartbeat: &'a Heartbeat,
    stall_after: Duration,
    /// When the plant's beat counter last moved (from before its start).
    beats: BeatWatch,
}

/// Watches the plant, the workstation and the two relays until the campaign ends; returns why
/// it ended early, if it did.
fn watch(plant: &mut PlantWatch<'_>, relays: &mut Relays, stop: &AtomicBool, lost: &AtomicBool) -> Option<Failure> {
    let mut failure: Option<Failure> = None;
    let mut plant_status = None;
    loop {
        if plant_status.is_none() {
            if let Some(c) = plant.guard.child.as_mut() {
                plant_status = c.try_wait().ok().flatten();
            }
            if let Some(st) = plant_status {
                if !st.success() && failure.is_none() {
                    let code = if st.code() == Some(2) { 2 } else { 3 };
                    let detail = plant
                        .rundir
                        .read_process_error("plant")
                        .map(|e| e.message)
                        .unwrap_or_else(|| format!("the plant process ended with {st}"));
                    failure = Some((code, format!("the plant process failed: {detail}")));
                }
            }
        }
        if plant_status.is_none() && failure.is_none() {
            let beat = plant.heartbeat.beats(Role::Plant);
            if let Some(silent) = plant.beats.stalled(beat, plant.stall_after, Instant::now()) {
                let silent = silent.as_secs_f64();
                failure =
                    Some((3, format!("the plant process stalled: its heartbeat has not moved for {silent:.1} s")));
            }
        }
        relays.poll(&mut failure);
        if stop.load(Ordering::SeqCst) {
            failure = Some((3, "the rig host was stopped".into()));
        } else if lost.load(Ordering::SeqCst) && relays.up_result.is_none() && failure.is_none() {
            failure = Some((3, "the workstation disconnected".into()));
        }
        if failure.is_some() || (relays.done() && plant_status.is_some()) {
            return failure;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Ends the campaign: tells the workstation why when it failed, kills a failed campaign's
/// plant, and waits for the relays (their iceoryx2 ports must be gone before the guard removes
/// the local run's shared memory) and briefly for the plant.
fn wind_down(guard: &mut CampaignGuard, mut relays: Relays, status_pub: &Publisher<'_>, failure: Option<&Failure>) {
    relays.halt.store(true, Ordering::SeqCst);
    if let Some((code, message)) = failure {
        let body =
            serde_json::to_vec(&CampaignReply { ok: false, code: *code, message: message.clone() }).unwrap_or_default();
        let _ = status_pub.put(body).wait();
    }
    if let Some(c) = guard.child.as_mut() {
        if failure.is_some() {
            let _ = c.kill();
        }
    }
    // threads still running see `halt` within POLL
    for h in [relays.down.take(), relays.up.take()].into_iter().flatten() {
        let _ = h.join();
    }
    let deadline = Instant::now() + Duration::from_secs(2);
    while Instant::now() < deadline && guard.child.as_mut().is_some_and(|c| c.try_wait().ok().flatten().is_none()) {
        std::thread::sleep(Duration::from_millis(10));
    }
}
