//! The plant process as a [`Rig`]: every play streamed to it block by block over iceoryx2 by the
//! runtime's [`PlayStreamer`], the response blocks collected; convergence records go to the
//! recorder on the same statistics service as the response latencies.

use rigloop_estimator::IterationRecord;
use rigloop_protocol::RecordKind;
use rigloop_rig::{PlayRequest, Rig, RigError};
use rigloop_runtime::runtime::{PlayOutcome, PlayStreamer};
use rigloop_runtime::stats::StatsWriter;
use rigloop_runtime::{IpcError, RunIpc};

/// The plant process behind the drive and response services.
pub struct IpcRig {
    run: RunIpc,
    streamer: PlayStreamer,
    stats: StatsWriter,
}

impl IpcRig {
    /// A rig over an open run with its streamer and statistics writer.
    pub fn new(run: RunIpc, streamer: PlayStreamer, stats: StatsWriter) -> IpcRig {
        IpcRig { run, streamer, stats }
    }

    /// Sends a cycle's errors to the recorder: one row per output channel.
    pub fn record_iteration(&mut self, r: &IterationRecord) -> Result<(), IpcError> {
        for (c, e) in r.error_pct.iter().enumerate() {
            self.stats.push(RecordKind::Convergence, [r.iteration as f64, c as f64, *e, r.correction_ns as f64])?;
        }
        self.stats.flush()
    }

    /// Ends the plant's and the recorder's streams and waits (up to `timeout` each) until both
    /// have read everything.
    pub fn finish(&mut self, timeout: std::time::Duration) -> Result<(), IpcError> {
        self.streamer.end_of_stream()?;
        self.stats.finish()?;
        rigloop_runtime::process::wait_until_unsubscribed(self.streamer.drive(), timeout);
        rigloop_runtime::process::wait_until_unsubscribed(self.stats.publisher(), timeout);
        Ok(())
    }
}

impl Rig for IpcRig {
    fn play(&mut self, request: &PlayRequest, drive: &[f64], response: &mut [f64]) -> Result<(), RigError> {
        match self.streamer.play(&self.run, request, drive, response, &mut self.stats) {
            Ok(PlayOutcome::Measured) => Ok(()),
            // The plant knows the sample, but the protocol only flags the play.
            Ok(PlayOutcome::Diverged) => Err(RigError::Diverged { sample: None }),
            Err(e) => Err(RigError::Failure(Box::new(e))),
        }
    }
}
