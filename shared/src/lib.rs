//! What crosses a rigloop process boundary: scenario types, the block protocol, file formats and
//! seed-derived randomness. Every process links this crate so that type identity matches.

pub mod builtin;
pub mod clock;
pub mod convert;
pub mod csvfile;
pub mod ipc;
pub mod pipeline;
pub mod play;
pub mod rng;
pub mod rpc3;
pub mod scenario;
pub mod timehistory;

pub use timehistory::{ChannelInfo, FormatError, TimeHistory, TimeType};
