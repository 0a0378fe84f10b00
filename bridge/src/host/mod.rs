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

mod campaign;
pub mod fmu;
mod relay;
mod request;

pub use request::{parse_request, CampaignReply, CampaignRequest, CampaignSettings, HANDOVER_FILES};

use crate::auth::AuthFile;
use crate::session::{keys, open, Side};
use crate::{zerr, RemoteError};
use rigloop_runtime::monotonic_ns;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use zenoh::Wait;

/// How often the relay loops look at their stop flag.
const POLL: Duration = Duration::from_millis(100);

/// How long a new campaign waits for the previous one to wind down before the host says busy.
const HANDOVER_GRACE: Duration = Duration::from_secs(3);

/// Serves campaigns on `listen` until SIGINT/SIGTERM; `bin_dir` holds `rigloop-plant`.
/// `fmu_dir` is the only directory FMU plants are loaded from (by file name; none without it).
pub fn serve(listen: &str, auth: Option<&AuthFile>, bin_dir: &Path, fmu_dir: Option<&Path>) -> Result<(), RemoteError> {
    let fmu_dir = match fmu_dir {
        Some(d) => Some(
            d.canonicalize()
                .ok()
                .filter(|c| c.is_dir())
                .ok_or_else(|| RemoteError::Usage(format!("--fmu-dir {}: is not a directory", d.display())))?,
        ),
        None => None,
    };
    let plant = bin_dir.join("rigloop-plant");
    if !plant.is_file() {
        return Err(RemoteError::Usage(format!(
            "{} is missing: build the pipeline binaries with `cargo build --release --workspace --bins`",
            plant.display()
        )));
    }
    rigloop_runtime::stop::note_stop_signals();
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
    while rigloop_runtime::stop::noted().is_none() {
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
        let (s, st, p, f) = (session.clone(), stop.clone(), plant.clone(), fmu_dir.clone());
        let handle = std::thread::spawn(move || {
            eprintln!("rigloop rig-host: campaign {run:016x} started");
            match campaign::campaign(&s, request, &p, f.as_deref(), &st, query) {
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
    eprintln!("rigloop rig-host: stopped by signal {}", rigloop_runtime::stop::noted().unwrap_or(0));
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
