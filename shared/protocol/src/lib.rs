//! rigloop's block protocol, in one place: the header every block carries ([`BlockHeader`], with
//! its [`BlockKind`], [`Phase`](rigloop_rig::Phase) and [`RecordKind`]), the encoding of a
//! [`PlayRequest`](rigloop_rig::PlayRequest) into headers and back, the rows of the statistics
//! records, and the services of a run and their shapes. Plain data: the transport itself is the
//! `rigloop-runtime` crate; the command line of a pipeline process is `rigloop-launch`.
//!
//! The protocol is described in `docs/protocol.md`.

pub mod header;
pub mod record;
pub mod service;

pub use header::{BlockHeader, BlockKind, HeaderError};
pub use record::RecordKind;
pub use service::{Channel, ServiceSpec, BLOCK_QUEUE, PACED_AHEAD};
