//! rigloop's recorder process: subscribes to the plant's and the estimator's stats services,
//! blocking on iceoryx2 events (never spinning), records timing into HdrHistograms (3
//! significant digits, preallocated, so recording never allocates) and hands convergence
//! records and the final histograms to a writer thread through a crossbeam channel, so the IPC
//! loop never waits on the disk.
//!
//! It writes into the run directory: `convergence.csv`, `histograms/<name>.hgrm` (HdrHistogram
//! percentile distribution text), `histograms/timing.hlog` (HdrHistogram interval log, V2
//! compressed, one interval per histogram, tagged by name) and `pipeline/timing.json` (the
//! `timing` and `deadline_misses` members of the summary, merged by the supervisor).

use hdrhistogram::serialization::interval_log::{IntervalLogWriterBuilder, Tag};
use hdrhistogram::serialization::V2DeflateSerializer;
use hdrhistogram::Histogram;
use rigloop_ipc::process::{check_peers, LIVENESS_PERIOD};
use rigloop_ipc::{wait_any, IpcError, RunIpc};
use rigloop_protocol::record::RECORD_COLUMNS;
use rigloop_protocol::{BlockKind, Channel, Mode, ProcessArgs, RecordKind, ServiceSpec};
use rigloop_rundir::{ConvergenceWriter, RunDir, RunDirError, TimingReport, TimingStats};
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

/// The stats of one histogram.
pub fn stats_of(h: &Histogram<u64>) -> TimingStats {
    TimingStats {
        count: h.len(),
        p50_ns: h.value_at_quantile(0.5),
        p99_ns: h.value_at_quantile(0.99),
        p999_ns: h.value_at_quantile(0.999),
        max_ns: h.max(),
    }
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

enum Msg {
    Convergence { iteration: u32, channel: usize, error_pct: f64 },
    Flush,
    Finish { histograms: Vec<Histogram<u64>>, mode: Mode, deadline_misses: u64 },
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> RecorderError + '_ {
    move |source| RecorderError::Io { path: path.display().to_string(), source }
}

fn writer_thread(
    run_dir: RunDir,
    channels: Vec<String>,
    rx: crossbeam::channel::Receiver<Msg>,
) -> Result<(), RecorderError> {
    let mut csv = ConvergenceWriter::create(&run_dir, channels)?;
    for msg in rx {
        match msg {
            Msg::Convergence { iteration, channel, error_pct } => csv.push(iteration, channel, error_pct)?,
            Msg::Flush => csv.flush()?,
            Msg::Finish { histograms, mode, deadline_misses } => {
                csv.flush()?;
                return write_histograms(&run_dir, &histograms, mode, deadline_misses);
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
    std::fs::create_dir_all(&dir).map_err(io_err(&dir))?;
    let used: Vec<usize> = match mode {
        Mode::Free => vec![DRIVE, RESPONSE, COMPUTE, CORRECTION],
        Mode::Paced => vec![DRIVE, RESPONSE, COMPUTE, CORRECTION, LATENESS],
    };
    let mut timing = BTreeMap::new();
    let log_path = dir.join("timing.hlog");
    let mut log = Vec::new();
    {
        let mut serializer = V2DeflateSerializer::new();
        let mut w = IntervalLogWriterBuilder::new()
            .with_base_time(std::time::SystemTime::now())
            .begin_log_with(&mut log, &mut serializer)
            .map_err(|e| RecorderError::Writer(format!("interval log: {e:?}")))?;
        for &i in &used {
            let name = HISTOGRAMS[i];
            let path = dir.join(format!("{name}.hgrm"));
            std::fs::write(&path, percentile_text(&hs[i])).map_err(io_err(&path))?;
            timing.insert(name.to_string(), stats_of(&hs[i]));
            w.write_histogram(&hs[i], std::time::Duration::ZERO, std::time::Duration::ZERO, Tag::new(name))
                .map_err(|e| RecorderError::Writer(format!("interval log: {e:?}")))?;
        }
    }
    std::fs::write(&log_path, log).map_err(io_err(&log_path))?;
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
    let writer = std::thread::spawn(move || writer_thread(dir, channels, rx));
    let mut hs: Vec<Histogram<u64>> = (0..HISTOGRAMS.len()).map(|_| new_histogram()).collect();
    let mut misses = 0u64;
    let mut ended = [false, false];
    let result = (|| -> Result<(), RecorderError> {
        while !(ended[0] && ended[1]) {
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
            if !got {
                check_peers(&run, "the recorder waited for statistics")?;
            }
            wait_any(&[&plant, &estimator], LIVENESS_PERIOD)?;
        }
        Ok(())
    })();
    if let Err(e) = result {
        drop(tx);
        let _ = writer.join();
        return Err(e);
    }
    let _ = tx.send(Msg::Finish { histograms: hs, mode: args.mode, deadline_misses: misses });
    drop(tx);
    writer.join().map_err(|_| RecorderError::Writer("it panicked".into()))?
}
