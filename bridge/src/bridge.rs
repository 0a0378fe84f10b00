//! The workstation's bridge: `rigloop run --rig` starts it in the plant's place. Towards the
//! estimator and the recorder it is the plant (it subscribes to the drive service and publishes
//! the response and plant-statistics services of the local iceoryx2 run, with their own
//! sequence numbers and gap checks); towards the rig host it sends the campaign (scenario,
//! hand-over files, settings), then each drive block over Zenoh, and republishes the response
//! blocks and the real plant's statistics that come back. It measures the one-way network
//! latency of every block, with the two hosts' clock offset estimated from a few round trips
//! first, and leaves both in `pipeline/remote.json`.

use crate::auth::AuthFile;
use crate::clock::{estimate, one_way_ns, ClockOffset, ClockSample};
use crate::host::{CampaignReply, CampaignSettings, HANDOVER_FILES};
use crate::session::{keys, open, Side, LOSS_DEADLINE};
use crate::wire::{decode_next, encode_block, encode_bundle, Stamps};
use crate::{wait_matching, zerr, RemoteError};
use hdrhistogram::Histogram;
use rigloop_latency::zenoh::block_publisher;
use rigloop_launch::{ProcessArgs, WaitMode};
use rigloop_protocol::{BlockKind, Channel, ServiceSpec};
use rigloop_rundir::{RemoteReport, RemoteSummary, RunDir, TimingStats};
use rigloop_runtime::process::{check_peers, handshake, wait_until_unsubscribed};
use rigloop_runtime::{monotonic_ns, RunIpc};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::sync::Arc;
use std::time::{Duration, Instant};
use zenoh::sample::SampleKind;
use zenoh::Wait;

/// Clock round trips before the campaign.
pub const CLOCK_ROUND_TRIPS: usize = 16;

/// How long the rig host may take to start a campaign (its plant's set-up included).
const CAMPAIGN_TIMEOUT: Duration = Duration::from_secs(40);

/// Pause before asking again when a query reached no rig host ([`ask`]).
const ASK_RETRY: Duration = Duration::from_millis(200);

/// How often the loops look at their flags.
const POLL: Duration = Duration::from_millis(100);

/// What arrives from the rig host.
enum Up {
    Response(zenoh::bytes::ZBytes),
    Stats(zenoh::bytes::ZBytes),
    Status(zenoh::bytes::ZBytes),
    RtGrant(zenoh::bytes::ZBytes),
}

/// Runs the bridge of one campaign: `rig` is the rig host's locator, `args` the pipeline
/// arguments the supervisor gives every process.
pub fn relay(rig: &str, auth: Option<&AuthFile>, args: &ProcessArgs) -> Result<(), RemoteError> {
    let dir = RunDir::new(&args.run_dir);
    let scenario = dir.read_scenario()?;
    let channels = dir.read_channels()?;
    let drive_spec = ServiceSpec::signal(scenario.block, channels.inputs.len());
    let response_spec = ServiceSpec::signal(scenario.block, channels.outputs.len());
    let run_id = args.run_id;

    let (session, _d) = match open(Side::Workstation, rig, auth) {
        Ok(s) => s,
        Err(crate::session::SessionError::Open(detail)) => {
            return Err(RemoteError::Connect { rig: rig.to_string(), detail })
        }
        Err(e) => return Err(e.into()),
    };
    let _token =
        session.liveliness().declare_token(keys::workstation_alive(run_id)).wait().map_err(zerr("declare_token"))?;
    let lost = Arc::new(AtomicBool::new(false));
    let seen = Arc::new(AtomicBool::new(false));
    let (lost_cb, seen_cb) = (lost.clone(), seen.clone());
    let _watch = session
        .liveliness()
        .declare_subscriber(keys::rig_alive(run_id))
        .callback(move |s| match s.kind() {
            SampleKind::Delete => lost_cb.store(true, Ordering::SeqCst),
            SampleKind::Put => seen_cb.store(true, Ordering::SeqCst),
        })
        .wait()
        .map_err(zerr("liveliness subscriber"))?;
    let (tx, rx) = mpsc::channel::<Up>();
    let sub = |key: String, wrap: fn(zenoh::bytes::ZBytes) -> Up| {
        let tx = tx.clone();
        session
            .declare_subscriber(key)
            .callback(move |s| {
                let _ = tx.send(wrap(s.payload().clone()));
            })
            .wait()
            .map_err(zerr("declare_subscriber"))
    };
    let _s1 = sub(keys::response(run_id), Up::Response)?;
    let _s2 = sub(keys::plant_stats(run_id), Up::Stats)?;
    let _s3 = sub(keys::status(run_id), Up::Status)?;
    let _s4 = sub(keys::rt_grant(run_id), Up::RtGrant)?;
    drop(tx);
    let drive_pub = block_publisher(&session, keys::drive(run_id)).map_err(zerr("declare_publisher"))?;

    let offset = sync_clock(&session, rig)?;
    start_campaign(&session, rig, &dir, args)?;
    if !wait_matching(&drive_pub, LOSS_DEADLINE) {
        return Err(RemoteError::Lost { rig: rig.to_string(), doing: "starting the campaign" });
    }

    let halt = Arc::new(AtomicBool::new(false));
    let up = {
        let (halt, lost, rig) = (halt.clone(), lost.clone(), rig.to_string());
        let skip = args.skip_sequence;
        let rt_grant = args.rt_priority.map(|_| dir.rt_grant_json("plant"));
        std::thread::spawn(move || {
            let r = relay_up(run_id, response_spec, skip, &rx, &lost, &halt, &rig, &offset, rt_grant.as_deref());
            if r.is_err() {
                halt.store(true, Ordering::SeqCst);
            }
            r
        })
    };
    let down = relay_down(run_id, drive_spec, &drive_pub, &lost, &halt, rig);
    if down.is_err() {
        halt.store(true, Ordering::SeqCst);
    }
    let up = up.join().unwrap_or_else(|_| Err(RemoteError::Usage("the response relay panicked".into())));
    // a failure on the far side explains a local one, so it comes first
    let (hist, blocks) = match (up, down) {
        (Err(e), _) => return Err(e),
        (Ok(_), Err(e)) => return Err(e),
        (Ok(Some(h)), Ok(())) => h,
        (Ok(None), Ok(())) => {
            return Err(RemoteError::Lost { rig: rig.to_string(), doing: "waiting for the plant's last records" })
        }
    };
    let report = RemoteReport {
        remote: RemoteSummary {
            rig: rig.to_string(),
            clock_offset_ns: offset.offset_ns,
            clock_offset_uncertainty_ns: offset.uncertainty_ns,
            clock_samples: offset.samples,
            blocks,
        },
        network_latency: TimingStats::of(&hist),
    };
    dir.write_remote(&report)?;
    let _ = session.close().wait();
    Ok(())
}

/// Estimates the rig host's clock offset from [`CLOCK_ROUND_TRIPS`] queries.
fn sync_clock(session: &zenoh::Session, rig: &str) -> Result<ClockOffset, RemoteError> {
    let mut samples = Vec::with_capacity(CLOCK_ROUND_TRIPS);
    for _ in 0..CLOCK_ROUND_TRIPS {
        let t1 = monotonic_ns();
        let Some(sample) = ask(session, keys::CLOCK, None, LOSS_DEADLINE)? else { break };
        let t3 = monotonic_ns();
        let b = sample.payload().to_bytes();
        if let Ok(arr) = <[u8; 8]>::try_from(&b[..]) {
            samples.push(ClockSample { t1, t2: u64::from_le_bytes(arr), t3 });
        }
    }
    estimate(&samples).ok_or(RemoteError::NoAnswer {
        rig: rig.to_string(),
        what: "clock",
        secs: LOSS_DEADLINE.as_secs(),
    })
}

/// Sends a query on `key` and returns the first good reply, or `None` when none came within
/// `timeout`. A query that ends without any reply has reached no queryable: a session just
/// opened may not know the rig host's queryables yet, and Zenoh then ends the query at once with
/// zero replies instead of waiting (eclipse-zenoh/zenoh issues 2516 and 2767; seen here about
/// once in 30 TLS test runs). It is asked again after [`ASK_RETRY`] until the timeout. The rig
/// host answers every query it receives, so it does not see one twice.
fn ask(
    session: &zenoh::Session,
    key: &str,
    payload: Option<Vec<u8>>,
    timeout: Duration,
) -> Result<Option<zenoh::sample::Sample>, RemoteError> {
    let start = Instant::now();
    loop {
        let mut get = session
            .get(key)
            .consolidation(zenoh::query::ConsolidationMode::None)
            .timeout(timeout.saturating_sub(start.elapsed()));
        if let Some(p) = &payload {
            get = get.payload(p.clone());
        }
        let replies = get.wait().map_err(zerr("get"))?;
        match replies.recv().ok().map(|r| r.into_result()) {
            Some(Ok(sample)) => return Ok(Some(sample)),
            _ if start.elapsed() + ASK_RETRY < timeout => std::thread::sleep(ASK_RETRY),
            _ => return Ok(None),
        }
    }
}

/// Sends the campaign request and waits for the rig host's answer.
fn start_campaign(session: &zenoh::Session, rig: &str, dir: &RunDir, args: &ProcessArgs) -> Result<(), RemoteError> {
    let read =
        |p: std::path::PathBuf| std::fs::read(&p).map_err(|source| RemoteError::Io { op: "reading", path: p, source });
    let mut scenario_toml = read(dir.scenario_toml())?;
    // An FMU plant goes by file name and digest, never as a file: the rig host loads its own
    // operator's copy (crate::host::fmu).
    let mut fmu_sha256 = None;
    if let Ok(mut scenario) = dir.read_scenario() {
        if let Some(path) = scenario.model.fmu.clone() {
            let io = |source| RemoteError::Io { op: "reading", path: path.clone(), source };
            fmu_sha256 = Some(crate::host::fmu::sha256_hex(&path).map_err(io)?);
            scenario.model.fmu = path.file_name().map(std::path::PathBuf::from);
            scenario_toml =
                toml::to_string(&scenario).map_err(|e| RemoteError::Usage(format!("scenario.toml: {e}")))?.into_bytes();
        }
    }
    let settings = CampaignSettings {
        run_id: args.run_id,
        mode: args.mode,
        pace: args.pace,
        wait: args.wait,
        rt_priority: args.rt_priority,
        fmu_sha256,
    };
    let mut files = vec![
        ("settings.json".to_string(), serde_json::to_vec(&settings).unwrap_or_default()),
        ("scenario.toml".to_string(), scenario_toml),
    ];
    for f in HANDOVER_FILES {
        let p = dir.pipeline_dir().join(f);
        if p.is_file() {
            files.push((format!("pipeline/{f}"), read(p)?));
        }
    }
    let no_answer =
        || RemoteError::NoAnswer { rig: rig.to_string(), what: "campaign", secs: CAMPAIGN_TIMEOUT.as_secs() };
    let sample = ask(session, keys::CAMPAIGN, Some(encode_bundle(&files)), CAMPAIGN_TIMEOUT)?.ok_or_else(no_answer)?;
    let r: CampaignReply = serde_json::from_slice(&sample.payload().to_bytes()).map_err(|e| RemoteError::Host {
        rig: rig.to_string(),
        code: 3,
        message: format!("its answer to the campaign request is not understood: {e}"),
    })?;
    if !r.ok {
        return Err(RemoteError::Host { rig: rig.to_string(), code: r.code, message: r.message });
    }
    Ok(())
}

/// Local drive blocks to the rig host, until the estimator ends its stream.
fn relay_down(
    run_id: u64,
    spec: ServiceSpec,
    drive_pub: &zenoh::pubsub::Publisher<'_>,
    lost: &AtomicBool,
    halt: &AtomicBool,
    rig: &str,
) -> Result<(), RemoteError> {
    let run = RunIpc::new(run_id, "plant")?;
    let mut drive = run.subscriber(Channel::Drive, spec)?;
    handshake(&run, drive.service(), 1, |t| drive.wait_for_peers(1, t))?;
    let mut buf = Vec::with_capacity(crate::wire::PREFIX_BYTES + spec.slice_len() * 8);
    loop {
        if lost.load(Ordering::SeqCst) {
            return Err(RemoteError::Lost { rig: rig.to_string(), doing: "sending drive blocks" });
        }
        if halt.load(Ordering::SeqCst) {
            return Ok(());
        }
        let Some(b) = drive.receive(WaitMode::Event, Instant::now() + POLL)? else {
            check_peers(&run, "waiting for a drive block")?;
            continue;
        };
        let stamps = Stamps { sent_ns: monotonic_ns(), ..Stamps::default() };
        encode_block(&mut buf, b.header(), &stamps, b.samples());
        drive_pub.put(buf.clone()).wait().map_err(zerr("put drive"))?;
        if b.header().kind().ok() == Some(BlockKind::EndOfStream) {
            return Ok(());
        }
    }
}

/// Response blocks and plant statistics from the rig host to the local run, until the plant's
/// statistics stream ends. Returns the network-latency histogram and the response blocks seen.
#[allow(clippy::too_many_arguments)]
fn relay_up(
    run_id: u64,
    spec: ServiceSpec,
    skip_sequence: Option<u64>,
    rx: &mpsc::Receiver<Up>,
    lost: &AtomicBool,
    halt: &AtomicBool,
    rig: &str,
    offset: &ClockOffset,
    rt_grant: Option<&std::path::Path>,
) -> Result<Option<(Histogram<u64>, u64)>, RemoteError> {
    let run = RunIpc::new(run_id, "plant-response")?;
    let mut response = run.publisher(Channel::Response, spec)?;
    response.skip_sequence(skip_sequence);
    let mut stats = run.publisher(Channel::PlantStats, ServiceSpec::records())?;
    handshake(&run, response.service(), 1, |t| response.wait_for_peers(1, t))?;
    handshake(&run, stats.service(), 1, |t| stats.wait_for_peers(1, t))?;
    let mut hist = Histogram::<u64>::new_with_bounds(1, 60_000_000_000, 3).expect("valid histogram bounds");
    let (mut next_response, mut next_stats, mut blocks) = (0u64, 0u64, 0u64);
    let mut stats_done = false;
    let mut grant_done = rt_grant.is_none();
    let mut grant_wait: Option<Instant> = None;
    loop {
        if stats_done && grant_done {
            return Ok(Some((hist, blocks)));
        }
        let msg = match rx.recv_timeout(POLL) {
            Ok(m) => m,
            Err(mpsc::RecvTimeoutError::Timeout) => {
                if stats_done && grant_wait.is_some_and(|t| t.elapsed() > LOSS_DEADLINE) {
                    return Err(RemoteError::Host {
                        rig: rig.to_string(),
                        code: 3,
                        message: "its plant did not report its real-time grant".into(),
                    });
                }
                if lost.load(Ordering::SeqCst) {
                    return Err(RemoteError::Lost { rig: rig.to_string(), doing: "waiting for response blocks" });
                }
                if halt.load(Ordering::SeqCst) {
                    return Ok(None);
                }
                continue;
            }
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                return Err(RemoteError::Lost { rig: rig.to_string(), doing: "waiting for response blocks" })
            }
        };
        let recv_ns = monotonic_ns();
        match msg {
            Up::Status(p) => {
                let r: CampaignReply = serde_json::from_slice(&p.to_bytes()).unwrap_or(CampaignReply {
                    ok: false,
                    code: 3,
                    message: "the campaign failed there".into(),
                });
                return Err(RemoteError::Host { rig: rig.to_string(), code: r.code, message: r.message });
            }
            Up::Response(p) => {
                let bytes = p.to_bytes();
                let m = decode_next(&bytes, &keys::response(run_id), &mut next_response)?;
                blocks += 1;
                let drive_leg = one_way_ns(m.stamps.echo_sent_ns as i128, offset.to_local(m.stamps.echo_recv_ns));
                let response_leg = one_way_ns(offset.to_local(m.stamps.sent_ns), recv_ns as i128);
                hist.saturating_record(drive_leg.max(1));
                hist.saturating_record(response_leg.max(1));
                response.publish_with(|h, out| {
                    *h = m.header;
                    m.copy_to(out);
                })?;
            }
            Up::Stats(p) => {
                let bytes = p.to_bytes();
                let m = decode_next(&bytes, &keys::plant_stats(run_id), &mut next_stats)?;
                stats.publish_with(|h, out| {
                    *h = m.header;
                    m.copy_to(out);
                })?;
                if m.header.kind().ok() == Some(BlockKind::EndOfStream) {
                    wait_until_unsubscribed(&stats, Duration::from_secs(5));
                    stats_done = true;
                    grant_wait = Some(Instant::now());
                }
            }
            Up::RtGrant(p) => {
                if let Some(path) = rt_grant {
                    rigloop_rundir::write_atomic(path, &p.to_bytes())?;
                }
                grant_done = true;
            }
        }
    }
}
