//! `rigloop-recorder`, the recorder process of `rigloop run` (started by the supervisor): subscribes to the plant's and the estimator's stats services,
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

//!
//! No library: the recorder has no user but its binary, so its parts are modules of it
//! ([`record`] the IPC loop, [`writer`] the writer thread and its files, [`histograms`] the
//! histograms and their text).

mod histograms;
mod record;
mod writer;

use rigloop_rundir::{ProcessError, RunDir, RunDirError};
use rigloop_runtime::IpcError;

/// Why the recorder failed.
#[derive(Debug, thiserror::Error)]
pub(crate) enum RecorderError {
    /// The run directory could not be read or written (exit 3; the supervisor checked it).
    #[error(transparent)]
    RunDir(#[from] RunDirError),
    /// The transport failed, a peer died or a sequence gap was seen (exit 3); the transport's
    /// error is the source, so a sequence gap's lost blocks reach the supervisor.
    #[error("{0}")]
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
    fn exit_code(&self) -> u8 {
        3
    }
}

fn main() -> std::process::ExitCode {
    // Ctrl-C reaches the whole process group: keep serving until the estimator ends the stream.
    rigloop_runtime::stop::ignore();
    rigloop_runtime::process::process_main(
        "recorder",
        record::run_recorder,
        RecorderError::exit_code,
        |args, message, lost_blocks| {
            let error = ProcessError { message: message.to_string(), lost_blocks };
            RunDir::new(&args.run_dir).write_process_error("recorder", &error)
        },
    )
}
