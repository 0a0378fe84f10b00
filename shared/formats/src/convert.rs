//! `rigloop convert IN OUT`: between RPC-III (`.rsp`, `.drv`, `.tim`) and CSV (`.csv`), chosen by
//! file extension (`docs/cli.md`).

use std::path::Path;

use crate::csv::{read_csv, write_csv};
use crate::rpc3::{read_rpc3, write_rpc3, Rpc3WriteOptions};
use crate::timehistory::{FormatError, TimeType};

/// What a conversion moved, for the CLI to report.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConvertSummary {
    /// Number of channels.
    pub channels: usize,
    /// Samples per channel.
    pub samples: usize,
    /// Sample interval in seconds.
    pub dt: f64,
}

/// A file format known by its extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    /// RPC-III, with the `TIME_TYPE` that the extension implies when writing (`.tim`: keep).
    Rpc3(Option<TimeType>),
    Csv,
}

fn kind_of(path: &Path) -> Result<Kind, FormatError> {
    let ext = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
    match ext.as_str() {
        "rsp" => Ok(Kind::Rpc3(Some(TimeType::Response))),
        "drv" => Ok(Kind::Rpc3(Some(TimeType::Drive))),
        "tim" => Ok(Kind::Rpc3(None)),
        "csv" => Ok(Kind::Csv),
        _ => Err(FormatError::invalid(
            &path.display().to_string(),
            if ext.is_empty() {
                "the file has no extension; expected .rsp, .drv, .tim or .csv".to_string()
            } else {
                format!("the extension .{ext} is not one of .rsp, .drv, .tim or .csv")
            },
        )),
    }
}

/// Converts `input` to `output`, formats chosen by extension. `dt` is the sample interval for a
/// CSV input without a time column. Writing `.drv` sets `TIME_TYPE = DRIVE`, `.rsp` `RESPONSE`;
/// `.tim` keeps the input's. The output is written atomically.
pub fn convert(input: &Path, output: &Path, dt: Option<f64>) -> Result<ConvertSummary, FormatError> {
    let in_kind = kind_of(input)?;
    let out_kind = kind_of(output)?;
    let mut th = match in_kind {
        Kind::Rpc3(_) => read_rpc3(input)?,
        Kind::Csv => read_csv(input, dt)?,
    };
    match out_kind {
        Kind::Rpc3(tt) => {
            if let Some(tt) = tt {
                th.time_type = tt;
            }
            write_rpc3(output, &th, &Rpc3WriteOptions::default())?;
        }
        Kind::Csv => write_csv(output, &th)?,
    }
    Ok(ConvertSummary { channels: th.n_channels(), samples: th.samples(), dt: th.dt })
}

/// Reads a time history from an RPC-III or CSV file, chosen by extension (`dt` for a CSV without
/// a time column).
pub fn read_time_history(path: &Path, dt: Option<f64>) -> Result<crate::TimeHistory, FormatError> {
    match kind_of(path)? {
        Kind::Rpc3(_) => read_rpc3(path),
        Kind::Csv => read_csv(path, dt),
    }
}

/// Writes a time history to `path` in the format its extension names, keeping what it holds:
/// RPC-III with 32-bit float samples (`.drv` a drive, `.rsp` a response, `.tim` as it is), CSV
/// with every digit. Written atomically.
pub fn write_time_history(path: &Path, th: &crate::TimeHistory) -> Result<(), FormatError> {
    match kind_of(path)? {
        Kind::Rpc3(tt) => {
            let mut th = th.clone();
            if let Some(tt) = tt {
                th.time_type = tt;
            }
            let opts =
                Rpc3WriteOptions { data_type: crate::rpc3::DataType::FloatingPoint, ..Rpc3WriteOptions::default() };
            write_rpc3(path, &th, &opts)
        }
        Kind::Csv => write_csv(path, th),
    }
}
