//! `rigloop bench latency --transport zenoh`: the same ping-pong as the iceoryx2 and socket
//! rows, over Zenoh on loopback TCP. The ping side listens on a free loopback port and starts
//! the pong side as a second process (`rigloop-bridge bench-pong`), which connects as a client
//! and echoes every message; one-way latency is half the round trip. Messages are the wire
//! format of a block ([`crate::wire`]: header, stamps, payload), so the figure is what one
//! drive or response block costs in a remote campaign minus the relays' iceoryx2 hops.

use crate::session::{open, Side};
use crate::wire::{decode_block, encode_block, Stamps};
use crate::{zerr, RemoteError};
use hdrhistogram::Histogram;
use rigloop_protocol::BlockHeader;
use rigloop_rundir::TimingStats;
use serde::Serialize;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use zenoh::qos::CongestionControl;
use zenoh::Wait;

const PING: &str = "rigloop/bench/ping";
const PONG: &str = "rigloop/bench/pong";
const TIMEOUT: Duration = Duration::from_secs(10);

/// One result row, as `bench latency --json` prints it.
#[derive(Debug, Clone, Serialize)]
pub struct ZenohResult {
    /// Always `zenoh`.
    pub transport: &'static str,
    /// `full` or `none`.
    pub touch: String,
    /// Payload bytes.
    pub size_bytes: usize,
    /// One-way latency percentiles over the measured round trips (`count` of them).
    #[serde(flatten)]
    pub latency: TimingStats,
}

/// A free loopback TCP port (bound and released; the race with other programs is accepted).
pub fn free_port() -> Result<u16, RemoteError> {
    let l = std::net::TcpListener::bind("127.0.0.1:0").map_err(|source| RemoteError::Io {
        op: "binding",
        path: "127.0.0.1:0".into(),
        source,
    })?;
    l.local_addr().map(|a| a.port()).map_err(|source| RemoteError::Io {
        op: "binding",
        path: "127.0.0.1:0".into(),
        source,
    })
}

struct Kill(std::process::Child);
impl Drop for Kill {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Runs `iterations` measured round trips (plus `warmup`) per size; `touch_full` writes and
/// reads every payload value.
pub fn ping(
    sizes: &[usize],
    iterations: usize,
    warmup: usize,
    touch_full: bool,
) -> Result<Vec<ZenohResult>, RemoteError> {
    let locator = format!("tcp/127.0.0.1:{}", free_port()?);
    let (session, _d) = open(Side::Host, &locator, None)?;
    let pong_sub = session.declare_subscriber(PONG).wait().map_err(zerr("declare_subscriber"))?;
    let publisher = session
        .declare_publisher(PING)
        .congestion_control(CongestionControl::Block)
        .express(true)
        .wait()
        .map_err(zerr("declare_publisher"))?;
    let exe = std::env::current_exe().map_err(|source| RemoteError::Io {
        op: "locating",
        path: "rigloop-bridge".into(),
        source,
    })?;
    let _pong = Kill(
        Command::new(exe)
            .args(["bench-pong", &locator])
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .spawn()
            .map_err(|source| RemoteError::Io { op: "starting", path: "rigloop-bridge bench-pong".into(), source })?,
    );
    if !crate::wait_matching(&publisher, TIMEOUT) {
        return Err(RemoteError::Usage("the pong process did not connect within 10 s".into()));
    }
    let mut out = Vec::new();
    let mut buf = Vec::new();
    for &size in sizes {
        let n = (size / 8).max(1);
        let mut payload = vec![0.0f64; n];
        let header = BlockHeader { valid_samples: n as u32, channels: 1, ..BlockHeader::default() };
        let mut hist = Histogram::<u64>::new_with_bounds(1, 60_000_000_000, 3).expect("valid histogram bounds");
        let mut sink = 0u64;
        for i in 0..warmup + iterations {
            let t0 = Instant::now();
            if touch_full {
                for (k, v) in payload.iter_mut().enumerate() {
                    *v = (i ^ k) as f64;
                }
            }
            let h = BlockHeader { sequence: i as u64, ..header };
            encode_block(&mut buf, &h, &Stamps::default(), &payload);
            publisher.put(buf.clone()).wait().map_err(zerr("put ping"))?;
            let sample = pong_sub
                .recv_timeout(TIMEOUT)
                .map_err(zerr("pong subscriber"))?
                .ok_or_else(|| RemoteError::Usage("no pong within 10 s".into()))?;
            let bytes = sample.payload().to_bytes();
            let m = decode_block(&bytes).map_err(|source| RemoteError::Wire { key: PONG.into(), source })?;
            if touch_full {
                sink ^= m.values().fold(0u64, |x, v| x ^ v.to_bits());
            }
            if m.header.sequence != i as u64 {
                return Err(RemoteError::Usage(format!("pong {} answered ping {i}", m.header.sequence)));
            }
            if i >= warmup {
                hist.saturating_record((t0.elapsed().as_nanos() as u64 / 2).max(1));
            }
        }
        std::hint::black_box(sink);
        out.push(ZenohResult {
            transport: "zenoh",
            touch: if touch_full { "full" } else { "none" }.into(),
            size_bytes: n * 8,
            latency: TimingStats::of(&hist),
        });
    }
    let _ = session.close().wait();
    Ok(out)
}

/// The pong side: connects to `locator` and echoes every ping until the ping side goes away.
pub fn pong(locator: &str) -> Result<(), RemoteError> {
    let (session, _d) = open(Side::Workstation, locator, None)?;
    let sub = session.declare_subscriber(PING).wait().map_err(zerr("declare_subscriber"))?;
    let publisher = session
        .declare_publisher(PONG)
        .congestion_control(CongestionControl::Block)
        .express(true)
        .wait()
        .map_err(zerr("declare_publisher"))?;
    while let Ok(Some(sample)) = sub.recv_timeout(TIMEOUT) {
        publisher.put(sample.payload().clone()).wait().map_err(zerr("put pong"))?;
    }
    Ok(())
}
