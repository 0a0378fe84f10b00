//! The rig host's two relays of a campaign: drive blocks from Zenoh to the local plant, and
//! the plant's response blocks and statistics back to Zenoh, each block stamped with the times
//! the workstation needs for the network latency.

use crate::wire::{decode_next, encode_block, Stamps};
use crate::{zerr, RemoteError};
use rigloop_protocol::{BlockKind, Channel, ServiceSpec};
use rigloop_runtime::process::HANDSHAKE_TIMEOUT;
use rigloop_runtime::{monotonic_ns, wait_any, IpcError, RunIpc};
use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use zenoh::Wait;

use super::POLL;

/// Shared between the two relay threads: when each drive block was sent (workstation clock)
/// and received (this host's clock), in order, so each response can carry them back.
pub type Stamped = Arc<Mutex<VecDeque<(u64, u64)>>>;

/// Waits (checking `halt`) until `connect(timeout)` succeeds, up to the handshake timeout.
fn handshake(
    halt: &AtomicBool,
    mut connect: impl FnMut(Duration) -> Result<(), IpcError>,
) -> Result<bool, RemoteError> {
    let start = Instant::now();
    loop {
        match connect(POLL) {
            Ok(()) => return Ok(true),
            Err(IpcError::HandshakeTimeout { .. })
                if !halt.load(Ordering::SeqCst) && start.elapsed() < HANDSHAKE_TIMEOUT => {}
            Err(IpcError::HandshakeTimeout { .. }) if halt.load(Ordering::SeqCst) => return Ok(false),
            Err(e) => return Err(e.into()),
        }
    }
}

/// Drive blocks from Zenoh to the local plant, checking the workstation's sequence numbers.
pub fn relay_drive(
    local_run: u64,
    spec: ServiceSpec,
    sub: &zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
    stamped: &Stamped,
    halt: &AtomicBool,
) -> Result<(), RemoteError> {
    let run = RunIpc::new(local_run, "rig-host-drive")?;
    let mut drive = run.publisher(Channel::Drive, spec)?;
    if !handshake(halt, |t| drive.wait_for_peers(1, t))? {
        return Ok(());
    }
    let key = sub.key_expr().to_string();
    let mut expected = 0u64;
    while !halt.load(Ordering::SeqCst) {
        let sample = match sub.recv_timeout(POLL) {
            Ok(Some(s)) => s,
            Ok(None) => continue,
            Err(e) => return Err(RemoteError::Zenoh { op: "drive subscriber", detail: e.to_string() }),
        };
        let recv_ns = monotonic_ns();
        let bytes = sample.payload().to_bytes();
        let m = decode_next(&bytes, &key, &mut expected)?;
        let eos = m.header.kind().ok() == Some(BlockKind::EndOfStream);
        if !eos {
            stamped.lock().map(|mut q| q.push_back((m.stamps.sent_ns, recv_ns))).ok();
        }
        drive.publish_with(|h, out| {
            *h = m.header;
            m.copy_to(out);
        })?;
        if eos {
            break;
        }
    }
    Ok(())
}

/// Response blocks and the plant's statistics from the local plant to Zenoh, until the plant
/// ends its statistics stream.
pub fn relay_response(
    local_run: u64,
    spec: ServiceSpec,
    response_pub: &zenoh::pubsub::Publisher<'_>,
    stats_pub: &zenoh::pubsub::Publisher<'_>,
    stamped: &Stamped,
    halt: &AtomicBool,
) -> Result<(), RemoteError> {
    let run = RunIpc::new(local_run, "rig-host-response")?;
    let mut response = run.subscriber(Channel::Response, spec)?;
    let mut stats = run.subscriber(Channel::PlantStats, ServiceSpec::records())?;
    if !handshake(halt, |t| response.wait_for_peers(1, t))? || !handshake(halt, |t| stats.wait_for_peers(1, t))? {
        return Ok(());
    }
    let mut buf = Vec::with_capacity(crate::wire::PREFIX_BYTES + spec.slice_len() * 8);
    while !halt.load(Ordering::SeqCst) {
        wait_any(&[&response, &stats], POLL)?;
        while let Some(b) = response.try_receive()? {
            let (echo_sent_ns, echo_recv_ns) = stamped.lock().ok().and_then(|mut q| q.pop_front()).unwrap_or((0, 0));
            let stamps = Stamps { sent_ns: monotonic_ns(), echo_sent_ns, echo_recv_ns };
            encode_block(&mut buf, b.header(), &stamps, b.samples());
            response_pub.put(buf.clone()).wait().map_err(zerr("put response"))?;
        }
        while let Some(b) = stats.try_receive()? {
            let stamps = Stamps { sent_ns: monotonic_ns(), ..Stamps::default() };
            encode_block(&mut buf, b.header(), &stamps, b.samples());
            stats_pub.put(buf.clone()).wait().map_err(zerr("put stats"))?;
            if b.header().kind().ok() == Some(BlockKind::EndOfStream) {
                return Ok(());
            }
        }
    }
    Ok(())
}
