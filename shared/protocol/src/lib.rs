//! rigloop's block protocol, in one place: the header every block carries ([`BlockHeader`], with
//! its [`BlockKind`], [`Phase`](rigloop_scenario::Phase) and [`RecordKind`]), the encoding of a
//! [`PlayRequest`](rigloop_scenario::PlayRequest) into headers and back, the rows of the statistics
//! records, the services of a run and their shapes, and the command line the supervisor gives every
//! pipeline process. Plain data: the transport itself is the `rigloop-ipc` crate.
//!
//! The protocol is described in `docs/protocol.md`.

pub mod args;
pub mod fault;
pub mod header;
pub mod record;
pub mod service;

pub use args::{ArgsError, Mode, ProcessArgs, WaitMode};
pub use fault::{FaultAction, FaultSpec, FaultSpecError, Role};
pub use header::{BlockHeader, BlockKind, HeaderError};
pub use record::RecordKind;
pub use service::{Channel, ServiceSpec, BLOCK_QUEUE, PACED_AHEAD};
