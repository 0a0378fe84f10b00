//! The header of every block, and the encoding of a play into headers.
//!
//! A drive cycle of a play travels as `blocks_per_cycle` blocks per repetition; every block's
//! header names the play (phase, cycle, lead-in and measured repetitions), so a receiver can
//! start the play from its first block alone, and the response block echoes the drive block's
//! header, so the sender can check that what comes back is what it asked for.

use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;
use rigloop_rig::{Phase, PlayRequest};

use crate::record::RecordKind;

/// What a block carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum BlockKind {
    /// Samples of a play (drive or response rows).
    Signal = 0,
    /// The sender publishes nothing more in this run; no payload.
    EndOfStream = 1,
    /// Statistics rows of one [`RecordKind`] for the recorder.
    Records = 2,
}

/// A header that does not fit the protocol.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum HeaderError {
    /// A field holds a value the protocol does not define.
    #[error("header field {field} holds {value}, which the protocol does not define")]
    Unknown {
        /// The field.
        field: &'static str,
        /// Its value.
        value: u32,
    },
    /// The fields contradict each other.
    #[error("inconsistent header: {0}")]
    Inconsistent(String),
}

/// The header every block carries, placed in the iceoryx2 user header of the sample.
///
/// `#[repr(C)]` and [`ZeroCopySend`] so that every process (all link this crate) sees the same
/// layout; iceoryx2 checks type identity by the type name, size and alignment when a service is
/// opened. All fields are plain integers so any bit pattern is valid; the typed accessors
/// ([`BlockHeader::kind`], [`BlockHeader::phase`], [`BlockHeader::record_kind`],
/// [`BlockHeader::play_request`]) say when a value is not one the protocol defines.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
pub struct BlockHeader {
    /// The run this block belongs to; set by the publisher.
    pub run_id: u64,
    /// Per-service sequence number assigned by the publisher, from 0, without gaps.
    pub sequence: u64,
    /// `CLOCK_MONOTONIC` time in ns just before the block was handed over (the same clock in
    /// every process of the machine, so receivers can compute latency).
    pub publish_ns: u64,
    /// A [`BlockKind`].
    pub kind: u32,
    /// Signal blocks: the play's [`Phase`].
    pub phase: u32,
    /// Signal blocks: the play's cycle (input or realisation in identification, iteration).
    pub cycle: u32,
    /// Signal blocks: repetition of the cycle within the play (lead-in ones first).
    pub repetition: u32,
    /// Signal blocks: index of this block within its cycle, from 0.
    pub block_index: u32,
    /// Signal blocks: blocks per cycle.
    pub blocks_per_cycle: u32,
    /// Valid rows in the payload (`<=` the service's block length; a cycle's last block may be
    /// partial; records: the number of rows).
    pub valid_samples: u32,
    /// Interleaved channels per row; set by the publisher.
    pub channels: u32,
    /// Signal blocks: unmeasured lead-in repetitions of the play.
    pub lead_in: u32,
    /// Signal blocks: measured repetitions of the play.
    pub measured: u32,
    /// Records blocks: a [`RecordKind`].
    pub record_kind: u32,
    /// Bit set of `FLAG_*` constants.
    pub flags: u32,
}

impl BlockHeader {
    /// Flag: this is the last block of its cycle.
    pub const FLAG_LAST_BLOCK_OF_CYCLE: u32 = 1 << 0;
    /// Flag (response blocks): the plant state diverged during this play; the payload is zero.
    pub const FLAG_DIVERGED: u32 = 1 << 1;

    /// The header of block `block_index` (of `blocks_per_cycle`) of repetition `repetition` of the
    /// play `request`, holding `valid` rows.
    pub fn signal(
        request: &PlayRequest,
        repetition: u32,
        block_index: u32,
        blocks_per_cycle: u32,
        valid: u32,
    ) -> BlockHeader {
        BlockHeader {
            kind: BlockKind::Signal as u32,
            phase: request.phase as u32,
            cycle: request.cycle,
            repetition,
            block_index,
            blocks_per_cycle,
            valid_samples: valid,
            lead_in: request.lead_in,
            measured: request.measured,
            flags: if block_index + 1 == blocks_per_cycle { Self::FLAG_LAST_BLOCK_OF_CYCLE } else { 0 },
            ..BlockHeader::default()
        }
    }

    /// The header that ends a sender's stream.
    pub fn end_of_stream() -> BlockHeader {
        BlockHeader { kind: BlockKind::EndOfStream as u32, ..BlockHeader::default() }
    }

    /// The header of a batch of `rows` statistics rows of `kind`.
    pub fn records(kind: RecordKind, rows: u32) -> BlockHeader {
        BlockHeader {
            kind: BlockKind::Records as u32,
            record_kind: kind as u32,
            valid_samples: rows,
            ..BlockHeader::default()
        }
    }

    /// True when `flag` (one of the `FLAG_*` constants) is set.
    pub fn has_flag(&self, flag: u32) -> bool {
        self.flags & flag != 0
    }

    /// What the block carries.
    pub fn kind(&self) -> Result<BlockKind, HeaderError> {
        match self.kind {
            0 => Ok(BlockKind::Signal),
            1 => Ok(BlockKind::EndOfStream),
            2 => Ok(BlockKind::Records),
            v => Err(HeaderError::Unknown { field: "kind", value: v }),
        }
    }

    /// The phase of a signal block.
    pub fn phase(&self) -> Result<Phase, HeaderError> {
        Phase::from_u32(self.phase).ok_or(HeaderError::Unknown { field: "phase", value: self.phase })
    }

    /// The record kind of a records block.
    pub fn record_kind(&self) -> Result<RecordKind, HeaderError> {
        RecordKind::from_u32(self.record_kind)
            .ok_or(HeaderError::Unknown { field: "record_kind", value: self.record_kind })
    }

    /// True for the first block of a play (repetition 0, block 0).
    pub fn starts_play(&self) -> bool {
        self.repetition == 0 && self.block_index == 0
    }

    /// True when this block belongs to a measured repetition.
    pub fn is_measured(&self) -> bool {
        self.repetition >= self.lead_in
    }

    /// True for the last block of the play's last repetition.
    pub fn ends_play(&self) -> bool {
        self.repetition + 1 >= self.lead_in.saturating_add(self.measured)
            && self.block_index + 1 >= self.blocks_per_cycle
    }

    /// The play a signal block belongs to, checked for consistency.
    pub fn play_request(&self) -> Result<PlayRequest, HeaderError> {
        let phase = self.phase()?;
        if self.measured == 0 {
            return Err(HeaderError::Inconsistent("a play with no measured repetition".into()));
        }
        if self.blocks_per_cycle == 0 || self.block_index >= self.blocks_per_cycle {
            return Err(HeaderError::Inconsistent(format!(
                "block {} of a cycle of {} blocks",
                self.block_index, self.blocks_per_cycle
            )));
        }
        if self.repetition >= self.lead_in.saturating_add(self.measured) {
            return Err(HeaderError::Inconsistent(format!(
                "repetition {} of a play of {} + {} repetitions",
                self.repetition, self.lead_in, self.measured
            )));
        }
        Ok(PlayRequest { phase, cycle: self.cycle, lead_in: self.lead_in, measured: self.measured })
    }

    /// True when `other` (a response header) answers this (drive) block: the same play position.
    pub fn same_position(&self, other: &BlockHeader) -> bool {
        (self.phase, self.cycle, self.repetition, self.block_index)
            == (other.phase, other.cycle, other.repetition, other.block_index)
    }

    /// "phase P cycle C repetition R block B", for messages.
    pub fn position(&self) -> String {
        format!("phase {} cycle {} repetition {} block {}", self.phase, self.cycle, self.repetition, self.block_index)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_play_round_trips_through_its_headers() {
        let req = PlayRequest { phase: Phase::Identification, cycle: 3, lead_in: 1, measured: 2 };
        let bpc = 4;
        let mut seen = 0;
        for rep in 0..req.repetitions() {
            for b in 0..bpc {
                let h = BlockHeader::signal(&req, rep, b, bpc, 256);
                assert_eq!(h.kind(), Ok(BlockKind::Signal));
                assert_eq!(h.play_request(), Ok(req));
                assert_eq!(h.starts_play(), rep == 0 && b == 0);
                assert_eq!(h.is_measured(), rep >= 1);
                assert_eq!(h.ends_play(), rep == 2 && b == 3);
                assert_eq!(h.has_flag(BlockHeader::FLAG_LAST_BLOCK_OF_CYCLE), b == 3);
                seen += 1;
            }
        }
        assert_eq!(seen, 12);
    }

    #[test]
    fn undefined_values_are_named() {
        let mut h = BlockHeader::signal(
            &PlayRequest { phase: Phase::Iteration, cycle: 1, lead_in: 0, measured: 1 },
            0,
            0,
            1,
            1,
        );
        h.phase = 9;
        assert_eq!(h.play_request(), Err(HeaderError::Unknown { field: "phase", value: 9 }));
        h.phase = 2;
        h.block_index = 5;
        assert!(matches!(h.play_request(), Err(HeaderError::Inconsistent(_))));
        h.kind = 7;
        assert_eq!(h.kind(), Err(HeaderError::Unknown { field: "kind", value: 7 }));
        let r = BlockHeader::records(RecordKind::Convergence, 3);
        assert_eq!(r.record_kind(), Ok(RecordKind::Convergence));
        assert_eq!(BlockHeader::end_of_stream().kind(), Ok(BlockKind::EndOfStream));
    }

    #[test]
    fn layout_has_no_holes() {
        assert_eq!(std::mem::size_of::<BlockHeader>(), 3 * 8 + 12 * 4);
        assert_eq!(std::mem::align_of::<BlockHeader>(), 8);
    }
}
