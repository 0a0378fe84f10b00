//! Multi-channel, uniformly sampled time histories and the one error type of the file formats.
//!
//! A [`TimeHistory`] is what a target, drive or response file holds, independent of the format it
//! is stored in (RPC-III in [`crate::rpc3`], CSV in [`crate::csv`]). Keeping the data model
//! separate from the formats lets `rigloop convert` and the scenario loader share one type.

use std::fmt;

/// Errors from reading, writing or converting time-history files.
///
/// Every variant displays as one sentence that starts with the file name and, where it applies,
/// names the byte offset, header key, line or column, so that the CLI can print it unchanged
/// (one clear sentence naming the file, key or byte offset, `docs/cli.md`).
#[derive(Debug, thiserror::Error)]
pub enum FormatError {
    /// The operating system refused to read, write or rename the file.
    #[error("{file}: cannot {action}: {source}")]
    Io {
        /// The file concerned.
        file: String,
        /// What was being attempted, e.g. "read the file".
        action: &'static str,
        /// The underlying I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A header key has a value that is malformed or out of range.
    #[error("{file}: header key {key} at byte {offset} is {value}, {problem}")]
    HeaderValue {
        /// The file concerned.
        file: String,
        /// The header key.
        key: String,
        /// Byte offset of the key's 128-byte record.
        offset: u64,
        /// The offending value as written (quoted when it is text).
        value: String,
        /// Why it is rejected, e.g. "not a power of two".
        problem: String,
    },
    /// A header key that the format requires is absent.
    #[error("{file}: header key {key} is missing")]
    MissingKey {
        /// The file concerned.
        file: String,
        /// The missing key.
        key: String,
    },
    /// The header structure itself is broken (too short, wrong record order, ...).
    #[error("{file}: {message} (at byte {offset})")]
    Header {
        /// The file concerned.
        file: String,
        /// Byte offset where the problem was found.
        offset: u64,
        /// What is wrong.
        message: String,
    },
    /// The data section does not have the size that the header implies.
    #[error("{file}: the data section at byte {offset} is {actual} bytes, but the header implies {expected}")]
    DataSize {
        /// The file concerned.
        file: String,
        /// Byte offset where the data section starts.
        offset: u64,
        /// The size actually present.
        actual: u64,
        /// The size(s) the header allows, in words.
        expected: String,
    },
    /// A problem with one line (and possibly one cell) of a text file.
    #[error("{file}: line {line}{}: {message}", column_text(.column))]
    Line {
        /// The file concerned.
        file: String,
        /// 1-based line number.
        line: usize,
        /// 1-based column number, when one cell is at fault.
        column: Option<usize>,
        /// What is wrong.
        message: String,
    },
    /// Any other problem with a file or with the time history to be written.
    #[error("{file}: {message}")]
    Invalid {
        /// The file concerned.
        file: String,
        /// What is wrong.
        message: String,
    },
}

fn column_text(column: &Option<usize>) -> String {
    match column {
        Some(c) => format!(", column {c}"),
        None => String::new(),
    }
}

/// Reads a whole input file, the error naming it.
pub(crate) fn read_input(path: &std::path::Path) -> Result<Vec<u8>, FormatError> {
    std::fs::read(path).map_err(|source| FormatError::Io {
        file: path.display().to_string(),
        action: "read the file",
        source,
    })
}

impl FormatError {
    /// Shorthand for [`FormatError::Invalid`].
    pub fn invalid(file: &str, message: impl Into<String>) -> Self {
        FormatError::Invalid { file: file.to_string(), message: message.into() }
    }
}

/// Name and engineering unit of one channel.
///
/// Carried through every format so that a target file's channels can be matched to model outputs
/// by name (`docs/scenario.md`) and units survive a conversion.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct ChannelInfo {
    /// Channel name (RPC-III `DESC.CHAN_n`, CSV header cell).
    pub name: String,
    /// Engineering unit, possibly empty (RPC-III `UNITS.CHAN_n`, CSV `name [unit]`).
    pub unit: String,
}

impl ChannelInfo {
    /// A channel with the given name and unit.
    pub fn new(name: impl Into<String>, unit: impl Into<String>) -> Self {
        ChannelInfo { name: name.into(), unit: unit.into() }
    }
}

/// What a time history is, as RPC-III's `TIME_TYPE` records it.
///
/// Rig software uses it to tell drive files (sent to the actuators) from response files
/// (measured or target signals); `rigloop` writes `Drive` for `.drv` and `Response` for `.rsp`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TimeType {
    /// A drive signal for the rig's actuators (`DRIVE`).
    Drive,
    /// A measured or target response (`RESPONSE`); the default.
    #[default]
    Response,
    /// Several drive signals multiplexed (`MULT_DRIVE`).
    MultDrive,
    /// Several responses multiplexed (`MULT_RESP`).
    MultResp,
}

impl TimeType {
    /// The RPC-III `TIME_TYPE` spelling.
    pub fn as_rpc3(self) -> &'static str {
        match self {
            TimeType::Drive => "DRIVE",
            TimeType::Response => "RESPONSE",
            TimeType::MultDrive => "MULT_DRIVE",
            TimeType::MultResp => "MULT_RESP",
        }
    }

    /// Parses the RPC-III `TIME_TYPE` spelling (case-insensitive); `None` when unknown.
    pub fn from_rpc3(text: &str) -> Option<Self> {
        let t = text.trim();
        [TimeType::Drive, TimeType::Response, TimeType::MultDrive, TimeType::MultResp]
            .into_iter()
            .find(|tt| tt.as_rpc3().eq_ignore_ascii_case(t))
    }
}

impl fmt::Display for TimeType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_rpc3())
    }
}

/// A uniformly sampled, multi-channel time history.
///
/// `data[c][i]` is sample `i` of channel `c` (channel-major, so each channel is one contiguous
/// slice for FFTs and per-channel statistics). All channels have the same length; the writers
/// check this and return an error otherwise.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TimeHistory {
    /// Sample interval in seconds.
    pub dt: f64,
    /// One entry per channel, in the same order as `data`.
    pub channels: Vec<ChannelInfo>,
    /// One `Vec` per channel, all the same length.
    pub data: Vec<Vec<f64>>,
    /// Drive or response (RPC-III `TIME_TYPE`).
    pub time_type: TimeType,
}

impl TimeHistory {
    /// Samples per channel (0 when there are no channels).
    pub fn samples(&self) -> usize {
        self.data.first().map_or(0, Vec::len)
    }

    /// Number of channels.
    pub fn n_channels(&self) -> usize {
        self.channels.len()
    }

    /// All samples in time order with channels interleaved (`[t0c0, t0c1, .., t1c0, ..]`), the
    /// layout of the block protocol and of the drive digest (`docs/cli.md`).
    pub fn interleaved(&self) -> Vec<f64> {
        let n = self.samples();
        let mut out = Vec::with_capacity(n * self.data.len());
        for i in 0..n {
            for ch in &self.data {
                out.push(ch.get(i).copied().unwrap_or(0.0));
            }
        }
        out
    }

    /// Builds a time history from interleaved samples (the inverse of [`Self::interleaved`]).
    ///
    /// A trailing partial frame (fewer values than channels) is dropped; with no channels the
    /// result has no data.
    pub fn from_interleaved(dt: f64, channels: Vec<ChannelInfo>, values: &[f64], time_type: TimeType) -> Self {
        let nc = channels.len();
        let data: Vec<Vec<f64>> = (0..nc).map(|c| values.chunks_exact(nc).map(|f| f[c]).collect()).collect();
        TimeHistory { dt, channels, data, time_type }
    }

    /// Checks the invariants the writers rely on: a positive finite `dt`, at least one channel,
    /// one data vector per channel, equal lengths and finite samples. `file` names the file being
    /// written, for the error message.
    pub fn validate(&self, file: &str) -> Result<(), FormatError> {
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(FormatError::invalid(
                file,
                format!("the sample interval is {}, not a positive finite number", self.dt),
            ));
        }
        if self.channels.is_empty() {
            return Err(FormatError::invalid(file, "the time history has no channels"));
        }
        if self.data.len() != self.channels.len() {
            return Err(FormatError::invalid(
                file,
                format!(
                    "the time history has {} channel names but {} data channels",
                    self.channels.len(),
                    self.data.len()
                ),
            ));
        }
        let n = self.samples();
        for (c, ch) in self.data.iter().enumerate() {
            if ch.len() != n {
                return Err(FormatError::invalid(
                    file,
                    format!("channel {} has {} samples but channel 1 has {n}", c + 1, ch.len()),
                ));
            }
            if let Some(i) = ch.iter().position(|v| !v.is_finite()) {
                return Err(FormatError::invalid(
                    file,
                    format!("channel {} sample {} is {}, not finite", c + 1, i, ch[i]),
                ));
            }
        }
        Ok(())
    }
}

/// Writes `bytes` to `path` atomically: a temporary file in the same directory is written,
/// flushed and renamed over `path`, so a failure never leaves a half-written file behind.
pub(crate) fn write_atomic(path: &std::path::Path, bytes: &[u8]) -> Result<(), FormatError> {
    use std::io::Write;
    let file = path.display().to_string();
    let io = |action: &'static str| {
        let file = file.clone();
        move |source| FormatError::Io { file, action, source }
    };
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    let base = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".to_string());
    let nanos =
        std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.subsec_nanos()).unwrap_or(0);
    let tmp = dir.join(format!(".{base}.{}.{nanos}.tmp", std::process::id()));
    let result = (|| {
        let mut f = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)
            .map_err(io("create a temporary file"))?;
        f.write_all(bytes).map_err(io("write the file"))?;
        f.sync_all().map_err(io("flush the file"))?;
        drop(f);
        std::fs::rename(&tmp, path).map_err(io("rename the temporary file"))
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}
