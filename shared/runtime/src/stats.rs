//! Statistics records from the plant and the estimator to the recorder (row layouts in
//! [`rigloop_protocol::RecordKind`]), batched into blocks of up to
//! [`RECORD_ROWS`](rigloop_protocol::record::RECORD_ROWS) rows of one kind and published on the
//! sender's own stats service (one publisher per service, so sequence numbers stay gap-free per
//! sender). Batching keeps the recorder, which blocks on events, from waking once per drive
//! block: a batch goes out at the end of every play or when the buffer is full. Nothing is
//! allocated per record.

use super::run::RunIpc;
use super::{BlockPublisher, Result};
use rigloop_protocol::record::{RECORD_COLUMNS, RECORD_ROWS};
use rigloop_protocol::{BlockHeader, Channel, RecordKind, ServiceSpec};

/// Batches records of one sender and publishes them on its stats service.
#[derive(Debug)]
pub struct StatsWriter {
    publisher: BlockPublisher,
    kind: RecordKind,
    rows: Vec<[f64; RECORD_COLUMNS]>,
}

impl StatsWriter {
    /// Creates the publisher of `channel` ([`Channel::PlantStats`] or [`Channel::EstimatorStats`]).
    pub fn new(run: &RunIpc, channel: Channel) -> Result<Self> {
        Ok(Self {
            publisher: run.publisher(channel, ServiceSpec::records())?,
            kind: RecordKind::PlantBlock,
            rows: Vec::with_capacity(RECORD_ROWS),
        })
    }

    /// The underlying publisher (for the handshake and fault injection).
    pub fn publisher(&mut self) -> &mut BlockPublisher {
        &mut self.publisher
    }

    /// Adds a row of `kind`; publishes the batch first when it is full or of another kind.
    pub fn push(&mut self, kind: RecordKind, row: [f64; RECORD_COLUMNS]) -> Result<()> {
        if !self.rows.is_empty() && (self.kind != kind || self.rows.len() == RECORD_ROWS) {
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
        let rows = &self.rows;
        let kind = self.kind;
        self.publisher.publish_with(|h, out| {
            *h = BlockHeader::records(kind, rows.len() as u32);
            for (dst, row) in out.chunks_exact_mut(RECORD_COLUMNS).zip(rows) {
                dst.copy_from_slice(row);
            }
        })?;
        self.rows.clear();
        Ok(())
    }

    /// Publishes the pending rows and the end of this sender's stream; nothing may be pushed
    /// afterwards.
    pub fn finish(&mut self) -> Result<()> {
        self.flush()?;
        self.publisher.publish_with(|h, _| *h = BlockHeader::end_of_stream())
    }
}
