//! The iceoryx2 transport layer: the block protocol of DESIGN section 3 and the per-run isolation
//! of every shared-memory resource.
//!
//! Layout of one block on the wire: an iceoryx2 publish-subscribe sample whose *user header* is a
//! [`BlockHeader`] and whose payload is an `[f64]` slice of the fixed length `block * channels`
//! (samples in time order, channels interleaved). The user header lives in the same shared-memory
//! chunk as the payload, so a block is one allocation, one loan and one pointer hand-over; the
//! fixed slice length (the publisher's `initial_max_slice_len`) keeps every chunk the same size so
//! the data segment never has to grow. A cycle's partial last block uses the same length and says
//! in [`BlockHeader::valid_samples`] how many sample rows are meaningful; the rest is zeroed.
//!
//! Isolation: every run gets its own iceoryx2 [`Config`](iceoryx2::config::Config) with a unique
//! `global.prefix` (`rl<16 hex digits of the run id>_`) and its own root path
//! (`<tmp>/rigloop-ipc/rl<hex>/`), built explicitly so that no `config/iceoryx2.toml` in the working
//! directory is ever picked up. [`cleanup`] removes everything a run left in `/dev/shm` and its root
//! path, and [`cleanup_stale_runs`] does so for every run whose nodes are all dead.

pub mod bench;
mod block;
mod run;
pub mod stats;

pub use block::{wait_any, Block, BlockPublisher, BlockSubscriber, WaitMode};
pub use run::{
    base_root_dir, cleanup, cleanup_stale_runs, monotonic_ns, prefix_for, root_dir_for, Channel, CleanupReport,
    PeerInfo, RunIpc, ServiceSpec, ROOT_ENV,
};

use iceoryx2::prelude::*;

/// Environment variable read once when a [`BlockPublisher`] is created: when set to `N`, that
/// publisher skips sequence number `N`, so tests can force a [`IpcError::SequenceGap`].
pub const TEST_SKIP_SEQUENCE_ENV: &str = "RIGLOOP_TEST_SKIP_SEQUENCE";

/// The header every block carries, placed in the iceoryx2 user header of the sample.
///
/// `#[repr(C)]` and [`ZeroCopySend`] so that every process (all link this crate) sees the same
/// layout; iceoryx2 checks type identity by the type name, size and alignment when a service is
/// opened. All fields are plain integers so any bit pattern is valid.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
pub struct BlockHeader {
    /// The run this block belongs to; equal to the run id of the [`RunIpc`] that published it.
    pub run_id: u64,
    /// Drive cycle (iteration) number the block belongs to.
    pub cycle: u32,
    /// What the block carries: one of the `PHASE_*` constants.
    pub phase: u32,
    /// Repetition of the cycle (e.g. averages during identification).
    pub repetition: u32,
    /// Index of this block within its cycle, starting at 0.
    pub block_index: u32,
    /// Number of blocks the cycle consists of.
    pub blocks_per_cycle: u32,
    /// Number of valid sample rows in the payload (`<= block`); the last block of a cycle may be
    /// partial.
    pub valid_samples: u32,
    /// Number of interleaved channels per sample row; set by the publisher.
    pub channels: u32,
    /// Unmeasured lead-in repetitions of the play this block belongs to (so the plant can start
    /// the play, [`crate::play::PlayRequest`], from the first block alone).
    pub lead_in: u32,
    /// Measured repetitions of the play this block belongs to.
    pub measured: u32,
    /// Explicit padding so the layout has no implicit holes; always 0.
    pub reserved: u32,
    /// Per-service sequence number assigned by the publisher, starting at 0, without gaps.
    pub sequence: u64,
    /// `CLOCK_MONOTONIC` time in ns just before the block was handed to iceoryx2 (see
    /// [`monotonic_ns`]); the same clock in every process, so receivers can compute latency.
    pub publish_ns: u64,
    /// Bit set of `FLAG_*` constants.
    pub flags: u32,
    /// Explicit tail padding; always 0.
    pub reserved2: u32,
}

impl BlockHeader {
    /// Phase: the block carries target samples.
    pub const PHASE_TARGET: u32 = 0;
    /// Phase: the block belongs to system identification.
    pub const PHASE_IDENTIFICATION: u32 = 1;
    /// Phase: the block belongs to an iteration (drive correction) cycle.
    pub const PHASE_ITERATION: u32 = 2;
    /// Phase: control traffic or handshake, not signal data.
    pub const PHASE_CONTROL: u32 = 3;
    /// Flag: this is the last block of its cycle.
    pub const FLAG_LAST_BLOCK_OF_CYCLE: u32 = 1 << 0;
    /// Flag: the publisher sends nothing more in this run.
    pub const FLAG_END_OF_RUN: u32 = 1 << 1;
    /// Flag (response blocks): the plant state diverged during this play; the payload is zero.
    pub const FLAG_DIVERGED: u32 = 1 << 2;

    /// True when `flag` (one of the `FLAG_*` constants) is set.
    pub fn has_flag(&self, flag: u32) -> bool {
        self.flags & flag != 0
    }
}

/// Errors of the transport layer; each message is one sentence naming what failed.
#[derive(Debug, thiserror::Error)]
pub enum IpcError {
    /// An iceoryx2 call failed; `op` names the call, `detail` carries iceoryx2's error.
    #[error("iceoryx2 call {op} failed: {detail}")]
    Iceoryx {
        /// The iceoryx2 operation that failed.
        op: &'static str,
        /// iceoryx2's error, formatted.
        detail: String,
    },
    /// A name (service, node, path, prefix) was rejected by iceoryx2.
    #[error("the name {name:?} is not valid for iceoryx2: {detail}")]
    InvalidName {
        /// The rejected name.
        name: String,
        /// Why iceoryx2 rejected it.
        detail: String,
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
    /// The latency benchmark could not run (bad option, pong process failure, protocol error).
    #[error("latency benchmark failed: {0}")]
    Bench(String),
}

/// Shorthand for results of this module.
pub type Result<T, E = IpcError> = std::result::Result<T, E>;

/// Maps an iceoryx2 error (any `Debug` type) into [`IpcError::Iceoryx`] naming the operation.
pub(crate) fn ice<E: core::fmt::Debug>(op: &'static str) -> impl FnOnce(E) -> IpcError {
    move |e| IpcError::Iceoryx { op, detail: format!("{e:?}") }
}
