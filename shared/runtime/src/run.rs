//! Per-run iceoryx2 set-up: isolated [`Config`], the process's [`Node`], service names, peer
//! liveness and cleanup of everything a run leaves in `/dev/shm` and its root path.

use std::path::{Path as StdPath, PathBuf};

use iceoryx2::config::Config;
use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;

use super::{ice, invalid_name, IpcError, Result};
use rigloop_protocol::Channel;

/// Environment variable that overrides the base directory under which every run's iceoryx2 root
/// path is created (default: `<std::env::temp_dir()>/rigloop-ipc`).
pub const ROOT_ENV: &str = "RIGLOOP_IPC_ROOT";

/// Where `/dev/shm`-style POSIX shared memory objects appear on Linux.
pub(crate) const SHM_DIR: &str = "/dev/shm";

/// One node (process or thread) seen in a run: its iceoryx2 node name and process id.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PeerInfo {
    /// The node name given to [`RunIpc::new`] (empty when the node's details were unreadable).
    pub name: String,
    /// The node's process id (0 when unknown).
    pub pid: i32,
}

/// What [`cleanup`] removed.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct CleanupReport {
    /// Number of `/dev/shm` entries removed.
    pub shm_removed: usize,
    /// Whether the run's root directory existed and was removed.
    pub root_removed: bool,
}

/// A process's (or thread's) membership in one run: the isolated config and its node.
///
/// Ports created from it ([`BlockPublisher`](crate::BlockPublisher),
/// [`BlockSubscriber`](crate::BlockSubscriber)) are neither `Send` nor `Sync`;
/// create them on the thread that uses them. Dropping all ports and the `RunIpc` releases the
/// iceoryx2 resources; [`cleanup`] then removes the files left behind (root directories).
pub struct RunIpc {
    run_id: u64,
    config: Config,
    node: Node<ipc::Service>,
}

impl std::fmt::Debug for RunIpc {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RunIpc")
            .field("run_id", &format_args!("{:016x}", self.run_id))
            .field("node", &self.node.name().as_str())
            .finish()
    }
}

/// The iceoryx2 file prefix of a run: `rl<16 hex digits>_`.
pub fn prefix_for(run_id: u64) -> String {
    format!("rl{run_id:016x}_")
}

/// The base directory holding the root paths of all runs (see [`ROOT_ENV`]).
pub fn base_root_dir() -> PathBuf {
    match std::env::var_os(ROOT_ENV) {
        Some(p) if !p.is_empty() => PathBuf::from(p),
        _ => std::env::temp_dir().join("rigloop-ipc"),
    }
}

/// The iceoryx2 root path of a run: `<base>/rl<hex>/`.
pub fn root_dir_for(run_id: u64) -> PathBuf {
    base_root_dir().join(format!("rl{run_id:016x}"))
}

/// `CLOCK_MONOTONIC` in nanoseconds; the same clock in every process on the machine, so header
/// timestamps can be compared across processes.
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: `ts` is a valid, writable timespec; CLOCK_MONOTONIC is always supported on Linux.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    if rc != 0 {
        return 0;
    }
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

fn io_err<'a>(op: &'static str, path: &'a StdPath) -> impl FnOnce(std::io::Error) -> IpcError + 'a {
    move |source| IpcError::Io { op, path: path.display().to_string(), source }
}

impl RunIpc {
    /// Builds the isolated iceoryx2 config of a run: defaults (never a config file), the run's
    /// prefix and root path. Creates the root directory.
    pub fn config_for(run_id: u64) -> Result<Config> {
        let root = root_dir_for(run_id);
        std::fs::create_dir_all(&root).map_err(io_err("creating", &root))?;
        let mut config = Config::default();
        let prefix = prefix_for(run_id);
        config.global.prefix = FileName::new(prefix.as_bytes()).map_err(invalid_name(&prefix))?;
        let mut root_str = root.display().to_string();
        if !root_str.ends_with('/') {
            root_str.push('/');
        }
        let root_path = Path::new(root_str.as_bytes()).map_err(invalid_name(&root_str))?;
        config.global.set_root_path(&root_path);
        Ok(config)
    }

    /// Joins run `run_id` as node `node_name` with iceoryx2 signal handling disabled (the
    /// supervisor owns SIGINT/SIGTERM; waits end by deadline, not by signal).
    pub fn new(run_id: u64, node_name: &str) -> Result<Self> {
        Self::with_signal_handling(run_id, node_name, SignalHandlingMode::Disabled)
    }

    /// Like [`RunIpc::new`], choosing iceoryx2's signal handling: with
    /// `HandleTerminationRequests` iceoryx2 installs SIGINT/SIGTERM handlers on the first wait, and
    /// event-mode receives then end with [`IpcError::Interrupted`].
    pub fn with_signal_handling(run_id: u64, node_name: &str, mode: SignalHandlingMode) -> Result<Self> {
        let config = Self::config_for(run_id)?;
        let name = NodeName::new(node_name).map_err(invalid_name(node_name))?;
        let node = NodeBuilder::new()
            .name(&name)
            .config(&config)
            .signal_handling_mode(mode)
            .create::<ipc::Service>()
            .map_err(ice("NodeBuilder::create"))?;
        Ok(Self { run_id, config, node })
    }

    /// A run id unlikely to collide with any other run on the machine (pid, monotonic time and a
    /// process-local counter mixed together).
    pub fn fresh_run_id() -> u64 {
        use std::sync::atomic::{AtomicU64, Ordering};
        static COUNTER: AtomicU64 = AtomicU64::new(0);
        let c = COUNTER.fetch_add(1, Ordering::Relaxed);
        // mixed so that nearby inputs give unrelated ids
        rigloop_scenario::rng::mix64((std::process::id() as u64) << 40 ^ monotonic_ns() ^ c.rotate_left(20))
    }

    /// The run id this node belongs to.
    pub fn run_id(&self) -> u64 {
        self.run_id
    }

    /// The underlying iceoryx2 node (for services this module does not wrap).
    pub fn node(&self) -> &Node<ipc::Service> {
        &self.node
    }

    /// The run's isolated iceoryx2 config.
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// The full service name of `channel` in this run: `rigloop/<run-id hex>/<channel>`.
    pub fn service_name(&self, channel: Channel) -> String {
        channel.service_name(self.run_id)
    }

    /// Other nodes of this run whose process is alive.
    pub fn alive_peers(&self) -> Result<Vec<PeerInfo>> {
        let own = *self.node.id();
        let mut alive = Vec::new();
        Node::<ipc::Service>::list(&self.config, |state| {
            if let NodeState::Alive(view) = &state {
                if *view.id() != own {
                    alive.push(peer_info(view.details()));
                }
            }
            CallbackProgression::Continue
        })
        .map_err(ice("Node::list"))?;
        Ok(alive)
    }

    /// Nodes of this run whose process died without cleaning up (e.g. SIGKILL); their stale
    /// resources are removed (`try_cleanup_dead_nodes`) before returning.
    ///
    /// A caller whose receive deadline passed calls this to tell "peer died" (non-empty) from
    /// "peer slow" (empty). Only other processes can be detected: a thread's node is alive as long
    /// as its process is.
    pub fn dead_peers(&self) -> Result<Vec<PeerInfo>> {
        let dead = self.list_dead()?;
        if !dead.is_empty() {
            // Cleaning a freshly killed node sometimes takes more than one pass (measured: a
            // first pass can fail, or succeed and leave the node still listed as dead); repeat
            // until no dead node is listed, a bounded number of times.
            for _ in 0..10 {
                self.node.blocking_cleanup_dead_nodes(std::time::Duration::from_millis(50));
                if self.list_dead()?.is_empty() {
                    break;
                }
                std::thread::sleep(std::time::Duration::from_millis(2));
            }
        }
        Ok(dead)
    }
}

impl RunIpc {
    fn list_dead(&self) -> Result<Vec<PeerInfo>> {
        let mut dead = Vec::new();
        Node::<ipc::Service>::list(&self.config, |state| {
            if let NodeState::Dead(view) = &state {
                dead.push(peer_info(view.details()));
            }
            CallbackProgression::Continue
        })
        .map_err(ice("Node::list"))?;
        Ok(dead)
    }
}

fn peer_info(details: &Option<iceoryx2::node::NodeDetails>) -> PeerInfo {
    match details {
        Some(d) => PeerInfo { name: d.name().as_str().to_string(), pid: d.process_id().value() },
        None => PeerInfo { name: String::new(), pid: 0 },
    }
}

/// Removes everything run `run_id` left behind: every `/dev/shm` entry with the run's prefix and
/// the run's root directory.
///
/// Call it only when no process of the run is still using it: at the end of a run (after every
/// child exited, also after a crash) or for leftovers (see [`cleanup_stale_runs`](crate::owner::cleanup_stale_runs)).
pub fn cleanup(run_id: u64) -> Result<CleanupReport> {
    let prefix = prefix_for(run_id);
    let mut report = CleanupReport::default();
    let shm = StdPath::new(SHM_DIR);
    if let Ok(entries) = std::fs::read_dir(shm) {
        for entry in entries.flatten() {
            let name = entry.file_name();
            if name.to_string_lossy().starts_with(&prefix) {
                let path = entry.path();
                match std::fs::remove_file(&path) {
                    Ok(()) => report.shm_removed += 1,
                    Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                    Err(e) => return Err(io_err("removing", &path)(e)),
                }
            }
        }
    }
    let root = root_dir_for(run_id);
    match std::fs::remove_dir_all(&root) {
        Ok(()) => report.root_removed = true,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => return Err(io_err("removing", &root)(e)),
    }
    Ok(report)
}

/// Parses `rl<16 hex>` (optionally followed by `_...`) into a run id.
pub(crate) fn parse_run_dir_name(name: &str) -> Option<u64> {
    let hex = name.strip_prefix("rl")?.get(..16)?;
    let rest = &name[2 + 16..];
    if !(rest.is_empty() || rest.starts_with('_')) {
        return None;
    }
    u64::from_str_radix(hex, 16).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn run_dir_names_parse() {
        assert_eq!(parse_run_dir_name("rl00000000000000ff"), Some(255));
        assert_eq!(parse_run_dir_name("rl00000000000000ff_abc"), Some(255));
        assert_eq!(parse_run_dir_name("rl00000000000000ffx"), None);
        assert_eq!(parse_run_dir_name("iox2_abc"), None);
        assert_eq!(prefix_for(255), "rl00000000000000ff_");
    }
}
