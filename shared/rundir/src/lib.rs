//! rigloop's run directory (`docs/run-directory.md`): one typed home for every file a run
//! leaves and every file the supervisor hands to the pipeline processes. [`RunDir`] names the
//! paths; `summary`, `convergence`, `frf`, `frf_table`, `timing` and `handover` are the typed
//! contents with their writers and readers; `results` writes a finished campaign. Every type is
//! plain data: the estimator's types become these at the estimator's edge
//! (`rigloop_estimator::record`), so the rig side links none of its numerics. Used by
//! `rigloop solo`, the supervisor, the three processes, `rigloop report` and the plots alike.

pub mod acceptance;
pub mod convergence;
pub mod frf;
pub mod frf_bin;
pub mod frf_table;
pub mod handover;
pub mod remote;
pub mod results;
pub mod rt;
pub mod summary;
mod table;
pub mod timing;

pub use acceptance::{
    AcceptanceRow, AcceptanceSummary, AcceptanceTable, ChannelAcceptanceSummary, CriterionOutcome, HeldLastSummary,
};
pub use convergence::{ConvergenceTable, ConvergenceWriter};
pub use frf::IdentifiedFrf;
pub use frf_table::{FrfSeries, FrfTable};
pub use handover::{ChannelLabel, Channels, Handover, START_DRIVE, START_FRF};
pub use remote::{RemoteReport, RemoteSummary};
pub use results::{CampaignResults, Convergence, DRIVE_STATUS_KEY};
pub use rt::{ProcessScheduling, RtGrant, RtSummary, SchedulingSummary};
pub use summary::{
    drive_digest, AbortSummary, DriveChannelSummary, FaultRecord, HistoryEntry, Summary, TargetChannels,
};
pub use timing::{TimingReport, TimingStats};

use std::path::{Path, PathBuf};

/// A run-directory file could not be written or read: one sentence naming the path.
#[derive(Debug, thiserror::Error)]
pub enum RunDirError {
    /// The file system refused.
    #[error("{}: cannot {op}: {source}", path.display())]
    Io {
        /// What was attempted ("write", "read", "create").
        op: &'static str,
        /// The file or directory.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// A table's text is malformed.
    #[error("{}: line {line}: {message}", path.display())]
    Table {
        /// The file.
        path: PathBuf,
        /// 1-based line (the header is line 1).
        line: usize,
        /// What is wrong with it.
        message: String,
    },
    /// A JSON file is not the expected object.
    #[error("{}: not the expected JSON: {message}", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// The parser's words.
        message: String,
    },
    /// The scenario file is invalid.
    #[error(transparent)]
    Scenario(#[from] rigloop_scenario::ScenarioError),
    /// A time-history file is invalid.
    #[error(transparent)]
    Format(#[from] rigloop_formats::FormatError),
    /// Hand-over files disagree with each other.
    #[error("{}: {message}", path.display())]
    Handover {
        /// The file at fault.
        path: PathBuf,
        /// What is inconsistent.
        message: String,
    },
}

/// Shorthand for this crate's results.
pub type Result<T> = std::result::Result<T, RunDirError>;

/// The paths of one run directory.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunDir {
    root: PathBuf,
}

impl RunDir {
    /// The run directory at `root`.
    pub fn new(root: impl Into<PathBuf>) -> RunDir {
        RunDir { root: root.into() }
    }

    /// The directory itself.
    pub fn path(&self) -> &Path {
        &self.root
    }

    /// Creates the directory, `plots/` and `pipeline/`.
    pub fn create(&self) -> Result<()> {
        for d in [self.root.clone(), self.plots_dir(), self.pipeline_dir()] {
            std::fs::create_dir_all(&d).map_err(|source| RunDirError::Io { op: "create", path: d, source })?;
        }
        Ok(())
    }

    /// `summary.json`: the summary object, written last of the results.
    pub fn summary_json(&self) -> PathBuf {
        self.root.join("summary.json")
    }
    /// `scenario.toml`: the resolved scenario.
    pub fn scenario_toml(&self) -> PathBuf {
        self.root.join("scenario.toml")
    }
    /// `convergence.csv`.
    pub fn convergence_csv(&self) -> PathBuf {
        self.root.join("convergence.csv")
    }
    /// `frf.csv`.
    pub fn frf_csv(&self) -> PathBuf {
        self.root.join("frf.csv")
    }
    /// `target.rsp`: the target as the campaign saw it.
    pub fn target_rsp(&self) -> PathBuf {
        self.root.join("target.rsp")
    }
    /// `response.rsp`: the final drive's response.
    pub fn response_rsp(&self) -> PathBuf {
        self.root.join("response.rsp")
    }
    /// `drive.drv`: the final drive.
    pub fn drive_drv(&self) -> PathBuf {
        self.root.join("drive.drv")
    }
    /// `force.drv`: the true road force (simulated targets).
    pub fn force_drv(&self) -> PathBuf {
        self.root.join("force.drv")
    }
    /// `clean_target.rsp`: the noise-free target (simulated targets).
    pub fn clean_target_rsp(&self) -> PathBuf {
        self.root.join("clean_target.rsp")
    }
    /// `histograms/`: the recorder's HdrHistogram files.
    pub fn histograms_dir(&self) -> PathBuf {
        self.root.join("histograms")
    }
    /// `plots/`.
    pub fn plots_dir(&self) -> PathBuf {
        self.root.join("plots")
    }
    /// `pipeline/`: files between the supervisor and the processes, removed after a run.
    pub fn pipeline_dir(&self) -> PathBuf {
        self.root.join("pipeline")
    }
    /// `pipeline/estimator.json`: the estimator process's summary (without timing).
    pub fn estimator_summary(&self) -> PathBuf {
        self.pipeline_dir().join("estimator.json")
    }
    /// `pipeline/timing.json`: the recorder's timing report.
    pub fn timing_json(&self) -> PathBuf {
        self.pipeline_dir().join("timing.json")
    }
    /// `pipeline/<role>.error`: what a failed process leaves ([`ProcessError`]).
    pub fn process_error(&self, role: &str) -> PathBuf {
        self.pipeline_dir().join(format!("{role}.error"))
    }

    /// Writes the resolved scenario.
    pub fn write_scenario(&self, scenario: &rigloop_scenario::Scenario) -> Result<()> {
        write_atomic(&self.scenario_toml(), scenario.to_toml()?.as_bytes())
    }

    /// Reads the resolved scenario.
    pub fn read_scenario(&self) -> Result<rigloop_scenario::Scenario> {
        Ok(rigloop_scenario::Scenario::from_file(&self.scenario_toml(), &[])?)
    }

    /// Writes `summary.json`.
    pub fn write_summary(&self, summary: &Summary) -> Result<()> {
        write_atomic(&self.summary_json(), (summary.to_json() + "\n").as_bytes())
    }

    /// Reads `summary.json`, `None` when there is none.
    pub fn read_summary(&self) -> Result<Option<Summary>> {
        read_json_opt(&self.summary_json())
    }

    /// Leaves a failed process's error for the supervisor (best effort: the process is
    /// failing already).
    pub fn write_process_error(&self, role: &str, error: &ProcessError) {
        if let Ok(text) = serde_json::to_string(error) {
            let _ = std::fs::write(self.process_error(role), text + "\n");
        }
    }

    /// The error a failed process left, if any (none for a missing, unreadable or empty file,
    /// or one without a sentence).
    pub fn read_process_error(&self, role: &str) -> Option<ProcessError> {
        let text = std::fs::read_to_string(self.process_error(role)).ok()?;
        let error: ProcessError = serde_json::from_str(&text).ok()?;
        (!error.message.trim().is_empty()).then_some(error)
    }
}

/// What a failed pipeline process leaves for its supervisor in `pipeline/<role>.error`: its
/// one-sentence error, and, typed, what the supervisor reports beside it in `--json`.
#[derive(Debug, Clone, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub struct ProcessError {
    /// The failure's sentence.
    pub message: String,
    /// Blocks lost when a sequence gap ended the process (`got - expected`); `None` otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lost_blocks: Option<u64>,
}

/// Writes `bytes` to `path` atomically: a temporary file beside it, flushed to disk, then
/// renamed, so a reader never sees a half-written file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    use std::io::Write as _;
    let io = |source| RunDirError::Io { op: "write", path: path.to_path_buf(), source };
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    let mut f = std::fs::File::create(&tmp).map_err(io)?;
    f.write_all(bytes).map_err(io)?;
    f.sync_all().map_err(io)?;
    std::fs::rename(&tmp, path).map_err(io)
}

/// Like [`write_atomic`], for content streamed by `fill` (through a buffer) instead of held in
/// memory: a large checkpoint is written without a second copy of it.
pub fn write_atomic_with(path: &Path, fill: impl FnOnce(&mut dyn std::io::Write) -> std::io::Result<()>) -> Result<()> {
    use std::io::Write as _;
    let io = |source| RunDirError::Io { op: "write", path: path.to_path_buf(), source };
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    let mut f = std::io::BufWriter::with_capacity(1 << 20, std::fs::File::create(&tmp).map_err(io)?);
    fill(&mut f).map_err(io)?;
    f.flush().map_err(io)?;
    let f = f.into_inner().map_err(|e| io(e.into_error()))?;
    f.sync_all().map_err(io)?;
    std::fs::rename(&tmp, path).map_err(io)
}

/// Reads a text file, naming it on failure.
pub fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|source| RunDirError::Io { op: "read", path: path.to_path_buf(), source })
}

/// Reads a JSON file into `T`.
pub fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    parse_json(&read_text(path)?, path)
}

fn parse_json<T: serde::de::DeserializeOwned>(text: &str, path: &Path) -> Result<T> {
    serde_json::from_str(text).map_err(|e| RunDirError::Json { path: path.to_path_buf(), message: e.to_string() })
}

fn read_json_opt<T: serde::de::DeserializeOwned>(path: &Path) -> Result<Option<T>> {
    table::read_opt(path, parse_json)
}

/// Writes `value` as pretty JSON.
pub fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<()> {
    let text = serde_json::to_string_pretty(value)
        .map_err(|e| RunDirError::Json { path: path.to_path_buf(), message: e.to_string() })?;
    write_atomic(path, (text + "\n").as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_process_error_comes_back_as_it_was_left() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = RunDir::new(tmp.path());
        std::fs::create_dir_all(dir.pipeline_dir()).unwrap();
        assert_eq!(dir.read_process_error("plant"), None, "nothing left yet");
        let gap =
            ProcessError { message: "sequence gap on service s: expected block 3, got 5".into(), lost_blocks: Some(2) };
        dir.write_process_error("estimator", &gap);
        assert_eq!(dir.read_process_error("estimator"), Some(gap));
        let plain = ProcessError { message: "the plant diverged".into(), lost_blocks: None };
        dir.write_process_error("plant", &plain);
        assert_eq!(dir.read_process_error("plant"), Some(plain));
        let text = std::fs::read_to_string(dir.process_error("plant")).unwrap();
        assert!(!text.contains("lost_blocks"), "no field without a gap: {text}");
        std::fs::write(dir.process_error("recorder"), "{\"message\": \"  \"}").unwrap();
        assert_eq!(dir.read_process_error("recorder"), None, "an empty sentence is no error");
    }
}
