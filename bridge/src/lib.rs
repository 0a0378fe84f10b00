//! rigloop with its rig on another host, over Zenoh: the rig host ([`host`]) runs the plant
//! process over its own local iceoryx2 run and bridges its drive and response services to Zenoh
//! key expressions of the campaign; on the workstation the bridge ([`bridge`]) takes the plant's
//! place in the three-process pipeline and carries the blocks across. The block protocol, its
//! sequence numbers and gap checks stay as they are on each host; [`wire`] is how a block
//! travels between them, [`clock`] how the two hosts' clocks are compared, [`auth`] the
//! `--auth` file and [`session`] the Zenoh configuration both sides share.
//!
//! Zenoh lives in this crate only (and its `rigloop-bridge` binary), so the other crates neither
//! link it nor pay for its build.

pub mod auth;
pub mod bench;
pub mod bridge;
pub mod clock;
pub mod host;
pub mod session;
pub mod wire;

use rigloop_runtime::IpcError;

/// Why a remote campaign or the rig host failed; each message is one sentence.
#[derive(Debug, thiserror::Error)]
pub enum RemoteError {
    /// The auth file is unusable (exit 2).
    #[error(transparent)]
    Auth(#[from] auth::AuthError),
    /// The Zenoh session could not be configured (exit 2) or opened (exit 3).
    #[error(transparent)]
    Session(#[from] session::SessionError),
    /// The workstation could not reach the rig host, or the rig host refused it.
    #[error(
        "cannot connect to the rig host at {rig} (it is not running there, or it refused these credentials): {detail}"
    )]
    Connect {
        /// The rig host's locator.
        rig: String,
        /// Zenoh's message.
        detail: String,
    },
    /// The rig host could not listen on its locator (address in use, not this host's).
    #[error("cannot listen on {listen}: {detail}")]
    Listen {
        /// The locator.
        listen: String,
        /// Zenoh's message.
        detail: String,
    },
    /// The rig host did not answer a request in time.
    #[error("the rig host at {rig} did not answer the {what} request within {secs} s")]
    NoAnswer {
        /// The rig host's locator.
        rig: String,
        /// Which request.
        what: &'static str,
        /// The timeout.
        secs: u64,
    },
    /// The rig host refused or failed the campaign (its exit code and sentence).
    #[error("the rig host at {rig}: {message}")]
    Host {
        /// The rig host's locator.
        rig: String,
        /// 2 for bad input, 3 otherwise.
        code: u8,
        /// Its sentence.
        message: String,
    },
    /// The connection to the rig host was lost, or the rig host died.
    #[error("the connection to the rig host at {rig} was lost while {doing} (detected within {} s)", session::LOSS_DEADLINE.as_secs())]
    Lost {
        /// The rig host's locator.
        rig: String,
        /// What the bridge was doing.
        doing: &'static str,
    },
    /// A block message did not decode.
    #[error("a message on {key}: {source}")]
    Wire {
        /// The key expression it came on.
        key: String,
        /// What is wrong with it.
        #[source]
        source: wire::WireError,
    },
    /// A Zenoh call failed.
    #[error("zenoh {op} failed: {detail}")]
    Zenoh {
        /// The call.
        op: &'static str,
        /// Zenoh's message.
        detail: String,
    },
    /// The local iceoryx2 side failed, or blocks were lost on the wire (a sequence gap); the
    /// transport's error is the source, so a gap's lost blocks reach the supervisor.
    #[error("{0}")]
    Ipc(#[from] IpcError),
    /// The run directory could not be read or written.
    #[error(transparent)]
    RunDir(#[from] rigloop_rundir::RunDirError),
    /// A file operation failed.
    #[error("{op} {}: {source}", path.display())]
    Io {
        /// What was attempted.
        op: &'static str,
        /// The path.
        path: std::path::PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// Bad command-line arguments (exit 2).
    #[error("{0}")]
    Usage(String),
}

impl RemoteError {
    /// The exit code: 2 for bad input, 3 for runtime failures.
    pub fn exit_code(&self) -> u8 {
        match self {
            RemoteError::Auth(_) | RemoteError::Usage(_) => 2,
            RemoteError::Session(e) => match e {
                session::SessionError::Open(_) | session::SessionError::Dictionary { .. } => 3,
                _ => 2,
            },
            RemoteError::Host { code, .. } => *code,
            RemoteError::RunDir(_) => 2,
            _ => 3,
        }
    }
}

/// Maps a Zenoh error into [`RemoteError::Zenoh`] naming the call.
pub(crate) fn zerr<E: std::fmt::Display>(op: &'static str) -> impl FnOnce(E) -> RemoteError {
    move |e| RemoteError::Zenoh { op, detail: session::plain(&e.to_string()) }
}

/// Waits up to `timeout` until `publisher` has a matching subscriber on the other host, so the
/// first message is not sent before the other side's declaration arrived.
pub(crate) fn wait_matching(publisher: &zenoh::pubsub::Publisher<'_>, timeout: std::time::Duration) -> bool {
    use zenoh::Wait as _;
    let start = std::time::Instant::now();
    loop {
        if publisher.matching_status().wait().map(|s| s.matching()).unwrap_or(false) {
            return true;
        }
        if start.elapsed() > timeout {
            return false;
        }
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
}
