//! The recorder's writer thread: the convergence CSV, the interval log `histograms/timing.hlog`
//! and, at the end, the whole-run histograms and `pipeline/timing.json`. The IPC loop hands it
//! [`Msg`]s, so it never waits on the disk.

use crate::histograms::{new_histogram, percentile_text, used, HISTOGRAMS};
use crate::RecorderError;
use hdrhistogram::serialization::interval_log::{IntervalLogWriterBuilder, Tag};
use hdrhistogram::serialization::V2DeflateSerializer;
use hdrhistogram::Histogram;
use rigloop_launch::Mode;
use rigloop_rundir::{ConvergenceWriter, RunDir, TimingReport, TimingStats};
use std::collections::BTreeMap;
use std::path::Path;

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
pub struct Interval {
    pub histograms: Vec<Histogram<u64>>,
    pub start: std::time::Duration,
    pub end: std::time::Duration,
}

/// What the IPC loop hands the writer thread.
pub enum Msg {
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
pub fn writer_thread(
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
