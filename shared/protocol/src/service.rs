//! The services of a run and their shapes: every process opening a service passes the same
//! [`ServiceSpec`], built here from the scenario's block length and channel counts.

use crate::record::{RECORD_COLUMNS, RECORD_ROWS};

/// Blocks a subscriber of the drive and response services can queue; more than [`PACED_AHEAD`].
pub const BLOCK_QUEUE: usize = 16;

/// Blocks the estimator keeps in flight ahead of the plant in paced mode.
pub const PACED_AHEAD: usize = 4;

/// Records blocks a recorder subscriber can queue.
pub const RECORD_QUEUE: usize = 256;

/// The services of a run: `rigloop/<run-id hex>/<name>`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Channel {
    /// Drive blocks from the estimator to the plant.
    Drive,
    /// Response blocks from the plant to the estimator.
    Response,
    /// The plant's statistics records.
    PlantStats,
    /// The estimator's statistics records.
    EstimatorStats,
    /// Any other service of the run (e.g. the latency benchmark's ping and pong).
    Other(&'static str),
}

impl Channel {
    /// The last element of the service name.
    pub fn as_str(&self) -> &'static str {
        match self {
            Channel::Drive => "drive",
            Channel::Response => "response",
            Channel::PlantStats => "stats/plant",
            Channel::EstimatorStats => "stats/estimator",
            Channel::Other(s) => s,
        }
    }

    /// The full service name in run `run_id`.
    pub fn service_name(&self, run_id: u64) -> String {
        format!("rigloop/{run_id:016x}/{}", self.as_str())
    }
}

/// Shape of a block service; every process opening the same service must pass the same values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ServiceSpec {
    /// Sample rows per block.
    pub block: usize,
    /// Interleaved channels per sample row.
    pub channels: usize,
    /// How many blocks a subscriber can queue; a full queue holds the publisher back (no block is
    /// ever overwritten or dropped).
    pub buffer: usize,
}

impl ServiceSpec {
    /// A drive or response service: `block` rows of `channels`, queue [`BLOCK_QUEUE`].
    pub fn signal(block: usize, channels: usize) -> Self {
        Self { block, channels, buffer: BLOCK_QUEUE }
    }

    /// A statistics service.
    pub fn records() -> Self {
        Self { block: RECORD_ROWS, channels: RECORD_COLUMNS, buffer: RECORD_QUEUE }
    }

    /// The fixed payload length in `f64` values: `block * channels`.
    pub fn slice_len(&self) -> usize {
        self.block * self.channels
    }
}
