//! `frf.csv`: `frequency_hz,output,input,magnitude,phase_deg,coherence` on every identified
//! line, output and input by name.

use crate::frf::IdentifiedFrf;
use crate::table::{data_lines, fields_exact, parse_f64, position_or_push};
use crate::{RunDir, RunDirError};
use std::fmt::Write as _;
use std::path::Path;

/// The header line.
pub const HEADER: &str = "frequency_hz,output,input,magnitude,phase_deg,coherence";

/// One FRF (one output/input pair).
#[derive(Debug, Clone, PartialEq)]
pub struct FrfSeries {
    /// The response channel (the FRF's output).
    pub output: String,
    /// The drive channel (the FRF's input).
    pub input: String,
    /// Frequencies in Hz.
    pub freq_hz: Vec<f64>,
    /// |H| (output unit per input unit).
    pub magnitude: Vec<f64>,
    /// Phase of H in degrees.
    pub phase_deg: Vec<f64>,
    /// Coherence (0..1).
    pub coherence: Vec<f64>,
}

/// Every pair's FRF.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FrfTable {
    /// One series per (output, input) pair, outputs outer.
    pub series: Vec<FrfSeries>,
}

impl FrfSeries {
    /// The pair `output`/`input` with no lines yet.
    pub fn empty(output: &str, input: &str) -> FrfSeries {
        FrfSeries {
            output: output.to_string(),
            input: input.to_string(),
            freq_hz: Vec::new(),
            magnitude: Vec::new(),
            phase_deg: Vec::new(),
            coherence: Vec::new(),
        }
    }

    /// Appends one line.
    pub fn push(&mut self, freq_hz: f64, magnitude: f64, phase_deg: f64, coherence: f64) {
        self.freq_hz.push(freq_hz);
        self.magnitude.push(magnitude);
        self.phase_deg.push(phase_deg);
        self.coherence.push(coherence);
    }
}

impl FrfTable {
    /// The identified lines of `frf`, one series per (output, input) pair, outputs outer.
    pub fn from_identified(frf: &IdentifiedFrf) -> FrfTable {
        let n_in = frf.n_in();
        let mut series = Vec::new();
        for (i, o) in frf.outputs.iter().enumerate() {
            for (j, inp) in frf.inputs.iter().enumerate() {
                let mut s = FrfSeries::empty(o, inp);
                for k in frf.lines() {
                    let v = frf.at(k)[i * n_in + j];
                    s.push(frf.frequency(k), v.norm(), v.arg().to_degrees(), frf.coherence_at(k)[i * n_in + j]);
                }
                series.push(s);
            }
        }
        FrfTable { series }
    }

    /// The CSV text: line by line, every pair on each line (floats in shortest round-trip form).
    pub fn to_csv(&self) -> String {
        let mut out = format!("{HEADER}\n");
        let rows = self.series.iter().map(|s| s.freq_hz.len()).max().unwrap_or(0);
        for r in 0..rows {
            for s in self.series.iter().filter(|s| r < s.freq_hz.len()) {
                let _ = writeln!(
                    out,
                    "{},{},{},{},{},{}",
                    s.freq_hz[r], s.output, s.input, s.magnitude[r], s.phase_deg[r], s.coherence[r]
                );
            }
        }
        out
    }

    /// Parses the CSV text into one series per pair, in first-seen order, rows in file order.
    pub fn parse(text: &str, file: &Path) -> Result<FrfTable, RunDirError> {
        let err = |line, message: String| RunDirError::Table { path: file.to_path_buf(), line, message };
        let mut out: Vec<FrfSeries> = Vec::new();
        for (line, fields) in data_lines(text, HEADER).map_err(|(l, m)| err(l, m))? {
            let [f, output, input, mag, phase, coh] = fields_exact::<6>(&fields).map_err(|m| err(line, m))?;
            if output.is_empty() || input.is_empty() {
                return Err(err(line, "empty output or input name".into()));
            }
            let num = |what, s| parse_f64(what, s).map_err(|m| err(line, m));
            let (f, mag, phase, coh) =
                (num("frequency_hz", f)?, num("magnitude", mag)?, num("phase_deg", phase)?, num("coherence", coh)?);
            let idx = position_or_push(
                &mut out,
                |s| s.output == output && s.input == input,
                || FrfSeries::empty(output, input),
            );
            out[idx].push(f, mag, phase, coh);
        }
        Ok(FrfTable { series: out })
    }
}

impl RunDir {
    /// Writes `frf.csv`.
    pub fn write_frf(&self, table: &FrfTable) -> crate::Result<()> {
        crate::write_atomic(&self.frf_csv(), table.to_csv().as_bytes())
    }

    /// Reads `frf.csv`, `None` when there is none.
    pub fn read_frf(&self) -> crate::Result<Option<FrfTable>> {
        crate::table::read_opt(&self.frf_csv(), FrfTable::parse)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frf_table_round_trips() {
        let s = |o: &str, i: &str, k: f64| FrfSeries {
            output: o.into(),
            input: i.into(),
            freq_hz: vec![0.0, 0.1],
            magnitude: vec![1e-6 * k, 2e-6],
            phase_deg: vec![0.0, -179.5],
            coherence: vec![1.0, 0.25],
        };
        let t = FrfTable { series: vec![s("z", "f", 1.0), s("zu", "f", 3.0)] };
        assert_eq!(FrfTable::parse(&t.to_csv(), Path::new("f.csv")).unwrap(), t);
    }
}
