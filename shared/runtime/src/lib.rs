//! rigloop over iceoryx2: the block protocol (`rigloop-protocol`) carried in zero-copy shared
//! memory, and everything a pipeline process needs around it.
//!
//! Layout of one block on the wire: an iceoryx2 publish-subscribe sample whose *user header* is a
//! [`BlockHeader`] and whose payload is an `[f64]` slice of the fixed length `block * channels`
//! (samples in time order, channels interleaved). The user header lives in the same shared-memory
//! chunk as the payload, so a block is one allocation, one loan and one pointer hand-over; the
//! fixed slice length (the publisher's `initial_max_slice_len`) keeps every chunk the same size so
//! the data segment never has to grow. A cycle's partial last block uses the same length and says
//! in `valid_samples` how many sample rows are meaningful; the rest is zeroed.
//!
//! Isolation: every run gets its own iceoryx2 config with a unique `global.prefix`
//! (`rl<16 hex digits of the run id>_`) and its own root path (`<tmp>/rigloop-ipc/rl<hex>/`),
//! built explicitly so that no `config/iceoryx2.toml` in the working directory is ever picked
//! up. [`cleanup`] removes everything a run left in `/dev/shm` and its root path.
//!
//! Modules: [`run`] (a run's config, node, liveness and clean-up), [`block`] (publisher and
//! subscriber), [`stats`] (batched statistics records), [`process`] (what every pipeline
//! process does around its loop: arguments, parent death, pinning, handshake), [`runtime`] (the
//! block loops: serving a [`runtime::BlockTask`] and streaming plays to it), [`heartbeat`]
//! (progress counters the supervisor watches for stalls), [`deadlines`] (the time limits both
//! share), [`owner`] (which runs are alive, and cleaning up the dead ones), [`inject`]
//! (`--inject` faults), [`wait`] (how a loop waits for its deadline and its peer, and what
//! the kernel granted).

pub mod block;
pub mod deadlines;
pub mod heartbeat;
pub mod inject;
pub mod owner;
pub mod process;
pub mod realtime;
pub mod run;
pub mod runtime;
pub mod stats;
pub mod stop;
pub mod wait;

pub use block::{wait_any, Block, BlockPublisher, BlockSubscriber};
pub use owner::cleanup_stale_runs;
pub use rigloop_launch::WaitMode;
pub use rigloop_protocol::{BlockHeader, Channel, ServiceSpec};
pub use run::{
    base_root_dir, cleanup, monotonic_ns, prefix_for, root_dir_for, CleanupReport, PeerInfo, RunIpc, ROOT_ENV,
};

/// Errors of the transport layer; each message is one sentence naming what failed.
#[derive(Debug, thiserror::Error)]
pub enum IpcError {
    /// An iceoryx2 call failed; `op` names the call, `source` is iceoryx2's error.
    #[error("iceoryx2 call {op} failed: {source}")]
    Iceoryx {
        /// The iceoryx2 operation that failed.
        op: &'static str,
        /// iceoryx2's error.
        #[source]
        source: BoxedError,
    },
    /// A name (service, node, path, prefix) was rejected by iceoryx2.
    #[error("the name {name:?} is not valid for iceoryx2: {source}")]
    InvalidName {
        /// The rejected name.
        name: String,
        /// Why iceoryx2 rejected it.
        #[source]
        source: BoxedError,
    },
    /// The subscriber saw a sequence number other than the one it expected, so blocks were lost.
    #[error("sequence gap on service {service}: expected block {expected}, got {got}")]
    SequenceGap {
        /// The service on which the gap occurred.
        service: String,
        /// The sequence number that should have arrived.
        expected: u64,
        /// The sequence number that did arrive.
        got: u64,
    },
    /// A received block's payload length differs from the service's fixed `block * channels`.
    #[error("block on service {service} has {got} payload values, expected {expected}")]
    PayloadLength {
        /// The service on which the block arrived.
        service: String,
        /// The expected slice length.
        expected: usize,
        /// The received slice length.
        got: usize,
    },
    /// The header written by the caller is inconsistent (e.g. more valid samples than the block).
    #[error("invalid block header for service {service}: {reason}")]
    InvalidHeader {
        /// The service the block was meant for.
        service: String,
        /// What is wrong with it.
        reason: String,
    },
    /// The expected number of peers did not connect before the handshake timeout.
    #[error("handshake on service {service} timed out: {found} of {expected} peers connected")]
    HandshakeTimeout {
        /// The service on which the handshake ran.
        service: String,
        /// How many peers were expected.
        expected: usize,
        /// How many were connected when the timeout hit.
        found: usize,
    },
    /// A wait was ended by SIGINT or SIGTERM (iceoryx2 signal handling).
    #[error("waiting on service {service} was interrupted by a termination signal")]
    Interrupted {
        /// The service that was being waited on.
        service: String,
    },
    /// A file-system operation during set-up or cleanup failed.
    #[error("{op} {path} failed: {source}")]
    Io {
        /// What was attempted.
        op: &'static str,
        /// The path involved.
        path: String,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// A peer process of the run died (detected after a receive deadline passed).
    #[error("the {who} process of the run died while {doing}")]
    PeerDied {
        /// Which peer(s): node names, comma separated.
        who: String,
        /// What this process was doing.
        doing: String,
    },
    /// A block arrived that does not fit the protocol at this point (wrong play, block or shape).
    #[error("protocol error on service {service}: {reason}")]
    Protocol {
        /// The service on which the block arrived.
        service: String,
        /// What was expected and what came.
        reason: String,
    },
    /// A received header holds values the protocol does not define.
    #[error("bad block header on service {service}: {source}")]
    Header {
        /// The service on which the block arrived.
        service: String,
        /// What is wrong with it.
        #[source]
        source: rigloop_protocol::HeaderError,
    },
}

impl IpcError {
    /// Blocks lost when this is a [`IpcError::SequenceGap`] (`got - expected`), else `None`.
    pub fn lost_blocks(&self) -> Option<u64> {
        match self {
            IpcError::SequenceGap { expected, got, .. } => Some(got.saturating_sub(*expected)),
            _ => None,
        }
    }
}

/// Blocks lost according to `error` or the first of its sources that is an [`IpcError`]
/// sequence gap (see [`IpcError::lost_blocks`]); `None` when no gap is in the chain. This is how
/// a pipeline process tells its supervisor, in typed form, that blocks were lost.
pub fn lost_blocks(error: &(dyn std::error::Error + 'static)) -> Option<u64> {
    std::iter::successors(Some(error), |e| e.source())
        .find_map(|e| e.downcast_ref::<IpcError>())
        .and_then(IpcError::lost_blocks)
}

/// Shorthand for results of this module.
pub type Result<T, E = IpcError> = std::result::Result<T, E>;

/// An error of a lower layer (iceoryx2's many error types), kept whole as a source.
pub type BoxedError = Box<dyn std::error::Error + Send + Sync + 'static>;

/// Maps an iceoryx2 error into [`IpcError::Iceoryx`] naming the operation.
pub(crate) fn ice<E: std::error::Error + Send + Sync + 'static>(op: &'static str) -> impl FnOnce(E) -> IpcError {
    move |e| IpcError::Iceoryx { op, source: Box::new(e) }
}

/// Maps iceoryx2's rejection of `name` into [`IpcError::InvalidName`].
pub(crate) fn invalid_name<E: std::error::Error + Send + Sync + 'static>(
    name: &str,
) -> impl FnOnce(E) -> IpcError + '_ {
    move |e| IpcError::InvalidName { name: name.to_string(), source: Box::new(e) }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A process's error wrapping the transport's, as the pipeline processes' errors do.
    #[derive(Debug, thiserror::Error)]
    enum Wrapper {
        #[error("{0}")]
        Ipc(#[from] IpcError),
        #[error("rig failure: {0}")]
        Boxed(#[source] BoxedError),
    }

    fn gap(expected: u64, got: u64) -> IpcError {
        IpcError::SequenceGap { service: "s".into(), expected, got }
    }

    #[test]
    fn lost_blocks_are_found_through_the_sources() {
        assert_eq!(gap(3, 4).lost_blocks(), Some(1));
        assert_eq!(lost_blocks(&gap(7, 12)), Some(5));
        assert_eq!(lost_blocks(&Wrapper::Ipc(gap(2, 4))), Some(2));
        assert_eq!(lost_blocks(&Wrapper::Boxed(Box::new(gap(0, 3)))), Some(3));
        let other = IpcError::Interrupted { service: "s".into() };
        assert_eq!(other.lost_blocks(), None);
        assert_eq!(lost_blocks(&Wrapper::Ipc(other)), None);
        assert_eq!(lost_blocks(&Wrapper::Boxed("not the transport".into())), None);
    }
}
