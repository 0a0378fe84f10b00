//! What travels between the two hosts, as bytes: a block message (the [`BlockHeader`] of the
//! block protocol, three timestamps and the valid payload rows) and the file bundle of a
//! campaign request. All integers and floats are little-endian; decoding checks every length, so
//! a short or foreign message is an error naming the byte offset, never a panic.

use rigloop_protocol::BlockHeader;

/// First four bytes of every block message (format version 1).
pub const BLOCK_MAGIC: [u8; 4] = *b"RLB1";
/// First four bytes of a campaign file bundle (format version 1).
pub const BUNDLE_MAGIC: [u8; 4] = *b"RLF1";

/// Bytes of the encoded header.
const HEADER_BYTES: usize = 3 * 8 + 12 * 4;
/// Bytes before the payload: magic, header, three timestamps.
pub const PREFIX_BYTES: usize = 4 + HEADER_BYTES + 3 * 8;

/// A message that does not decode.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum WireError {
    /// The message ended early.
    #[error("{what} is truncated at byte {offset} ({len} bytes)")]
    Truncated {
        /// Which message.
        what: &'static str,
        /// Where it ended.
        offset: usize,
        /// Its length.
        len: usize,
    },
    /// The message does not start with the expected magic.
    #[error("{what} does not start with {expected:?} (byte 0)")]
    Magic {
        /// Which message.
        what: &'static str,
        /// The expected magic.
        expected: &'static str,
    },
    /// The payload length does not match the header.
    #[error("block message: payload of {got} bytes at byte {offset}, the header says {expected}")]
    Payload {
        /// Where the payload starts.
        offset: usize,
        /// Bytes the header asks for.
        expected: usize,
        /// Bytes present.
        got: usize,
    },
    /// A file name in a bundle is not plain UTF-8.
    #[error("campaign bundle: file name at byte {offset} is not UTF-8")]
    Name {
        /// Where the name starts.
        offset: usize,
    },
}

/// The timestamps a block message carries besides the header's own `publish_ns`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Stamps {
    /// Sender's `CLOCK_MONOTONIC` just before the message was handed to Zenoh.
    pub sent_ns: u64,
    /// Response blocks: the `sent_ns` of the drive block it answers (workstation clock).
    pub echo_sent_ns: u64,
    /// Response blocks: when the rig host received that drive block (rig host clock).
    pub echo_recv_ns: u64,
}

/// Encodes a block into `out` (cleared first; its capacity is reused): `header`, `stamps` and
/// the first `header.valid_samples * header.channels` values of `payload`.
pub fn encode_block(out: &mut Vec<u8>, header: &BlockHeader, stamps: &Stamps, payload: &[f64]) {
    out.clear();
    out.extend_from_slice(&BLOCK_MAGIC);
    for v in [header.run_id, header.sequence, header.publish_ns] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    for v in [
        header.kind,
        header.phase,
        header.cycle,
        header.repetition,
        header.block_index,
        header.blocks_per_cycle,
        header.valid_samples,
        header.channels,
        header.lead_in,
        header.measured,
        header.record_kind,
        header.flags,
    ] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    for v in [stamps.sent_ns, stamps.echo_sent_ns, stamps.echo_recv_ns] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    let n = (header.valid_samples as usize * header.channels as usize).min(payload.len());
    for v in &payload[..n] {
        out.extend_from_slice(&v.to_le_bytes());
    }
}

fn u64_at(b: &[u8], o: usize) -> u64 {
    u64::from_le_bytes(b[o..o + 8].try_into().expect("8 bytes"))
}

fn u32_at(b: &[u8], o: usize) -> u32 {
    u32::from_le_bytes(b[o..o + 4].try_into().expect("4 bytes"))
}

/// A decoded block message; the payload stays in the message bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BlockMessage<'a> {
    /// The block's header as the sender's publisher wrote it.
    pub header: BlockHeader,
    /// The message's timestamps.
    pub stamps: Stamps,
    payload: &'a [u8],
}

impl BlockMessage<'_> {
    /// The payload values (`valid_samples * channels`).
    pub fn values(&self) -> impl Iterator<Item = f64> + '_ {
        self.payload.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
    }

    /// Number of payload values.
    pub fn len(&self) -> usize {
        self.payload.len() / 8
    }

    /// True when the block carries no values (end of stream).
    pub fn is_empty(&self) -> bool {
        self.payload.is_empty()
    }

    /// Copies the payload values into `dst` (up to its length); returns how many were copied.
    pub fn copy_to(&self, dst: &mut [f64]) -> usize {
        let mut n = 0;
        for (d, v) in dst.iter_mut().zip(self.values()) {
            *d = v;
            n += 1;
        }
        n
    }
}

/// Decodes a block message, checking its magic and that the payload is exactly what the header
/// says.
pub fn decode_block(b: &[u8]) -> Result<BlockMessage<'_>, WireError> {
    const WHAT: &str = "block message";
    if b.len() < PREFIX_BYTES {
        return Err(WireError::Truncated { what: WHAT, offset: b.len(), len: b.len() });
    }
    if b[..4] != BLOCK_MAGIC {
        return Err(WireError::Magic { what: WHAT, expected: "RLB1" });
    }
    let mut o = 4;
    let mut u64s = [0u64; 3];
    for v in &mut u64s {
        *v = u64_at(b, o);
        o += 8;
    }
    let mut u32s = [0u32; 12];
    for v in &mut u32s {
        *v = u32_at(b, o);
        o += 4;
    }
    let header = BlockHeader {
        run_id: u64s[0],
        sequence: u64s[1],
        publish_ns: u64s[2],
        kind: u32s[0],
        phase: u32s[1],
        cycle: u32s[2],
        repetition: u32s[3],
        block_index: u32s[4],
        blocks_per_cycle: u32s[5],
        valid_samples: u32s[6],
        channels: u32s[7],
        lead_in: u32s[8],
        measured: u32s[9],
        record_kind: u32s[10],
        flags: u32s[11],
    };
    let stamps = Stamps { sent_ns: u64_at(b, o), echo_sent_ns: u64_at(b, o + 8), echo_recv_ns: u64_at(b, o + 16) };
    o += 24;
    let payload = &b[o..];
    let expected = (header.valid_samples as usize).saturating_mul(header.channels as usize).saturating_mul(8);
    // an end-of-stream block carries no rows whatever its valid_samples says
    if payload.len() != expected && !payload.is_empty() {
        return Err(WireError::Payload { offset: o, expected, got: payload.len() });
    }
    Ok(BlockMessage { header, stamps, payload })
}

/// Encodes named files into one bundle: magic, then per file `u32` name length, name, `u64`
/// content length, content.
pub fn encode_bundle(files: &[(String, Vec<u8>)]) -> Vec<u8> {
    let mut out = BUNDLE_MAGIC.to_vec();
    for (name, bytes) in files {
        out.extend_from_slice(&(name.len() as u32).to_le_bytes());
        out.extend_from_slice(name.as_bytes());
        out.extend_from_slice(&(bytes.len() as u64).to_le_bytes());
        out.extend_from_slice(bytes);
    }
    out
}

/// Decodes the block that must come next on `key`, the one with sequence number `*next` (then
/// counted): a message that does not decode is a wire error, a gap the transport's
/// sequence-gap error, as on a local service.
pub fn decode_next<'a>(bytes: &'a [u8], key: &str, next: &mut u64) -> Result<BlockMessage<'a>, crate::RemoteError> {
    let m = decode_block(bytes).map_err(|source| crate::RemoteError::Wire { key: key.to_string(), source })?;
    if m.header.sequence != *next {
        let gap = rigloop_runtime::IpcError::SequenceGap {
            service: key.to_string(),
            expected: *next,
            got: m.header.sequence,
        };
        return Err(gap.into());
    }
    *next += 1;
    Ok(m)
}

/// Decodes a bundle made by [`encode_bundle`].
pub fn decode_bundle(b: &[u8]) -> Result<Vec<(String, Vec<u8>)>, WireError> {
    const WHAT: &str = "campaign bundle";
    let trunc = |offset| WireError::Truncated { what: WHAT, offset, len: b.len() };
    if b.len() < 4 {
        return Err(trunc(b.len()));
    }
    if b[..4] != BUNDLE_MAGIC {
        return Err(WireError::Magic { what: WHAT, expected: "RLF1" });
    }
    let mut o = 4;
    // the next `n` bytes, or the truncation at their offset
    let take = |o: &mut usize, n: usize| -> Result<&[u8], WireError> {
        if b.len() - *o < n {
            return Err(trunc(*o));
        }
        *o += n;
        Ok(&b[*o - n..*o])
    };
    let mut files = Vec::new();
    while o < b.len() {
        let n = u32::from_le_bytes(take(&mut o, 4)?.try_into().expect("4 bytes")) as usize;
        let name_at = o;
        let name = std::str::from_utf8(take(&mut o, n)?).map_err(|_| WireError::Name { offset: name_at })?.to_string();
        let len = u64::from_le_bytes(take(&mut o, 8)?.try_into().expect("8 bytes")) as usize;
        files.push((name, take(&mut o, len)?.to_vec()));
    }
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rigloop_rig::{Phase, PlayRequest};

    fn header() -> BlockHeader {
        let req = PlayRequest { phase: Phase::Iteration, cycle: 3, lead_in: 1, measured: 2 };
        let mut h = BlockHeader::signal(&req, 1, 2, 5, 3);
        h.channels = 2;
        h.sequence = 41;
        h.run_id = 0xabcdef;
        h.publish_ns = 123_456;
        h
    }

    #[test]
    fn a_block_round_trips_bit_for_bit() {
        let h = header();
        let stamps = Stamps { sent_ns: 7, echo_sent_ns: 8, echo_recv_ns: 9 };
        let payload = [1.5, -0.0, f64::MIN_POSITIVE, 1e300, -2.25, 3.0, 99.0, 98.0];
        let mut buf = Vec::new();
        encode_block(&mut buf, &h, &stamps, &payload);
        assert_eq!(buf.len(), PREFIX_BYTES + 6 * 8);
        let m = decode_block(&buf).unwrap();
        assert_eq!(m.header, h);
        assert_eq!(m.stamps, stamps);
        let got: Vec<u64> = m.values().map(f64::to_bits).collect();
        let want: Vec<u64> = payload[..6].iter().map(|v| v.to_bits()).collect();
        assert_eq!(got, want);
    }

    #[test]
    fn short_foreign_or_inconsistent_messages_are_errors() {
        let mut buf = Vec::new();
        encode_block(&mut buf, &header(), &Stamps::default(), &[0.0; 6]);
        assert!(matches!(decode_block(&buf[..10]), Err(WireError::Truncated { offset: 10, .. })));
        let mut bad = buf.clone();
        bad[0] = b'X';
        assert!(matches!(decode_block(&bad), Err(WireError::Magic { .. })));
        assert!(matches!(decode_block(&buf[..buf.len() - 8]), Err(WireError::Payload { .. })));
        let eos = BlockHeader::end_of_stream();
        encode_block(&mut buf, &eos, &Stamps::default(), &[]);
        assert!(decode_block(&buf).unwrap().is_empty());
    }

    #[test]
    fn a_bundle_round_trips_and_truncation_is_named() {
        let files = vec![("scenario.toml".to_string(), b"name = 'x'".to_vec()), ("a.f64".into(), vec![0u8; 16])];
        let b = encode_bundle(&files);
        assert_eq!(decode_bundle(&b).unwrap(), files);
        assert!(matches!(decode_bundle(&b[..b.len() - 1]), Err(WireError::Truncated { .. })));
        assert!(matches!(decode_bundle(b"nope"), Err(WireError::Magic { .. })));
    }
}
