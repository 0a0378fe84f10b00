//! The recorder's IPC loop: it subscribes to the plant's and the estimator's statistics
//! services, blocking on iceoryx2 events (never spinning), records timing into the interval
//! histograms and hands convergence records and full intervals to the writer thread.

use crate::histograms::{new_histogram, COMPUTE, CORRECTION, DRIVE, HISTOGRAMS, LATENESS, RESPONSE};
use crate::writer::{hlog_interval, writer_thread, Interval, Msg};
use crate::RecorderError;
use hdrhistogram::Histogram;
use rigloop_launch::ProcessArgs;
use rigloop_protocol::record::RECORD_COLUMNS;
use rigloop_protocol::{BlockKind, Channel, RecordKind, ServiceSpec};
use rigloop_rundir::RunDir;
use rigloop_runtime::process::{check_peers, LIVENESS_PERIOD};
use rigloop_runtime::{wait_any, IpcError, RunIpc};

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
