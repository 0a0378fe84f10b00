//! Time-history files for rigloop: the in-memory [`TimeHistory`], RPC-III (`rpc3`) and CSV
//! (`csv`) readers and writers, conversion between them by extension (`convert`), raw
//! little-endian f64 files for hand-over between processes (`raw`) and a UTC civil date
//! (`clock`). Formats are documented in `docs/rpc3.md`. No IPC.

pub mod clock;
pub mod convert;
pub mod csv;
pub mod raw;
pub mod rpc3;
pub mod timehistory;

pub use timehistory::{ChannelInfo, FormatError, TimeHistory, TimeType};
