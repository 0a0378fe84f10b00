//! `rigloop bench latency` (`docs/cli.md`): a ping-pong of rigloop's own block type
//! ([`BlockHeader`] + `[f64]` payload) over iceoryx2, beside a Unix-domain-socket baseline that
//! copies the same bytes (the 72-byte header + payload) through the kernel.
//!
//! One-way latency is half the measured round trip. The real command runs the pong side in a
//! second process: [`latency`] takes a function that returns a [`Command`] re-executing the
//! binary with a hidden subcommand; that subcommand parses [`PongArgs::from_args`] and calls
//! [`run_pong`]. [`latency_in_threads`] runs the pong side on a thread instead (for tests).
//! Both sides busy-poll ([`WaitMode::Spin`]).
//!
//! With the cargo feature `zenoh` (only `rigloop-bridge` enables it, so the `rigloop`
//! orchestrator does not link Zenoh) the [`zenoh`] module adds the same ping-pong over a Zenoh
//! session.

#[cfg(feature = "zenoh")]
pub mod zenoh;

use std::hint::black_box;
use std::io::{Read, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use hdrhistogram::Histogram;
use rigloop_rundir::TimingStats;
use serde::Serialize;

use rigloop_runtime::{cleanup, root_dir_for, BlockHeader, Channel, IpcError, RunIpc, ServiceSpec, WaitMode};

/// Why the benchmark could not run.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// The transport failed.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// A bad option, a pong process failure or a protocol error.
    #[error("latency benchmark failed: {0}")]
    Failed(String),
    /// [`request_stop`] was called (a signal): the pong side was stopped and the shared memory
    /// removed.
    #[error("latency benchmark interrupted; its pong process was stopped and its shared memory removed")]
    Interrupted,
}

static STOP: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Asks a running benchmark to stop at its next round trip (async-signal-safe: one atomic
/// store), so that it kills its pong side and removes its shared memory before returning
/// [`BenchError::Interrupted`].
pub fn request_stop() {
    STOP.store(true, std::sync::atomic::Ordering::SeqCst);
}

pub(crate) fn check_stop() -> Result<()> {
    if STOP.load(std::sync::atomic::Ordering::Relaxed) {
        Err(BenchError::Interrupted)
    } else {
        Ok(())
    }
}

/// Shorthand for this crate's results.
pub type Result<T, E = BenchError> = std::result::Result<T, E>;

/// How long either side waits for its peer's next message before giving up.
const PEER_TIMEOUT: Duration = Duration::from_secs(10);
const PING: Channel = Channel::Other("bench-ping");
const PONG: Channel = Channel::Other("bench-pong");
pub(crate) const HEADER_BYTES: usize = std::mem::size_of::<BlockHeader>();

/// Whether the benchmark touches the payload (`--touch`, `docs/cli.md`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Touch {
    /// Write every payload byte before sending and read every byte after receiving.
    Full,
    /// Touch only the header.
    None,
}

impl std::str::FromStr for Touch {
    type Err = BenchError;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "full" => Ok(Touch::Full),
            "none" => Ok(Touch::None),
            _ => Err(BenchError::Failed(format!("--touch must be full or none, not {s:?}"))),
        }
    }
}

impl Touch {
    /// The command-line spelling: `full` or `none`.
    pub fn as_str(self) -> &'static str {
        match self {
            Touch::Full => "full",
            Touch::None => "none",
        }
    }
}

/// The transport under test.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Transport {
    /// iceoryx2 zero-copy publish-subscribe with the block protocol.
    Iceoryx2,
    /// Unix-domain stream socket copying header and payload.
    Uds,
}

impl Transport {
    /// The name used in results and on the command line: `iceoryx2` or `uds`.
    pub fn as_str(self) -> &'static str {
        match self {
            Transport::Iceoryx2 => "iceoryx2",
            Transport::Uds => "uds",
        }
    }
}

/// One row of `bench latency --json`: `transport`, `touch`, `size_bytes` and the one-way
/// latency percentiles in ns (`p50_ns`, `p99_ns`, `p999_ns`, `max_ns`, and `count`, the measured
/// round trips).
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct LatencyResult {
    /// `iceoryx2`, `uds` or `zenoh`.
    pub transport: &'static str,
    /// Payload touch mode.
    pub touch: Touch,
    /// Payload size in bytes (the `f64` samples; the 72-byte header comes on top).
    pub size_bytes: usize,
    /// One-way latency over the measured round trips.
    #[serde(flatten)]
    pub latency: TimingStats,
}

/// Options of `bench latency`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BenchOptions {
    /// Payload sizes in bytes; each is rounded down to whole `f64`s (at least one).
    pub sizes: Vec<usize>,
    /// Measured round trips per size and transport.
    pub iterations: usize,
    /// Unmeasured round trips before measuring (page faults, cache warm-up).
    pub warmup: usize,
    /// Payload touch mode.
    pub touch: Touch,
    /// Transports to measure, in result order (`--transport iceoryx2,uds`).
    pub transports: Vec<Transport>,
    /// The iterations of each size are split into this many rounds that alternate between the
    /// transports (each round starts a fresh pong side and warms up again).
    pub rounds: usize,
}

impl Default for BenchOptions {
    /// `--sizes 1KiB,64KiB,1MiB --iterations 10000 --touch full --transport iceoryx2,uds`,
    /// 200 warm-up round trips per round, 10 alternating rounds.
    fn default() -> Self {
        Self {
            sizes: vec![1 << 10, 64 << 10, 1 << 20],
            iterations: 10_000,
            warmup: 200,
            touch: Touch::Full,
            transports: vec![Transport::Iceoryx2, Transport::Uds],
            rounds: 10,
        }
    }
}

impl std::str::FromStr for Transport {
    type Err = BenchError;
    fn from_str(s: &str) -> Result<Self> {
        match s.trim() {
            "iceoryx2" => Ok(Transport::Iceoryx2),
            "uds" => Ok(Transport::Uds),
            other => Err(BenchError::Failed(format!("--transport: {other:?} is not iceoryx2 or uds"))),
        }
    }
}

/// Parses `--transport iceoryx2,uds` (either or both, no repeats).
pub fn parse_transports(s: &str) -> Result<Vec<Transport>> {
    let mut out: Vec<Transport> = Vec::new();
    for part in s.split(',') {
        let t: Transport = part.parse()?;
        if out.contains(&t) {
            return Err(BenchError::Failed(format!("--transport: {} is named twice", t.as_str())));
        }
        out.push(t);
    }
    Ok(out)
}

/// Parses a size such as `1KiB`, `64KiB`, `1MiB`, `4096` or `512B`.
pub fn parse_size(s: &str) -> Result<usize> {
    let t = s.trim();
    let (num, mult) = [("GiB", 1usize << 30), ("MiB", 1 << 20), ("KiB", 1 << 10), ("B", 1)]
        .iter()
        .find_map(|(suf, m)| t.strip_suffix(suf).map(|n| (n, *m)))
        .unwrap_or((t, 1));
    num.trim().parse::<usize>().ok().and_then(|n| n.checked_mul(mult)).filter(|&n| n >= 8).ok_or_else(|| {
        BenchError::Failed(format!("size {s:?} is not a byte count of at least 8 such as 1KiB, 64KiB or 1MiB"))
    })
}

/// Parses a comma-separated list of sizes (`--sizes 1KiB,64KiB,1MiB`).
pub fn parse_sizes(s: &str) -> Result<Vec<usize>> {
    s.split(',').map(parse_size).collect()
}

/// Everything the pong side needs; passed to the re-executed process as arguments.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PongArgs {
    /// Transport to answer on.
    pub transport: Transport,
    /// Run id of the ping side (iceoryx2 isolation).
    pub run_id: u64,
    /// Payload size in bytes.
    pub size_bytes: usize,
    /// Total round trips (warm-up included).
    pub round_trips: usize,
    /// Payload touch mode.
    pub touch: Touch,
    /// Socket path (UDS only).
    pub socket: PathBuf,
}

impl PongArgs {
    /// Encodes the arguments for the hidden pong subcommand.
    pub fn to_args(&self) -> Vec<String> {
        vec![
            "--transport".into(),
            self.transport.as_str().into(),
            "--run-id".into(),
            format!("{:x}", self.run_id),
            "--size".into(),
            self.size_bytes.to_string(),
            "--round-trips".into(),
            self.round_trips.to_string(),
            "--touch".into(),
            self.touch.as_str().into(),
            "--socket".into(),
            self.socket.display().to_string(),
        ]
    }

    /// Decodes what [`PongArgs::to_args`] produced.
    pub fn from_args(args: &[String]) -> Result<Self> {
        let get = |key: &str| -> Result<&str> {
            args.iter()
                .position(|a| a == key)
                .and_then(|i| args.get(i + 1))
                .map(String::as_str)
                .ok_or_else(|| BenchError::Failed(format!("pong argument {key} is missing")))
        };
        let bad = |key: &str| BenchError::Failed(format!("pong argument {key} is malformed"));
        let transport = match get("--transport")? {
            "iceoryx2" => Transport::Iceoryx2,
            "uds" => Transport::Uds,
            _ => return Err(bad("--transport")),
        };
        Ok(Self {
            transport,
            run_id: u64::from_str_radix(get("--run-id")?, 16).map_err(|_| bad("--run-id"))?,
            size_bytes: get("--size")?.parse().map_err(|_| bad("--size"))?,
            round_trips: get("--round-trips")?.parse().map_err(|_| bad("--round-trips"))?,
            touch: get("--touch")?.parse()?,
            socket: PathBuf::from(get("--socket")?),
        })
    }
}

/// Writes every payload value (full touch).
///
/// A plain store per value with no dependency between values, so its cost is the memory traffic
/// (it vectorises); identical for both transports.
#[inline]
pub(crate) fn write_all_values(s: &mut [f64], i: usize) {
    let base = (i as u64) << 32;
    for (j, v) in s.iter_mut().enumerate() {
        *v = f64::from_bits(base | j as u64);
    }
}

/// Lanes of [`read_all_values`]: independent XOR accumulators, so no load waits on the previous.
const TOUCH_LANES: usize = 8;

/// Reads every payload value (full touch) and folds them into one word.
///
/// A wide integer XOR over [`TOUCH_LANES`] independent accumulators: unlike a serial `f64` sum
/// (one add's latency per value, about 9 µs for 64 KiB) its cost is what reading the bytes costs,
/// so the touched figure shows the transport rather than this loop. The same code reads both
/// transports' payloads.
#[inline]
pub(crate) fn read_all_values(s: &[f64]) -> u64 {
    let mut acc = [0u64; TOUCH_LANES];
    let chunks = s.chunks_exact(TOUCH_LANES);
    let tail = chunks.remainder();
    for c in chunks {
        for (a, v) in acc.iter_mut().zip(c) {
            *a ^= v.to_bits();
        }
    }
    let mut out = tail.iter().fold(0u64, |x, v| x ^ v.to_bits());
    for a in acc {
        out ^= a;
    }
    out
}

pub(crate) fn f64s_for(size_bytes: usize) -> usize {
    (size_bytes / 8).max(1)
}

/// Views f64s as bytes (for the socket copy).
pub(crate) fn as_bytes(v: &[f64]) -> &[u8] {
    // SAFETY: u8 has alignment 1 and the length covers exactly the f64 storage.
    unsafe { std::slice::from_raw_parts(v.as_ptr().cast::<u8>(), std::mem::size_of_val(v)) }
}

/// Views f64s as mutable bytes (for the socket copy); any byte pattern is a valid f64.
fn as_bytes_mut(v: &mut [f64]) -> &mut [u8] {
    // SAFETY: as `as_bytes`; every bit pattern is a valid f64.
    unsafe { std::slice::from_raw_parts_mut(v.as_mut_ptr().cast::<u8>(), std::mem::size_of_val(v)) }
}

fn io(op: &'static str) -> impl FnOnce(std::io::Error) -> BenchError {
    move |e| BenchError::Failed(format!("{op}: {e}"))
}

/// Runs the pong side until `args.round_trips` messages were answered (the body of the hidden
/// subcommand; also used on a thread by [`latency_in_threads`]).
pub fn run_pong(args: &PongArgs) -> Result<()> {
    match args.transport {
        Transport::Iceoryx2 => pong_iceoryx2(args),
        Transport::Uds => pong_uds(args),
    }
}

fn spec_for(size_bytes: usize) -> ServiceSpec {
    ServiceSpec { block: f64s_for(size_bytes), channels: 1, buffer: 2 }
}

fn pong_iceoryx2(args: &PongArgs) -> Result<()> {
    let run = RunIpc::new(args.run_id, "bench-pong")?;
    let spec = spec_for(args.size_bytes);
    let mut sub = run.subscriber(PING, spec)?;
    let mut publisher = run.publisher(PONG, spec)?;
    publisher.wait_for_peers(1, PEER_TIMEOUT)?;
    let mut sink = 0u64;
    for _ in 0..args.round_trips {
        let block = sub
            .receive(WaitMode::Spin, Instant::now() + PEER_TIMEOUT)?
            .ok_or_else(|| BenchError::Failed("pong: no ping within the timeout".into()))?;
        let index = block.header().block_index;
        if args.touch == Touch::Full {
            sink ^= read_all_values(block.samples());
        }
        drop(block);
        publisher.publish_with(|h, s| {
            h.block_index = index;
            if args.touch == Touch::Full {
                write_all_values(s, index as usize);
            }
        })?;
    }
    black_box(sink);
    // keep the last reply deliverable until the ping side has left
    let start = Instant::now();
    while publisher.subscriber_count() > 0 && start.elapsed() < PEER_TIMEOUT {
        std::thread::sleep(Duration::from_millis(1));
    }
    Ok(())
}

fn pong_uds(args: &PongArgs) -> Result<()> {
    let start = Instant::now();
    let mut stream = loop {
        match UnixStream::connect(&args.socket) {
            Ok(s) => break s,
            Err(e) if start.elapsed() >= PEER_TIMEOUT => return Err(io("pong: connect")(e)),
            Err(_) => std::thread::sleep(Duration::from_millis(1)),
        }
    };
    let mut buf = vec![0.0f64; HEADER_BYTES / 8 + f64s_for(args.size_bytes)];
    let mut sink = 0u64;
    for i in 0..args.round_trips {
        stream.read_exact(as_bytes_mut(&mut buf)).map_err(io("pong: read"))?;
        if args.touch == Touch::Full {
            sink ^= read_all_values(&buf[HEADER_BYTES / 8..]);
            write_all_values(&mut buf[HEADER_BYTES / 8..], i);
        }
        stream.write_all(as_bytes(&buf)).map_err(io("pong: write"))?;
    }
    black_box(sink);
    Ok(())
}

/// A started pong side.
enum Pong {
    Process(Child),
    Thread(std::thread::JoinHandle<Result<()>>),
}

impl Pong {
    fn finish(self) -> Result<()> {
        match self {
            Pong::Process(mut child) => {
                let status = child.wait().map_err(io("waiting for the pong process"))?;
                if status.success() {
                    Ok(())
                } else {
                    Err(BenchError::Failed(format!("pong process exited with {status}")))
                }
            }
            Pong::Thread(h) => h.join().map_err(|_| BenchError::Failed("pong thread panicked".into()))?,
        }
    }

    /// The ping side's histogram once the pong side finished too; on a ping failure the pong
    /// side is killed and the failure returned.
    fn settle(self, measured: Result<Histogram<u64>>) -> Result<Histogram<u64>> {
        match measured {
            Ok(hist) => {
                self.finish()?;
                Ok(hist)
            }
            Err(e) => {
                self.kill();
                Err(e)
            }
        }
    }

    fn kill(self) {
        match self {
            Pong::Process(mut child) => {
                let _ = child.kill();
                let _ = child.wait();
            }
            Pong::Thread(_) => {}
        }
    }
}

pub(crate) fn new_histogram() -> Result<Histogram<u64>> {
    Histogram::new_with_bounds(1, 3_600_000_000_000, 3).map_err(|e| BenchError::Failed(format!("histogram: {e}")))
}

pub(crate) fn result_of(transport: &'static str, touch: Touch, size_bytes: usize, h: &Histogram<u64>) -> LatencyResult {
    LatencyResult { transport, touch, size_bytes, latency: TimingStats::of(h) }
}

/// Records one round trip as its one-way half.
pub(crate) fn record(h: &mut Histogram<u64>, round_trip: Duration) {
    let one_way = (round_trip.as_nanos() / 2).max(1) as u64;
    h.saturating_record(one_way);
}

/// Starts the pong side of a leg (called with the leg's [`PongArgs`]).
type StartPong<'a> = dyn FnMut(PongArgs) -> Result<Pong> + 'a;

/// One leg of a round: `iterations` measured round trips (after the warm-up) of `transport` at
/// payload `size`, in a run id of its own whose shared memory and socket directory are removed
/// afterwards however the leg ends.
fn leg(
    transport: Transport,
    opts: &BenchOptions,
    size: usize,
    iterations: usize,
    start: &mut StartPong<'_>,
) -> Result<Histogram<u64>> {
    let leg = Leg { run_id: RunIpc::fresh_run_id(), opts, size, iterations };
    let result = match transport {
        Transport::Iceoryx2 => ping_iceoryx2(leg, start),
        Transport::Uds => ping_uds(leg, start),
    };
    cleanup(leg.run_id)?;
    result
}

/// What one leg measures (see [`leg`]).
#[derive(Clone, Copy)]
struct Leg<'o> {
    run_id: u64,
    opts: &'o BenchOptions,
    size: usize,
    iterations: usize,
}

impl Leg<'_> {
    /// Round trips, warm-up included.
    fn total(&self) -> usize {
        self.opts.warmup + self.iterations
    }

    /// The pong side's arguments for this leg over `transport` (`socket`: the Unix socket's
    /// path, empty for iceoryx2).
    fn pong_args(&self, transport: Transport, socket: PathBuf) -> PongArgs {
        let (run_id, size_bytes, touch) = (self.run_id, self.size, self.opts.touch);
        PongArgs { transport, run_id, size_bytes, round_trips: self.total(), touch, socket }
    }
}

fn ping_iceoryx2(leg: Leg<'_>, start: &mut StartPong<'_>) -> Result<Histogram<u64>> {
    let Leg { run_id, opts, size, .. } = leg;
    {
        let run = RunIpc::new(run_id, "bench-ping")?;
        let spec = spec_for(size);
        let mut publisher = run.publisher(PING, spec)?;
        let mut sub = run.subscriber(PONG, spec)?;
        let total = leg.total();
        let pong = start(leg.pong_args(Transport::Iceoryx2, PathBuf::new()))?;
        let measured = (|| {
            publisher.wait_for_peers(1, PEER_TIMEOUT)?;
            sub.wait_for_peers(1, PEER_TIMEOUT)?;
            let mut hist = new_histogram()?;
            let mut sink = 0u64;
            for i in 0..total {
                check_stop()?;
                let t0 = Instant::now();
                publisher.publish_with(|h, s| {
                    h.block_index = i as u32;
                    if opts.touch == Touch::Full {
                        write_all_values(s, i);
                    }
                })?;
                let Some(block) = sub.receive(WaitMode::Spin, Instant::now() + PEER_TIMEOUT)? else {
                    let dead = run.dead_peers()?;
                    return Err(BenchError::Failed(if dead.is_empty() {
                        "no pong within the timeout".into()
                    } else {
                        "the pong process died".into()
                    }));
                };
                if opts.touch == Touch::Full {
                    sink ^= read_all_values(block.samples());
                }
                drop(block);
                let rtt = t0.elapsed();
                if i >= opts.warmup {
                    record(&mut hist, rtt);
                }
            }
            black_box(sink);
            Ok(hist)
        })();
        drop(sub);
        drop(publisher);
        pong.settle(measured)
    }
}

fn ping_uds(leg: Leg<'_>, start: &mut StartPong<'_>) -> Result<Histogram<u64>> {
    let Leg { run_id, opts, size, .. } = leg;
    let dir = root_dir_for(run_id);
    {
        std::fs::create_dir_all(&dir).map_err(io("creating the socket directory"))?;
        let socket = dir.join("bench.sock");
        let listener = UnixListener::bind(&socket).map_err(io("binding the socket"))?;
        listener.set_nonblocking(true).map_err(io("configuring the socket"))?;
        let total = leg.total();
        let pong = start(leg.pong_args(Transport::Uds, socket))?;
        let measured = (|| {
            let t_accept = Instant::now();
            let mut stream = loop {
                match listener.accept() {
                    Ok((s, _)) => break s,
                    Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                        check_stop()?;
                        if t_accept.elapsed() >= PEER_TIMEOUT {
                            return Err(BenchError::Failed("pong never connected".into()));
                        }
                        std::thread::sleep(Duration::from_millis(1));
                    }
                    Err(e) => return Err(io("accepting the pong connection")(e)),
                }
            };
            stream.set_nonblocking(false).map_err(io("configuring the socket"))?;
            stream.set_read_timeout(Some(PEER_TIMEOUT)).map_err(io("configuring the socket"))?;
            let mut buf = vec![0.0f64; HEADER_BYTES / 8 + f64s_for(size)];
            let mut hist = new_histogram()?;
            let mut sink = 0u64;
            for i in 0..total {
                check_stop()?;
                let t0 = Instant::now();
                buf[0] = i as f64; // the header slot: always touched
                if opts.touch == Touch::Full {
                    write_all_values(&mut buf[HEADER_BYTES / 8..], i);
                }
                stream.write_all(as_bytes(&buf)).map_err(io("ping: write"))?;
                stream.read_exact(as_bytes_mut(&mut buf)).map_err(io("ping: read"))?;
                sink ^= buf[0].to_bits();
                if opts.touch == Touch::Full {
                    sink ^= read_all_values(&buf[HEADER_BYTES / 8..]);
                }
                let rtt = t0.elapsed();
                if i >= opts.warmup {
                    record(&mut hist, rtt);
                }
            }
            black_box(sink);
            Ok(hist)
        })();
        pong.settle(measured)
    }
}

fn run_all(opts: &BenchOptions, start: &mut StartPong<'_>) -> Result<Vec<LatencyResult>> {
    if opts.iterations == 0 {
        return Err(BenchError::Failed("--iterations must be at least 1".into()));
    }
    if opts.transports.is_empty() {
        return Err(BenchError::Failed("--transport must name at least one transport".into()));
    }
    let rounds = opts.rounds.clamp(1, opts.iterations);
    let mut out = Vec::with_capacity(opts.sizes.len() * opts.transports.len());
    for &size in &opts.sizes {
        check_stop()?;
        let mut hists = Vec::with_capacity(opts.transports.len());
        for _ in &opts.transports {
            hists.push(new_histogram()?);
        }
        // Alternate the transports in rounds (and which goes first), so that a change in the
        // machine's load during the run affects both alike.
        for round in 0..rounds {
            let iterations = opts.iterations / rounds + usize::from(round < opts.iterations % rounds);
            let n = opts.transports.len();
            for k in 0..n {
                check_stop()?;
                let t = if round % 2 == 0 { k } else { n - 1 - k };
                let h = leg(opts.transports[t], opts, size, iterations, start)?;
                hists[t].add(&h).map_err(|e| BenchError::Failed(format!("histogram: {e}")))?;
            }
        }
        for (t, h) in opts.transports.iter().zip(&hists) {
            out.push(result_of(t.as_str(), opts.touch, size, h));
        }
    }
    Ok(out)
}

/// Runs the benchmark with the pong side in a second process: `pong_command()` must return a
/// [`Command`] that re-executes the binary with its hidden pong subcommand; the [`PongArgs`] are
/// appended as arguments. Results: per size, one row per transport in `opts.transports` order.
pub fn latency(opts: &BenchOptions, pong_command: &dyn Fn() -> Command) -> Result<Vec<LatencyResult>> {
    run_all(opts, &mut |args: PongArgs| {
        let child = pong_command()
            .args(args.to_args())
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .spawn()
            .map_err(io("starting the pong process"))?;
        Ok(Pong::Process(child))
    })
}

/// Runs the benchmark with the pong side on a thread of this process (each side with its own
/// node); for tests and quick checks, not the published numbers.
pub fn latency_in_threads(opts: &BenchOptions) -> Result<Vec<LatencyResult>> {
    run_all(opts, &mut |args: PongArgs| Ok(Pong::Thread(std::thread::spawn(move || run_pong(&args)))))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse() {
        assert_eq!(parse_sizes("1KiB,64KiB,1MiB").ok(), Some(vec![1024, 65536, 1 << 20]));
        assert_eq!(parse_size("4096").ok(), Some(4096));
        assert!(parse_size("4").is_err());
        assert!(parse_size("lots").is_err());
    }

    #[test]
    fn pong_args_round_trip() {
        let a = PongArgs {
            transport: Transport::Uds,
            run_id: 0xabc,
            size_bytes: 1024,
            round_trips: 7,
            touch: Touch::None,
            socket: PathBuf::from("/tmp/x.sock"),
        };
        assert_eq!(PongArgs::from_args(&a.to_args()).ok(), Some(a));
    }

    #[test]
    fn thread_bench_produces_ordered_percentiles() {
        let opts = BenchOptions { sizes: vec![1024], iterations: 50, warmup: 5, rounds: 3, ..Default::default() };
        let results = latency_in_threads(&opts).expect("bench");
        assert_eq!(results.len(), 2);
        assert_eq!(results[0].transport, "iceoryx2");
        assert_eq!(results[1].transport, "uds");
        for r in &results {
            let l = r.latency;
            assert_eq!(l.count, 50);
            assert!(l.p50_ns <= l.p99_ns && l.p99_ns <= l.p999_ns && l.p999_ns <= l.max_ns);
        }
    }

    #[test]
    fn one_transport_and_reversed_order() {
        let opts = BenchOptions {
            sizes: vec![64],
            iterations: 7,
            warmup: 1,
            rounds: 2,
            touch: Touch::None,
            transports: parse_transports("uds").unwrap(),
        };
        let r = latency_in_threads(&opts).expect("bench");
        assert_eq!(r.len(), 1);
        assert_eq!((r[0].transport, r[0].latency.count), ("uds", 7));
        let opts = BenchOptions { transports: parse_transports("uds,iceoryx2").unwrap(), ..opts };
        let r = latency_in_threads(&opts).expect("bench");
        assert_eq!(r.iter().map(|r| (r.transport, r.latency.count)).collect::<Vec<_>>(), [("uds", 7), ("iceoryx2", 7)]);
    }

    #[test]
    fn rows_keep_their_json_field_names() {
        let opts = BenchOptions { sizes: vec![64], iterations: 3, warmup: 0, rounds: 1, ..Default::default() };
        let h = {
            let mut h = new_histogram().unwrap();
            h.record(100).unwrap();
            h
        };
        let row = serde_json::to_value(result_of("uds", opts.touch, 64, &h)).unwrap();
        let mut keys: Vec<&str> = row.as_object().unwrap().keys().map(String::as_str).collect();
        keys.sort_unstable();
        assert_eq!(keys, ["count", "max_ns", "p50_ns", "p999_ns", "p99_ns", "size_bytes", "touch", "transport"]);
        assert_eq!(
            (row["transport"].as_str(), row["touch"].as_str(), row["count"].as_u64()),
            (Some("uds"), Some("full"), Some(1))
        );
    }

    #[test]
    fn transports_parse() {
        assert_eq!(parse_transports("iceoryx2,uds").ok(), Some(vec![Transport::Iceoryx2, Transport::Uds]));
        assert!(parse_transports("uds,uds").is_err());
        assert!(parse_transports("tcp").is_err());
        assert!(parse_transports("").is_err());
    }

    #[test]
    fn touch_reads_every_value() {
        let mut v = vec![0.0f64; 8 * 9 + 3];
        write_all_values(&mut v, 5);
        let want = v.iter().fold(0u64, |x, v| x ^ v.to_bits());
        assert_eq!(read_all_values(&v), want);
        // Flipping any one value's bits changes the result: no value is skipped.
        for i in 0..v.len() {
            let mut w = v.clone();
            w[i] = f64::from_bits(w[i].to_bits() ^ 1);
            assert_ne!(read_all_values(&w), want, "value {i} not read");
        }
    }
}
