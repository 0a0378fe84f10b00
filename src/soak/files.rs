//! The soak directory and the two CSV files streamed into it while the soak runs: `soak.csv`
//! (one row per process sample) and `campaigns.csv` (one row per finished campaign). Rows are
//! flushed as they come, so the soak keeps nothing in memory and a killed soak leaves its rows.

use super::procfs::ProcSample;
use crate::error::CliError;
use std::fs::File;
use std::io::{BufWriter, Write as _};
use std::path::{Path, PathBuf};

/// The header of `soak.csv`.
pub const SAMPLES_HEADER: &str = "t_s,campaign,process,pid,rss_kib,hwm_kib,open_files";

/// The header of `campaigns.csv` (`docs/reliability.md#soak`).
pub const CAMPAIGNS_HEADER: &str =
    "campaign,scenario,run_id,start_s,end_s,exit_code,outcome,status,iterations,digest_ok,\
     faults_injected,faults_recovered,lost_blocks,deadline_misses,leaked_files,drive_p50_ns,drive_p99_ns,\
     drive_p999_ns,drive_max_ns,peak_rss_kib_supervisor,peak_rss_kib_plant,peak_rss_kib_estimator,\
     peak_rss_kib_recorder,max_open_files_supervisor,max_open_files_plant,max_open_files_estimator,\
     max_open_files_recorder,faults,error";

/// A CSV file being streamed, named in its errors.
pub struct CsvFile {
    path: PathBuf,
    w: BufWriter<File>,
}

impl CsvFile {
    /// Creates `path` and writes `header`.
    pub fn create(path: PathBuf, header: &str) -> Result<CsvFile, CliError> {
        let f =
            File::create(&path).map_err(|e| CliError::runtime(format!("{}: cannot create: {e}", path.display())))?;
        let mut file = CsvFile { path, w: BufWriter::new(f) };
        file.line(header)?;
        Ok(file)
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Writes one line (without its line break).
    pub fn line(&mut self, line: &str) -> Result<(), CliError> {
        writeln!(self.w, "{line}").map_err(|e| self.cannot_write(e))
    }

    /// Writes one row of fields, quoted where needed, and flushes it.
    pub fn row(&mut self, fields: &[String]) -> Result<(), CliError> {
        let line: Vec<String> = fields.iter().map(|f| csv_field(f)).collect();
        self.line(&line.join(","))?;
        self.flush()
    }

    /// Writes one `soak.csv` row: process `name` (of `campaign`, none for the soak itself) at `t` s.
    pub fn sample(&mut self, t: f64, campaign: Option<u64>, name: &str, s: &ProcSample) -> Result<(), CliError> {
        let c = campaign.map(|c| c.to_string()).unwrap_or_default();
        self.line(&format!("{t:.3},{c},{name},{},{},{},{}", s.pid, s.rss_kib, s.hwm_kib, s.open_files))
    }

    /// Flushes what was written.
    pub fn flush(&mut self) -> Result<(), CliError> {
        self.w.flush().map_err(|e| self.cannot_write(e))
    }

    fn cannot_write(&self, e: std::io::Error) -> CliError {
        CliError::runtime(format!("{}: cannot write: {e}", self.path.display()))
    }
}

/// A CSV field, quoted when it holds a comma, a quote or a line break.
pub fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\"").replace(['\n', '\r'], " "))
    } else {
        s.to_string()
    }
}

/// The soak directory: `out` or `runs/soak-<UTC timestamp>`, absolute, absent or empty (exit 2
/// otherwise), created.
pub fn soak_dir(out: Option<&Path>) -> Result<PathBuf, CliError> {
    let path = match out {
        Some(p) => p.to_path_buf(),
        None => PathBuf::from("runs").join(format!("soak-{}", utc_stamp(false))),
    };
    let abs = std::path::absolute(&path)
        .map_err(|e| CliError::input(format!("--out {}: cannot make the path absolute: {e}", path.display())))?;
    if abs.exists() {
        let empty = std::fs::read_dir(&abs)
            .map_err(|e| CliError::input(format!("--out {}: cannot read: {e}", abs.display())))?
            .next()
            .is_none();
        if !empty {
            return Err(CliError::input(format!(
                "--out {}: the directory is not empty (a soak writes into a fresh directory)",
                abs.display()
            )));
        }
    }
    std::fs::create_dir_all(&abs).map_err(|e| CliError::runtime(format!("{}: cannot create: {e}", abs.display())))?;
    Ok(abs)
}

/// `20250101T120000Z`, or with `iso` `2025-01-01T12:00:00Z`.
pub fn utc_stamp(iso: bool) -> String {
    let t = rigloop_formats::clock::UtcTime::now();
    if iso {
        format!("{:04}-{:02}-{:02}T{:02}:{:02}:{:02}Z", t.year, t.month, t.day, t.hour, t.minute, t.second)
    } else {
        format!("{:04}{:02}{:02}T{:02}{:02}{:02}Z", t.year, t.month, t.day, t.hour, t.minute, t.second)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_fields() {
        assert_eq!(csv_field("a"), "a");
        assert_eq!(csv_field("kill-plant@cycle=1,block=2"), "\"kill-plant@cycle=1,block=2\"");
        assert_eq!(csv_field("say \"x\"\n"), "\"say \"\"x\"\" \"");
    }
}
