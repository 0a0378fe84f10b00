//! rigloop's recorder process: subscribes to the plant's and the estimator's stats services,
//! blocking on iceoryx2 events (never spinning), records timing into HdrHistograms (3
//! significant digits, preallocated, so recording never allocates) and hands convergence
//! records and the final histograms to a writer thread through a crossbeam channel, so the IPC
//! loop never waits on the disk.
//!
//! It writes into the run directory: `convergence.csv`, `histograms/<name>.hgrm` (HdrHistogram
//! percentile distribution text), `histograms/timing.hlog` (HdrHistogram interval log, V2
//! deflate-compressed, an interval per second and histogram, tagged by name) and `pipeline/timing.json` (the
//! `timing` and `deadline_misses` members of the summary, merged by the supervisor).
//!
//! The interval log grows while the run goes on: every [`hlog_interval`] (1 s by default) the IPC
//! loop swaps its interval histograms for a spare set and hands the full set to the writer
//! thread, which appends one tagged entry per histogram that counted something and flushes; the
//! end of the run appends the last interval. The whole-run histograms are the sum of the
//! intervals.

use hdrhistogram::serialization::interval_log::{IntervalLogWriterBuilder, Tag};
use hdrhistogram::serialization::V2DeflateSerializer;
use hdrhistogram::Histogram;
use rigloop_launch::{Mode, ProcessArgs};
use rigloop_protocol::record::RECORD_COLUMNS;
use rigloop_protocol::{BlockKind, Channel, RecordKind, ServiceSpec};
use rigloop_rundir::{ConvergenceWriter, RunDir, RunDirError, TimingReport, TimingStats};
use rigloop_runtime::process::{check_peers, LIVENESS_PERIOD};
use rigloop_runtime::{wait_any, IpcError, RunIpc};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// The timing histograms (contract names), in index order.
pub const HISTOGRAMS: [&str; 5] =
    ["drive_latency", "response_latency", "plant_block_compute", "estimator_correction", "paced_lateness"];
const DRIVE: usize = 0;
const RESPONSE: usize = 1;
const COMPUTE: usize = 2;
const CORRECTION: usize = 3;
const LATENESS: usize = 4;

/// Largest value a histogram tracks (ns); larger values are clamped to it.
pub const HIGHEST_NS: u64 = 3_600_000_000_000;

/// Why the recorder failed.
#[derive(Debug, thiserror::Error)]
pub enum RecorderError {
    /// The run directory could not be read or written (exit 3; the supervisor checked it).
    #[error(transparent)]
    RunDir(#[from] RunDirError),
    /// The transport failed, a peer died or a sequence gap was seen (exit 3).
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// Writing a histogram file failed (exit 3).
    #[error("{path}: cannot write: {source}")]
    Io {
        /// The file.
        path: String,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// The writer thread failed or vanished (exit 3).
    #[error("the recorder's writer thread failed: {0}")]
    Writer(String),
}

impl RecorderError {
    /// The process's exit code: every recorder failure is a runtime failure (3).
    pub fn exit_code(&self) -> u8 {
        3
    }
}

/// A fresh histogram: 1 ns .. [`HIGHEST_NS`], 3 significant digits, fully preallocated.
pub fn new_histogram() -> Histogram<u64> {
    Histogram::new_with_bounds(1, HIGHEST_NS, 3).expect("valid histogram bounds")
}

/// HdrHistogram's percentile distribution text (as Java's `outputPercentileDistribution` with 5
/// ticks per half distance and a value scale of 1: values in ns).
pub fn percentile_text(h: &Histogram<u64>) -> String {
    let mut s = String::from("       Value     Percentile TotalCount 1/(1-Percentile)\n\n");
    let mut total = 0u64;
    if h.is_empty() {
        return s;
    }
    for v in h.iter_quantiles(5) {
        total += v.count_since_last_iteration();
        let q = v.quantile_iterated_to();
        let value = v.value_iterated_to() as f64;
        if q < 1.0 {
            let _ = writeln!(s, "{value:12.3} {q:2.12} {total:10} {:14.2}", 1.0 / (1.0 - q));
        } else {
            let _ = writeln!(s, "{value:12.3} {q:2.12} {total:10}");
        }
    }
    let _ = writeln!(s, "#[Mean    = {:12.3}, StdDeviation   = {:12.3}]", h.mean(), h.stdev());
    let _ = writeln!(s, "#[Max     = {:12.3}, Total count    = {:12}]", h.max() as f64, h.len());
    let _ = writeln!(s, "#[Buckets = {:12}, SubBuckets     = {:12}]", h.buckets(), h.distinct_values());
    s
}

/// How often the recorder appends an interval to `histograms/timing.hlog` by default.
pub const HLOG_INTERVAL: std::time::Duration = std::time::Duration::from_secs(1);

/// The environment variable that overrides [`HLOG_INTERVAL`] (milliseconds, at least 1), for
/// tests and for watching short runs closely.
pub const HLOG_INTERVAL_ENV: &str = "RIGLOOP_HLOG_INTERVAL_MS";

/// The interval period: [`HLOG_INTERVAL_ENV`] when it holds a positive integer, else
/// [`HLOG_INTERVAL`].
pub fn hlog_interval() -> std::time::Duration {
    std::env::var(HLOG_INTERVAL_ENV)
        .ok()
        .and_then(|v| v.trim().parse::<u64>().ok())
        .filter(|&ms| ms > 0)
        .map(std::time::Duration::from_millis)
        .unwrap_or(HLOG_INTERVAL)
}

/// The histograms of one interval, with its start and end as offsets from the recorder's start.
struct Interval {
    histograms: Vec<Histogram<u64>>,
    start: std::time::Duration,
    end: std::time::Duration,
}

enum Msg {
    Convergence { iteration: u32, channel: usize, error_pct: f64 },
    Flush,
    Interval(Interval),
    Finish { last: Interval, deadline_misses: u64 },
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> RecorderError + '_ {
    move |source| RecorderError::Io { path: path.display().to_string(), source }
}

fn log_err(path: &Path) -> impl FnOnce(String) -> RecorderError + '_ {
    move |e| RecorderError::Writer(format!("{}: cannot write the interval log: {e}", path.display()))
}

/// The histograms a mode fills (indices into [`HISTOGRAMS`]).
fn used(mode: Mode) -> &'static [usize] {
    match mode {
        Mode::Free => &[DRIVE, RESPONSE, COMPUTE, CORRECTION],
        Mode::Paced => &[DRIVE, RESPONSE, COMPUTE, CORRECTION, LATENESS],
    }
}

/// The interval log being written: text of the intervals not yet on disk.
struct IntervalLog {
    serializer: V2DeflateSerializer,
    buf: Vec<u8>,
    mode: Mode,
}

impl IntervalLog {
    /// Appends one interval to the buffer, one entry per used histogram that counted something
    /// (`all`: every used one, so every histogram of the mode appears in the log), and adds the
    /// interval's counts to `totals`.
    fn append(&mut self, iv: &Interval, all: bool, totals: &mut [Histogram<u64>]) -> Result<(), String> {
        let mut w = IntervalLogWriterBuilder::new()
            .begin_log_with(&mut self.buf, &mut self.serializer)
            .map_err(|e| e.to_string())?;
        for &i in used(self.mode) {
            let h = &iv.histograms[i];
            if h.is_empty() && !all {
                continue;
            }
            totals[i].add(h).map_err(|e| format!("{e:?}"))?;
            w.write_histogram(h, iv.start, iv.end.saturating_sub(iv.start), Tag::new(HISTOGRAMS[i]))
                .map_err(|e| format!("{e:?}"))?;
        }
        Ok(())
    }

    /// Writes the buffered text to the end of the file and empties the buffer.
    fn write_to(&mut self, file: &mut std::fs::File) -> std::io::Result<()> {
        std::io::Write::write_all(file, &self.buf)?;
        self.buf.clear();
        Ok(())
    }
}

/// The writer thread: the convergence CSV, the interval log (appended and flushed after every
/// interval, so it can be watched while the run goes on) and, at the end, the whole-run
/// histograms (the sum of the intervals) and `pipeline/timing.json`. Interval histograms are
/// reset and handed back through `back` for reuse, so the IPC loop never allocates for them.
fn writer_thread(
    run_dir: RunDir,
    channels: Vec<String>,
    mode: Mode,
    base_time: std::time::SystemTime,
    rx: crossbeam::channel::Receiver<Msg>,
    back: crossbeam::channel::Sender<Vec<Histogram<u64>>>,
) -> Result<(), RecorderError> {
    let mut csv = ConvergenceWriter::create(&run_dir, channels)?;
    let dir = run_dir.histograms_dir();
    std::fs::create_dir_all(&dir).map_err(io_err(&dir))?;
    let log_path = dir.join("timing.hlog");
    let mut file = std::fs::File::create(&log_path).map_err(io_err(&log_path))?;
    let mut log = IntervalLog { serializer: V2DeflateSerializer::new(), buf: Vec::new(), mode };
    IntervalLogWriterBuilder::new()
        .add_comment("rigloop timing histograms, values in ns, one interval per histogram and period")
        .with_start_time(base_time)
        .with_base_time(base_time)
        .begin_log_with(&mut log.buf, &mut log.serializer)
        .map_err(io_err(&log_path))?;
    log.write_to(&mut file).map_err(io_err(&log_path))?;
    let mut totals: Vec<Histogram<u64>> = (0..HISTOGRAMS.len()).map(|_| new_histogram()).collect();
    for msg in rx {
        match msg {
            Msg::Convergence { iteration, channel, error_pct } => csv.push(iteration, channel, error_pct)?,
            Msg::Flush => csv.flush()?,
            Msg::Interval(mut iv) => {
                log.append(&iv, false, &mut totals).map_err(log_err(&log_path))?;
                log.write_to(&mut file).map_err(io_err(&log_path))?;
                iv.histograms.iter_mut().for_each(Histogram::reset);
                let _ = back.send(iv.histograms);
            }
            Msg::Finish { last, deadline_misses } => {
                csv.flush()?;
                log.append(&last, true, &mut totals).map_err(log_err(&log_path))?;
                log.write_to(&mut file).map_err(io_err(&log_path))?;
                file.sync_all().map_err(io_err(&log_path))?;
                return write_histograms(&run_dir, &totals, mode, deadline_misses);
            }
        }
    }
    Err(RecorderError::Writer("the IPC loop ended without final histograms".into()))
}

fn write_histograms(
    run_dir: &RunDir,
    hs: &[Histogram<u64>],
    mode: Mode,
    deadline_misses: u64,
) -> Result<(), RecorderError> {
    let dir = run_dir.histograms_dir();
    let mut timing = BTreeMap::new();
    for &i in used(mode) {
        let name = HISTOGRAMS[i];
        let path = dir.join(format!("{name}.hgrm"));
        std::fs::write(&path, percentile_text(&hs[i])).map_err(io_err(&path))?;
        timing.insert(name.to_string(), TimingStats::of(&hs[i]));
    }
    let report = TimingReport { timing, deadline_misses: (mode == Mode::Paced).then_some(deadline_misses) };
    Ok(run_dir.write_timing(&report)?)
}

/// The recorder process: records until both senders ended their streams.
pub fn run_recorder(args: &ProcessArgs) -> Result<(), RecorderError> {
    let dir = RunDir::new(&args.run_dir);
    let channels = dir.read_channels()?.output_names();
    let run = RunIpc::new(args.run_id, "recorder")?;
    let mut plant = run.subscriber(Channel::PlantStats, ServiceSpec::records())?;
    let mut estimator = run.subscriber(Channel::EstimatorStats, ServiceSpec::records())?;
    let (tx, rx) = crossbeam::channel::unbounded();
    // Two sets of interval histograms: one filled here, one on its way to the writer or back.
    let (back_tx, back_rx) = crossbeam::channel::bounded(2);
    let fresh = || -> Vec<Histogram<u64>> { (0..HISTOGRAMS.len()).map(|_| new_histogram()).collect() };
    let _ = back_tx.send(fresh());
    let mode = args.mode;
    let base_time = std::time::SystemTime::now();
    let started = std::time::Instant::now();
    let period = hlog_interval();
    let writer = std::thread::spawn(move || writer_thread(dir, channels, mode, base_time, rx, back_tx));
    let mut hs = fresh();
    let mut interval_start = std::time::Duration::ZERO;
    let mut misses = 0u64;
    let mut ended = [false, false];
    let result = (|| -> Result<(), RecorderError> {
        while !(ended[0] && ended[1]) {
            rigloop_runtime::heartbeat::beat();
            let mut got = false;
            for (k, sub) in [&mut plant, &mut estimator].into_iter().enumerate() {
                while let Some(b) = sub.try_receive()? {
                    got = true;
                    let h = *b.header();
                    let bad = |source| IpcError::Header { service: sub.service().to_string(), source };
                    let kind = match h.kind().map_err(bad)? {
                        BlockKind::EndOfStream => {
                            ended[k] = true;
                            continue;
                        }
                        BlockKind::Signal => {
                            return Err(IpcError::Protocol {
                                service: sub.service().to_string(),
                                reason: "a signal block arrived on a statistics service".into(),
                            }
                            .into())
                        }
                        BlockKind::Records => h.record_kind().map_err(bad)?,
                    };
                    let mut convergence = false;
                    for row in b.valid().chunks_exact(RECORD_COLUMNS) {
                        match kind {
                            RecordKind::PlantBlock => {
                                hs[DRIVE].saturating_record(row[0] as u64);
                                hs[COMPUTE].saturating_record(row[1] as u64);
                                if row[2] >= 0.0 {
                                    hs[LATENESS].saturating_record(row[2] as u64);
                                }
                                if row[3] > 0.0 {
                                    misses += 1;
                                }
                            }
                            RecordKind::Response => hs[RESPONSE].saturating_record(row[0] as u64),
                            RecordKind::Convergence => {
                                if row[1] == 0.0 {
                                    hs[CORRECTION].saturating_record(row[3] as u64);
                                }
                                convergence = true;
                                let _ = tx.send(Msg::Convergence {
                                    iteration: row[0] as u32,
                                    channel: row[1] as usize,
                                    error_pct: row[2],
                                });
                            }
                        }
                    }
                    if convergence {
                        let _ = tx.send(Msg::Flush);
                    }
                }
            }
            if ended[0] && ended[1] {
                break;
            }
            // Hand the interval to the writer once a period has passed, if a spare set is back
            // (if the writer lags, the interval simply grows: nothing is lost).
            let now = started.elapsed();
            if now >= interval_start + period {
                if let Ok(spare) = back_rx.try_recv() {
                    let histograms = std::mem::replace(&mut hs, spare);
                    let _ = tx.send(Msg::Interval(Interval { histograms, start: interval_start, end: now }));
                    interval_start = now;
                }
            }
            if !got {
                check_peers(&run, "the recorder waited for statistics")?;
            }
            let until_tick = (interval_start + period).saturating_sub(started.elapsed());
            wait_any(&[&plant, &estimator], LIVENESS_PERIOD.min(until_tick.max(std::time::Duration::from_millis(1))))?;
        }
        Ok(())
    })();
    if let Err(e) = result {
        drop(tx);
        let _ = writer.join();
        return Err(e);
    }
    let last = Interval { histograms: hs, start: interval_start, end: started.elapsed() };
    let _ = tx.send(Msg::Finish { last, deadline_misses: misses });
    drop(tx);
    writer.join().map_err(|_| RecorderError::Writer("it panicked".into()))?
}
