//! `convergence.csv`: `iteration,channel,error_pct`, one row per played cycle and output
//! channel, channel by name. Written whole by `solo` and row by row by the recorder; read back
//! by `report` for the plots.

use crate::table::{data_lines, fields_exact, parse_f64, position_or_push};
use crate::{RunDir, RunDirError};
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// The header line.
pub const HEADER: &str = "iteration,channel,error_pct";

/// Errors per channel and iteration.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ConvergenceTable {
    /// Channel names, in column order.
    pub channels: Vec<String>,
    /// `(iteration, error per channel)` in iteration order; a missing value is NaN.
    pub history: Vec<(u32, Vec<f64>)>,
}

impl ConvergenceTable {
    /// The CSV text; floats in Rust's shortest round-trip form, so [`ConvergenceTable::parse`]
    /// reads back exactly what was written. NaN entries (a blown-up cycle) are written as `NaN`.
    pub fn to_csv(&self) -> String {
        let mut out = format!("{HEADER}\n");
        for (it, values) in &self.history {
            for (ch, v) in self.channels.iter().zip(values) {
                let _ = writeln!(out, "{it},{ch},{v}");
            }
        }
        out
    }

    /// Parses the CSV text (`file` names it in errors). Channels come in first-seen order,
    /// iterations in first-seen order; an iteration lacking a channel gets NaN there. Fields are
    /// not quoted; blank lines are ignored.
    pub fn parse(text: &str, file: &Path) -> Result<ConvergenceTable, RunDirError> {
        let err = |line, message: String| RunDirError::Table { path: file.to_path_buf(), line, message };
        let mut channels: Vec<String> = Vec::new();
        let mut history: Vec<(u32, Vec<f64>)> = Vec::new();
        for (line, fields) in data_lines(text, HEADER).map_err(|(l, m)| err(l, m))? {
            let [it, ch, e] = fields_exact::<3>(&fields).map_err(|m| err(line, m))?;
            let iteration: u32 =
                it.parse().map_err(|_| err(line, format!("iteration '{it}' is not a non-negative integer")))?;
            if ch.is_empty() {
                return Err(err(line, "empty channel name".into()));
            }
            let error_pct = parse_f64("error_pct", e).map_err(|m| err(line, m))?;
            let j = position_or_push(&mut channels, |c| c == ch, || ch.to_string());
            let row = position_or_push(&mut history, |(i, _)| *i == iteration, || (iteration, Vec::new()));
            let values = &mut history[row].1;
            if values.len() <= j {
                values.resize(j + 1, f64::NAN);
            } else if !values[j].is_nan() {
                return Err(err(line, format!("duplicate row for iteration {iteration}, channel '{ch}'")));
            }
            values[j] = error_pct;
        }
        for (_, values) in &mut history {
            values.resize(channels.len(), f64::NAN);
        }
        Ok(ConvergenceTable { channels, history })
    }
}

impl RunDir {
    /// Writes `convergence.csv` whole.
    pub fn write_convergence(&self, table: &ConvergenceTable) -> crate::Result<()> {
        crate::write_atomic(&self.convergence_csv(), table.to_csv().as_bytes())
    }

    /// Reads `convergence.csv`, `None` when there is none.
    pub fn read_convergence(&self) -> crate::Result<Option<ConvergenceTable>> {
        crate::table::read_opt(&self.convergence_csv(), ConvergenceTable::parse)
    }
}

/// Appends `convergence.csv` row by row as cycles finish (the recorder), each cycle flushed to
/// the file so that a run stopped at any moment keeps every finished cycle.
pub struct ConvergenceWriter {
    path: PathBuf,
    file: std::io::BufWriter<std::fs::File>,
    channels: Vec<String>,
}

impl ConvergenceWriter {
    /// Creates `convergence.csv` in `run_dir` with its header.
    pub fn create(run_dir: &RunDir, channels: Vec<String>) -> crate::Result<ConvergenceWriter> {
        let path = run_dir.convergence_csv();
        let io = |source| RunDirError::Io { op: "write", path: path.clone(), source };
        let mut file = std::io::BufWriter::new(std::fs::File::create(&path).map_err(io)?);
        writeln!(file, "{HEADER}").map_err(io)?;
        file.flush().map_err(io)?;
        Ok(ConvergenceWriter { path, file, channels })
    }

    /// Appends one row (channel by index into the names given at creation).
    pub fn push(&mut self, iteration: u32, channel: usize, error_pct: f64) -> crate::Result<()> {
        let name = self.channels.get(channel).map(String::as_str).unwrap_or("?");
        writeln!(self.file, "{iteration},{name},{error_pct}").map_err(|source| RunDirError::Io {
            op: "write",
            path: self.path.clone(),
            source,
        })
    }

    /// Flushes what was pushed to the file.
    pub fn flush(&mut self) -> crate::Result<()> {
        self.file.flush().map_err(|source| RunDirError::Io { op: "write", path: self.path.clone(), source })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_round_trip_exactly_and_name_bad_lines() {
        let t = ConvergenceTable {
            channels: vec!["z1".into(), "z2".into()],
            history: vec![(1, vec![12.5, 0.1 + 0.2]), (2, vec![f64::NAN, 1e-300])],
        };
        let back = ConvergenceTable::parse(&t.to_csv(), Path::new("c.csv")).unwrap();
        assert_eq!(back.channels, t.channels);
        assert_eq!(back.history[0], t.history[0]);
        assert!(back.history[1].1[0].is_nan());
        assert_eq!(back.history[1].1[1], 1e-300);
        let e = ConvergenceTable::parse("iteration,channel,error_pct\n1,z1,x\n", Path::new("c.csv")).unwrap_err();
        assert_eq!(e.to_string(), "c.csv: line 2: error_pct 'x' is not a number");
        let e = ConvergenceTable::parse("a,b\n", Path::new("c.csv")).unwrap_err();
        assert!(e.to_string().contains("line 1: expected header"));
        let e =
            ConvergenceTable::parse("iteration,channel,error_pct\n1,z1,1\n1,z1,2\n", Path::new("c.csv")).unwrap_err();
        assert!(e.to_string().contains("line 3: duplicate row"));
    }
}
