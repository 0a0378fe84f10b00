//! Timing and convergence records from the plant and the estimator to the recorder.
//!
//! Records are rows of [`STATS_COLUMNS`] `f64` values (integers up to 2^53 are exact), batched
//! into blocks of up to [`STATS_ROWS`] rows and published on the sender's own stats service (one
//! publisher per service, so sequence numbers stay gap-free per sender). The block header's
//! `phase` field names the record kind (`KIND_*`). Batching keeps the recorder, which blocks on
//! events, from waking once per drive block: a batch goes out at the end of every play or when
//! the buffer is full. Nothing is allocated per record.

use super::run::{Channel, RunIpc, ServiceSpec};
use super::{BlockHeader, BlockPublisher, Result};

/// Rows per stats block.
pub const STATS_ROWS: usize = 256;
/// Values per row.
pub const STATS_COLUMNS: usize = 4;

/// The plant's stats service.
pub const PLANT_STATS: Channel = Channel::Other("stats/plant");
/// The estimator's stats service.
pub const ESTIMATOR_STATS: Channel = Channel::Other("stats/estimator");

/// Kind: one row per drive block the plant processed:
/// `[drive_latency_ns, compute_ns, lateness_ns (-1 in free mode), deadline_miss (0 or 1)]`.
pub const KIND_PLANT_BLOCK: u32 = 10;
/// Kind: one row per response block the estimator received: `[response_latency_ns, 0, 0, 0]`.
pub const KIND_RESPONSE: u32 = 11;
/// Kind: one row per iteration and output channel:
/// `[iteration, channel index, error_pct, correction_ns]`.
pub const KIND_CONVERGENCE: u32 = 12;

/// The shape of every stats service.
pub fn stats_spec() -> ServiceSpec {
    ServiceSpec { block: STATS_ROWS, channels: STATS_COLUMNS, buffer: 256 }
}

/// Batches records of one sender and publishes them on its stats service.
#[derive(Debug)]
pub struct StatsWriter {
    publisher: BlockPublisher,
    kind: u32,
    rows: Vec<[f64; STATS_COLUMNS]>,
}

impl StatsWriter {
    /// Creates the publisher of `channel` (one of [`PLANT_STATS`], [`ESTIMATOR_STATS`]).
    pub fn new(run: &RunIpc, channel: Channel) -> Result<Self> {
        Ok(Self {
            publisher: run.publisher(channel, stats_spec())?,
            kind: KIND_PLANT_BLOCK,
            rows: Vec::with_capacity(STATS_ROWS),
        })
    }

    /// The underlying publisher (for the handshake).
    pub fn publisher(&self) -> &BlockPublisher {
        &self.publisher
    }

    /// Adds a row of `kind`; publishes the batch first when it is full or of another kind.
    pub fn push(&mut self, kind: u32, row: [f64; STATS_COLUMNS]) -> Result<()> {
        if !self.rows.is_empty() && (self.kind != kind || self.rows.len() == STATS_ROWS) {
            self.flush()?;
        }
        self.kind = kind;
        self.rows.push(row);
        Ok(())
    }

    /// Publishes the pending rows, if any.
    pub fn flush(&mut self) -> Result<()> {
        if self.rows.is_empty() {
            return Ok(());
        }
        self.send(0)
    }

    /// Publishes the pending rows and an end-of-run marker; nothing may be pushed afterwards.
    pub fn finish(&mut self) -> Result<()> {
        self.flush()?;
        self.send(BlockHeader::FLAG_END_OF_RUN)
    }

    fn send(&mut self, flags: u32) -> Result<()> {
        let rows = &self.rows;
        let kind = self.kind;
        self.publisher.publish_with(|h, out| {
            h.phase = kind;
            h.flags = flags;
            h.valid_samples = rows.len() as u32;
            for (dst, row) in out.chunks_exact_mut(STATS_COLUMNS).zip(rows) {
                dst.copy_from_slice(row);
            }
        })?;
        self.rows.clear();
        Ok(())
    }
}
