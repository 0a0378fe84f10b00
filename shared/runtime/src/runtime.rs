//! The block loops of the pipeline, in one place: [`serve`] runs a [`BlockTask`] (the plant) on
//! every drive block that arrives, and [`PlayStreamer`] streams a play to it block by block and
//! collects the answers (the estimator side). Both own receiving (spin or event, with liveness
//! checks), pacing, publishing straight into loaned samples and the timing records; the tasks
//! only compute, so they are tested without any IPC.

use crate::block::{BlockPublisher, BlockSubscriber};
use crate::deadlines::LIVENESS_PERIOD;
use crate::process::check_peers;
use crate::stats::StatsWriter;
use crate::{monotonic_ns, Block, IpcError, RunIpc};
use rigloop_launch::{Mode, WaitMode};
use rigloop_protocol::{BlockHeader, BlockKind, RecordKind};
use rigloop_rig::PlayRequest;
use std::time::Instant;

/// What a task made of one block.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BlockOutcome {
    /// The output rows are written.
    Done,
    /// The play cannot go on (the specimen diverged): the block goes out zeroed and flagged
    /// [`BlockHeader::FLAG_DIVERGED`].
    Diverged,
}

/// A process's work on one block of a play, free of IPC: the plant integrates a drive block into
/// a response block.
pub trait BlockTask {
    /// A failure that ends the process.
    type Error: std::error::Error + Send + Sync + 'static;

    /// Handles one signal block: `header` is the drive block's (checked against the protocol,
    /// and a play's blocks arrive in order, first block first), `input` its valid rows, `output`
    /// as many rows of the output channels. Called once per block, in order.
    fn on_block(
        &mut self,
        header: &BlockHeader,
        input: &[f64],
        output: &mut [f64],
    ) -> Result<BlockOutcome, Self::Error>;
}

/// Why [`serve`] stopped.
#[derive(Debug, thiserror::Error)]
pub enum ServeError<E: std::error::Error + 'static> {
    /// The transport failed, a peer died or the protocol was broken.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// The task failed.
    #[error(transparent)]
    Task(E),
}

/// When blocks are processed: as they come (free), or block `b` of a play at
/// `t0 + b * period` (paced, `t0` the arrival of the play's first block).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Schedule {
    /// free or paced.
    pub mode: Mode,
    /// spin or event.
    pub wait: WaitMode,
    /// Paced mode: the block period in ns (`block * dt / pace`).
    pub period_ns: u64,
}

/// Receives the next block, checking peer liveness every [`LIVENESS_PERIOD`].
pub fn receive(run: &RunIpc, sub: &mut BlockSubscriber, wait: WaitMode, doing: &str) -> Result<Block, IpcError> {
    loop {
        if let Some(b) = sub.receive(wait, Instant::now() + LIVENESS_PERIOD)? {
            return Ok(b);
        }
        crate::heartbeat::beat();
        check_peers(run, doing)?;
    }
}

/// Where the next block of the current play must be, so a block out of order is an error.
#[derive(Debug, Clone, Copy, Default)]
struct Position {
    in_play: bool,
    repetition: u32,
    block: u32,
}

impl Position {
    /// Checks `h` against the expected position and advances; a play's first block starts one.
    fn advance(&mut self, h: &BlockHeader) -> Result<(), String> {
        if h.starts_play() {
            if self.in_play {
                return Err(format!("a new play started at {} before the last one ended", h.position()));
            }
        } else if !self.in_play || (h.repetition, h.block_index) != (self.repetition, self.block) {
            return Err(format!(
                "expected repetition {} block {} of the current play, got {}",
                self.repetition,
                self.block,
                h.position()
            ));
        }
        self.in_play = !h.ends_play();
        self.block = h.block_index.saturating_add(1);
        self.repetition = h.repetition;
        if self.block >= h.blocks_per_cycle {
            self.block = 0;
            self.repetition = self.repetition.saturating_add(1);
        }
        Ok(())
    }
}

/// Checks a drive block's header as the plant receives it, before anything is indexed by its
/// numbers: a consistent play position ([`BlockHeader::play_request`]), in order
/// ([`Position::advance`]), and no more valid rows than the service's block length. Returns the
/// valid rows.
fn check_signal_header(h: &BlockHeader, block: usize, position: &mut Position) -> Result<usize, String> {
    h.play_request().map_err(|e| e.to_string())?;
    let valid = h.valid_samples as usize;
    if valid > block {
        return Err(format!("{} holds {valid} rows, more than the block length {block}", h.position()));
    }
    position.advance(h)?;
    Ok(valid)
}

/// Runs `task` on every drive block from `input`, publishing its answer on `output`, until the
/// sender ends its stream. Every block's timing (transport latency, compute time and, paced,
/// lateness and deadline misses) goes to `stats`.
pub fn serve<T: BlockTask>(
    run: &RunIpc,
    input: &mut BlockSubscriber,
    output: &mut BlockPublisher,
    stats: &mut StatsWriter,
    schedule: Schedule,
    task: &mut T,
) -> Result<(), ServeError<T::Error>> {
    let paced = schedule.mode == Mode::Paced;
    // Decided once the process is hardened: a SCHED_FIFO plant sleeps until a short margin
    // before each slot and receives without unbounded spinning (`crate::wait`).
    let realtime = crate::wait::running_realtime();
    let spin = schedule.wait == WaitMode::Spin;
    input.set_realtime(realtime);
    let margin_ns = crate::wait::sleep_margin_ns(spin, realtime, schedule.period_ns);
    let deadline_wait = paced.then(|| crate::wait::WaitMethod::deadline(spin, realtime, schedule.period_ns));
    crate::heartbeat::report_sched(deadline_wait, crate::wait::WaitMethod::receive(spin, realtime));
    let out_channels = output.spec().channels;
    let mut position = Position::default();
    let mut play_t0 = 0u64;
    let mut play_index = 0u64;
    loop {
        let (blk, lateness, miss) = if paced && position.in_play {
            let slot = play_t0 + play_index * schedule.period_ns;
            crate::wait::wait_until(slot, margin_ns);
            match input.try_receive()? {
                Some(b) => (b, monotonic_ns().saturating_sub(slot) as f64, 0.0),
                None => {
                    let b = receive(run, input, schedule.wait, "waiting for a drive block")?;
                    (b, monotonic_ns().saturating_sub(slot) as f64, 1.0)
                }
            }
        } else {
            (receive(run, input, schedule.wait, "waiting for a drive block")?, 0.0, 0.0)
        };
        let recv_ns = monotonic_ns();
        let h = *blk.header();
        let bad = |source| IpcError::Header { service: input.service().to_string(), source };
        match h.kind().map_err(bad)? {
            BlockKind::EndOfStream => break,
            BlockKind::Records => {
                return Err(IpcError::Protocol {
                    service: input.service().to_string(),
                    reason: "a records block arrived on a signal service".into(),
                }
                .into())
            }
            BlockKind::Signal => {}
        }
        h.play_request().map_err(bad)?;
        let valid = check_signal_header(&h, input.spec().block, &mut position)
            .map_err(|reason| IpcError::Protocol { service: input.service().to_string(), reason })?;
        if h.starts_play() {
            play_t0 = recv_ns;
            play_index = 0;
        }
        let rows = blk.valid();
        let mut task_error = None;
        let compute_ns = output.publish_with(|rh, out| {
            *rh = h;
            rh.flags &= BlockHeader::FLAG_LAST_BLOCK_OF_CYCLE;
            let t0 = monotonic_ns();
            let dst = &mut out[..valid * out_channels];
            match task.on_block(&h, rows, dst) {
                Ok(BlockOutcome::Done) => {}
                Ok(BlockOutcome::Diverged) => {
                    out.fill(0.0);
                    rh.flags |= BlockHeader::FLAG_DIVERGED;
                }
                Err(e) => task_error = Some(e),
            }
            monotonic_ns() - t0
        })?;
        if let Some(e) = task_error {
            return Err(ServeError::Task(e));
        }
        drop(blk);
        let late = if paced { lateness } else { -1.0 };
        stats.push(
            RecordKind::PlantBlock,
            [recv_ns.saturating_sub(h.publish_ns) as f64, compute_ns as f64, late, miss],
        )?;
        crate::heartbeat::beat_records(1);
        play_index += 1;
        if h.ends_play() {
            stats.flush()?;
        }
    }
    Ok(())
}

/// How a streamed play ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlayOutcome {
    /// Every measured block came back.
    Measured,
    /// The plant flagged the play diverged.
    Diverged,
}

/// The estimator side of the loop: streams each play to the plant as blocks (at most `window`
/// in flight: 1 in free mode, a few in paced mode) and collects the response blocks of the
/// measured repetitions, checking that each answers the block sent.
pub struct PlayStreamer {
    drive: BlockPublisher,
    response: BlockSubscriber,
    wait: WaitMode,
    window: usize,
    injector: Option<crate::inject::Injector>,
}

impl std::fmt::Debug for PlayStreamer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PlayStreamer").field("window", &self.window).finish_non_exhaustive()
    }
}

impl PlayStreamer {
    /// A streamer over the run's drive publisher and response subscriber.
    ///
    /// Create it after [`crate::realtime::harden`]: a streamer under `SCHED_FIFO` receives the
    /// responses with a short, duty-guarded spin before it blocks
    /// ([`BlockSubscriber::set_realtime`]), and it reports its scheduling and wait to the
    /// heartbeat for the run's summary.
    pub fn new(drive: BlockPublisher, mut response: BlockSubscriber, wait: WaitMode, window: usize) -> PlayStreamer {
        let realtime = crate::wait::running_realtime();
        response.set_realtime(realtime);
        crate::heartbeat::report_sched(None, crate::wait::WaitMethod::receive(wait == WaitMode::Spin, realtime));
        PlayStreamer { drive, response, wait, window: window.max(1), injector: None }
    }

    /// Fires `injector`'s faults before the drive blocks they name (`rigloop run --inject`).
    pub fn set_injector(&mut self, injector: crate::inject::Injector) {
        self.injector = Some(injector);
    }

    /// The drive publisher (handshake, fault injection, waiting until the plant left).
    pub fn drive(&mut self) -> &mut BlockPublisher {
        &mut self.drive
    }

    /// The response subscriber (handshake).
    pub fn response(&self) -> &BlockSubscriber {
        &self.response
    }

    /// Plays `drive` (one cycle, `n_in` channels interleaved) as `request` says; the measured
    /// repetitions' responses land in `response` back to back. Each response block's latency goes
    /// to `stats`.
    pub fn play(
        &mut self,
        run: &RunIpc,
        request: &PlayRequest,
        drive: &[f64],
        response: &mut [f64],
        stats: &mut StatsWriter,
    ) -> Result<PlayOutcome, IpcError> {
        let block = self.drive.spec().block;
        let n_in = self.drive.spec().channels;
        let n_out = self.response.spec().channels;
        let n = drive.len() / n_in;
        let bpc = n.div_ceil(block);
        let total = request.repetitions() as usize * bpc;
        let (mut sent, mut received) = (0usize, 0usize);
        let mut diverged = false;
        while received < total {
            if sent < total && sent - received < self.window {
                if crate::stop::requested().is_some() {
                    // A polite stop ends the play between blocks (`crate::stop`).
                    return Err(IpcError::Interrupted { service: self.drive.service().to_string() });
                }
                if let Some(injector) = &mut self.injector {
                    injector.before_block(run, request);
                }
                crate::heartbeat::beat();
                let (rep, b) = (sent / bpc, sent % bpc);
                let start = b * block;
                let valid = block.min(n - start);
                let src = &drive[start * n_in..(start + valid) * n_in];
                self.drive.publish_with(|h, out| {
                    *h = BlockHeader::signal(request, rep as u32, b as u32, bpc as u32, valid as u32);
                    out[..valid * n_in].copy_from_slice(src);
                })?;
                sent += 1;
                continue;
            }
            let blk = receive(run, &mut self.response, self.wait, "waiting for a response block")?;
            let recv_ns = monotonic_ns();
            let h = *blk.header();
            let (rep, b) = (received / bpc, received % bpc);
            let expected = BlockHeader::signal(request, rep as u32, b as u32, bpc as u32, 0);
            if h.kind != BlockKind::Signal as u32 || !expected.same_position(&h) {
                return Err(IpcError::Protocol {
                    service: self.response.service().to_string(),
                    reason: format!("expected {}, got {}", expected.position(), h.position()),
                });
            }
            diverged |= h.has_flag(BlockHeader::FLAG_DIVERGED);
            if rep >= request.lead_in as usize && !diverged {
                let m = rep - request.lead_in as usize;
                let start = b * block;
                let valid = (h.valid_samples as usize).min(block.min(n - start));
                let dst = &mut response[(m * n + start) * n_out..(m * n + start + valid) * n_out];
                dst.copy_from_slice(&blk.valid()[..valid * n_out]);
            }
            drop(blk);
            stats.push(RecordKind::Response, [recv_ns.saturating_sub(h.publish_ns) as f64, 0.0, 0.0, 0.0])?;
            crate::heartbeat::beat_records(1);
            received += 1;
        }
        stats.flush()?;
        Ok(if diverged { PlayOutcome::Diverged } else { PlayOutcome::Measured })
    }

    /// Tells the plant that the run is over.
    pub fn end_of_stream(&mut self) -> Result<(), IpcError> {
        self.drive.publish_with(|h, _| *h = BlockHeader::end_of_stream())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rigloop_rig::Phase;

    #[test]
    fn blocks_out_of_order_are_refused() {
        let req = PlayRequest { phase: Phase::Iteration, cycle: 1, lead_in: 1, measured: 1 };
        let mut p = Position::default();
        for rep in 0..2 {
            for b in 0..3 {
                p.advance(&BlockHeader::signal(&req, rep, b, 3, 8)).unwrap();
            }
        }
        assert!(!p.in_play);
        assert!(p.advance(&BlockHeader::signal(&req, 0, 1, 3, 8)).is_err(), "a play must start at its first block");
        p.advance(&BlockHeader::signal(&req, 0, 0, 3, 8)).unwrap();
        assert!(p.advance(&BlockHeader::signal(&req, 0, 2, 3, 8)).is_err(), "a skipped block is an error");
    }

    #[test]
    fn a_header_claiming_more_rows_than_the_block_is_refused() {
        let req = PlayRequest { phase: Phase::Iteration, cycle: 1, lead_in: 0, measured: 1 };
        let mut p = Position::default();
        assert_eq!(check_signal_header(&BlockHeader::signal(&req, 0, 0, 2, 8), 8, &mut p), Ok(8));
        let e = check_signal_header(&BlockHeader::signal(&req, 0, 1, 2, 9), 8, &mut p).unwrap_err();
        assert!(e.contains("more than the block length"), "{e}");
    }

    fn header() -> impl proptest::strategy::Strategy<Value = BlockHeader> {
        use proptest::prelude::*;
        // small values hit the consistent cases, any u32 the extremes
        let field = || prop_oneof![0u32..6, any::<u32>()];
        (field(), field(), field(), field(), field(), field(), field(), field(), field(), field()).prop_map(
            |(kind, phase, cycle, repetition, block_index, bpc, valid, lead_in, measured, flags)| BlockHeader {
                kind: kind % 4,
                phase,
                cycle,
                repetition,
                block_index,
                blocks_per_cycle: bpc,
                valid_samples: valid,
                lead_in,
                measured,
                flags,
                ..BlockHeader::default()
            },
        )
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig {
            cases: std::env::var("RIGLOOP_FUZZ_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(512),
            ..proptest::prelude::ProptestConfig::default()
        })]

        /// Random block headers as the plant receives them, alone and after a valid start: an
        /// error or a checked row count within the block, never a panic.
        #[test]
        fn random_drive_headers_never_panic(
            headers in proptest::collection::vec(header(), 1..40),
            block in 1usize..64,
        ) {
            let mut p = Position::default();
            let req = PlayRequest { phase: Phase::Iteration, cycle: 1, lead_in: 1, measured: 1 };
            let _ = check_signal_header(&BlockHeader::signal(&req, 0, 0, 4, 1), block, &mut p);
            for h in &headers {
                let _ = h.kind();
                let _ = h.record_kind();
                let _ = h.position();
                if let Ok(valid) = check_signal_header(h, block, &mut p) {
                    proptest::prop_assert!(valid <= block);
                }
            }
        }
    }
}
