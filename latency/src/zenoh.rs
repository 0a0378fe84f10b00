//! The Zenoh row of `bench latency` (cargo feature `zenoh`, enabled only by `rigloop-bridge`,
//! the one binary linking Zenoh): the same ping-pong as the iceoryx2 and socket rows, over a
//! Zenoh session the caller opened (the bridge opens it with a campaign's configuration, so the
//! figure is what a remote block's hop costs). Each message is the socket row's bytes: the
//! 72-byte header slot (its first word the round trip's number, checked on return) and the
//! payload. The pong side runs in a second process that connects to the ping side's session
//! and echoes every message ([`pong`]).

use super::{
    check_stop, f64s_for, new_histogram, record, result_of, write_all_values, BenchError, BenchOptions, LatencyResult,
    Result, HEADER_BYTES,
};
use std::hint::black_box;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use zenoh::qos::CongestionControl;
use zenoh::{Session, Wait};

const PING: &str = "rigloop/bench/ping";
const PONG: &str = "rigloop/bench/pong";
/// How long either side waits for its peer.
const TIMEOUT: Duration = Duration::from_secs(10);
/// The transport's name in the result rows.
pub const TRANSPORT: &str = "zenoh";

fn zerr<E: std::fmt::Display>(op: &'static str) -> impl FnOnce(E) -> BenchError {
    move |e| BenchError::Failed(format!("zenoh {op}: {e}"))
}

/// A publisher on `key` that blocks rather than drops and sends at once (no batching): the
/// publisher rigloop carries blocks on over Zenoh, the bridge's links and this row alike, so the
/// row measures the hop a remote block takes.
pub fn block_publisher<'k, K>(session: &Session, key: K) -> zenoh::Result<zenoh::pubsub::Publisher<'k>>
where
    K: TryInto<zenoh::key_expr::KeyExpr<'k>>,
    <K as TryInto<zenoh::key_expr::KeyExpr<'k>>>::Error: Into<zenoh::Error>,
{
    session.declare_publisher(key).congestion_control(CongestionControl::Block).express(true).wait()
}

/// [`block_publisher`] on one of this row's keys.
fn publisher(session: &Session, key: &'static str) -> Result<zenoh::pubsub::Publisher<'static>> {
    block_publisher(session, key).map_err(zerr("declare_publisher"))
}

/// Waits until `p` has a matching subscriber, so the first ping is not sent into the void.
fn wait_matching(p: &zenoh::pubsub::Publisher<'_>) -> Result<()> {
    let start = Instant::now();
    while !p.matching_status().wait().map(|s| s.matching()).unwrap_or(false) {
        check_stop()?;
        if start.elapsed() > TIMEOUT {
            return Err(BenchError::Failed("the zenoh pong process did not connect within 10 s".into()));
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    Ok(())
}

/// Kills and reaps the pong process when dropped (however the ping side ends).
struct Pong(std::process::Child);

impl Drop for Pong {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Runs the benchmark's Zenoh row over `session` (a listening session): `pong_command()` must
/// return a [`Command`] that starts the pong side connecting to it. Per size in `opts.sizes`,
/// `opts.warmup` unmeasured and `opts.iterations` measured round trips; one row each.
pub fn latency(
    opts: &BenchOptions,
    session: &Session,
    pong_command: &dyn Fn() -> Command,
) -> Result<Vec<LatencyResult>> {
    if opts.iterations == 0 {
        return Err(BenchError::Failed("--iterations must be at least 1".into()));
    }
    let pongs = session.declare_subscriber(PONG).wait().map_err(zerr("declare_subscriber"))?;
    let pings = publisher(session, PING)?;
    let child = pong_command()
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .spawn()
        .map_err(|e| BenchError::Failed(format!("starting the zenoh pong process: {e}")))?;
    let _pong = Pong(child);
    wait_matching(&pings)?;
    let mut out = Vec::with_capacity(opts.sizes.len());
    for &size in &opts.sizes {
        let mut buf = vec![0.0f64; HEADER_BYTES / 8 + f64s_for(size)];
        let mut hist = new_histogram()?;
        let mut sink = 0u64;
        for i in 0..opts.warmup + opts.iterations {
            check_stop()?;
            let t0 = Instant::now();
            buf[0] = i as f64; // the header slot: always touched
            if opts.touch == super::Touch::Full {
                write_all_values(&mut buf[HEADER_BYTES / 8..], i);
            }
            pings.put(super::as_bytes(&buf).to_vec()).wait().map_err(zerr("put ping"))?;
            let sample = pongs
                .recv_timeout(TIMEOUT)
                .map_err(zerr("pong subscriber"))?
                .ok_or_else(|| BenchError::Failed("no zenoh pong within 10 s".into()))?;
            let bytes = sample.payload().to_bytes();
            let first = bytes.get(..8).and_then(|b| <[u8; 8]>::try_from(b).ok()).map(f64::from_ne_bytes);
            if first != Some(i as f64) || bytes.len() != buf.len() * 8 {
                return Err(BenchError::Failed(format!("the zenoh pong to ping {i} is not its echo")));
            }
            if opts.touch == super::Touch::Full {
                sink ^= read_all_bytes(&bytes[HEADER_BYTES..]);
            }
            let rtt = t0.elapsed();
            if i >= opts.warmup {
                record(&mut hist, rtt);
            }
        }
        black_box(sink);
        out.push(result_of(TRANSPORT, opts.touch, size, &hist));
    }
    Ok(out)
}

/// Reads every payload word of a received message (full touch), as [`super::read_all_values`]
/// does for the other transports: independent XOR lanes over the bytes, which Zenoh hands over
/// without `f64` alignment.
fn read_all_bytes(bytes: &[u8]) -> u64 {
    const LANES: usize = 8;
    let word = |c: &[u8]| u64::from_ne_bytes(c.try_into().unwrap_or_default());
    let mut acc = [0u64; LANES];
    let chunks = bytes.chunks_exact(8 * LANES);
    let tail = chunks.remainder();
    for c in chunks {
        for (a, w) in acc.iter_mut().zip(c.chunks_exact(8)) {
            *a ^= word(w);
        }
    }
    acc.iter().fold(tail.chunks_exact(8).fold(0, |x, w| x ^ word(w)), |x, a| x ^ a)
}

/// The pong side over `session` (connected to the ping side's): echoes every ping until the
/// ping side goes quiet for 10 s or leaves.
pub fn pong(session: &Session) -> Result<()> {
    let pings = session.declare_subscriber(PING).wait().map_err(zerr("declare_subscriber"))?;
    let pongs = publisher(session, PONG)?;
    while let Ok(Some(sample)) = pings.recv_timeout(TIMEOUT) {
        pongs.put(sample.payload().clone()).wait().map_err(zerr("put pong"))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bytes_are_read_like_values() {
        let mut v = vec![0.0f64; 8 * 9 + 3];
        write_all_values(&mut v, 5);
        assert_eq!(read_all_bytes(super::super::as_bytes(&v)), super::super::read_all_values(&v));
    }
}
