//! `frf.bin`: the identified FRF at full resolution in a compact binary file
//! (`docs/run-directory.md`), beside a decimated `frf.csv` for people.
//!
//! Layout, all little-endian:
//!
//! | offset | size | field |
//! | --- | --- | --- |
//! | 0 | 8 | magic `RLFRF002` |
//! | 8 | 4 + 4 | `n_out`, `n_in` (u32) |
//! | 16 | 8 | `n`, samples per cycle (u64; lines are `0..=n/2`, line `k` at `k / (n dt)` Hz) |
//! | 24 | 8 | `dt`, s (f64) |
//! | 32 | 8 | `lines`: number of identified (active) lines stored (u64) |
//! | 40 | | `n_out` output names then `n_in` input names, each a u32 byte length and UTF-8 |
//! | | 4 * lines | the line indices (u32, increasing) |
//! | | (4 n_out + 8 n_out n_in) * lines | per line: the coherence of each output (f32), then per (output, input) row-major `Re H`, `Im H` (f32) |
//!
//! 32-bit floats halve the size against f64 and keep seven significant digits, more than an
//! identified FRF carries. Only active lines are stored. The coherence is the multiple coherence
//! of each output, so it is stored once per output, not once per pair. Files of the first
//! version (`RLFRF001`: `Re H`, `Im H`, coherence per pair) are still read.

use crate::frf::IdentifiedFrf;
use crate::frf_table::{FrfSeries, FrfTable};
use crate::{RunDir, RunDirError};
use std::path::{Path, PathBuf};

/// The file's first eight bytes.
pub const MAGIC: &[u8; 8] = b"RLFRF002";

/// The first version's magic (coherence repeated per pair), still read.
pub const MAGIC_V1: &[u8; 8] = b"RLFRF001";

/// Most rows per (output, input) pair in the decimated `frf.csv`.
pub const CSV_MAX_LINES: usize = 2048;

/// Encodes `frf` (its identified lines and channel names).
pub fn encode_frf_bin(frf: &IdentifiedFrf) -> Vec<u8> {
    let (n_out, n_in) = (frf.n_out(), frf.n_in());
    let m = n_out * n_in;
    let names: usize = frf.outputs.iter().chain(frf.inputs).map(|s| 4 + s.len()).sum();
    let mut out = Vec::with_capacity(40 + names + frf.identified_lines() * (4 + 4 * n_out + 8 * m));
    write_head(&mut out, MAGIC, frf);
    for k in frf.lines() {
        let (h, c) = (frf.at(k), frf.coherence_at(k));
        // the coherence of a row is the same for every input: its first entry
        for o in 0..n_out {
            out.extend_from_slice(&(c[o * n_in] as f32).to_le_bytes());
        }
        for z in h {
            out.extend_from_slice(&(z.re as f32).to_le_bytes());
            out.extend_from_slice(&(z.im as f32).to_le_bytes());
        }
    }
    out
}

/// Everything before the per-line values: magic, sizes, channel names and line indices.
fn write_head(out: &mut Vec<u8>, magic: &[u8; 8], frf: &IdentifiedFrf) {
    out.extend_from_slice(magic);
    out.extend_from_slice(&(frf.n_out() as u32).to_le_bytes());
    out.extend_from_slice(&(frf.n_in() as u32).to_le_bytes());
    out.extend_from_slice(&(frf.n as u64).to_le_bytes());
    out.extend_from_slice(&frf.dt.to_le_bytes());
    out.extend_from_slice(&(frf.identified_lines() as u64).to_le_bytes());
    for s in frf.outputs.iter().chain(frf.inputs) {
        out.extend_from_slice(&(s.len() as u32).to_le_bytes());
        out.extend_from_slice(s.as_bytes());
    }
    for k in frf.lines() {
        out.extend_from_slice(&(k as u32).to_le_bytes());
    }
}

struct Cursor<'a> {
    bytes: &'a [u8],
    pos: usize,
    path: &'a Path,
}

impl<'a> Cursor<'a> {
    fn err(&self, message: String) -> RunDirError {
        RunDirError::Handover { path: self.path.to_path_buf(), message: format!("at byte {}: {message}", self.pos) }
    }
    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], RunDirError> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.bytes.len());
        match end {
            Some(e) => {
                let s = &self.bytes[self.pos..e];
                self.pos = e;
                Ok(s)
            }
            None => Err(self.err(format!("the file ends inside {what} ({} bytes)", self.bytes.len()))),
        }
    }
    fn u32(&mut self, what: &str) -> Result<u32, RunDirError> {
        Ok(u32::from_le_bytes(self.take(4, what)?.try_into().unwrap_or_default()))
    }
    fn u64(&mut self, what: &str) -> Result<u64, RunDirError> {
        Ok(u64::from_le_bytes(self.take(8, what)?.try_into().unwrap_or_default()))
    }
    fn f32(&mut self, what: &str) -> Result<f32, RunDirError> {
        Ok(f32::from_le_bytes(self.take(4, what)?.try_into().unwrap_or_default()))
    }
}

/// Decodes `frf.bin` into one full-resolution series per (output, input) pair, outputs outer;
/// errors name the file and the byte offset.
pub fn parse_frf_bin(bytes: &[u8], path: &Path) -> Result<FrfTable, RunDirError> {
    let mut c = Cursor { bytes, pos: 0, path };
    let v1 = match c.take(8, "the magic")? {
        m if m == MAGIC => false,
        m if m == MAGIC_V1 => true,
        _ => {
            c.pos = 0;
            return Err(c.err("not an rigloop FRF file (magic RLFRF002 or RLFRF001 missing)".into()));
        }
    };
    let n_out = c.u32("n_out")? as usize;
    let n_in = c.u32("n_in")? as usize;
    let n = c.u64("n")?;
    let dt = f64::from_le_bytes(c.take(8, "dt")?.try_into().unwrap_or_default());
    if !(dt.is_finite() && dt > 0.0) || n == 0 {
        return Err(c.err(format!("n = {n}, dt = {dt} do not describe a cycle")));
    }
    let lines = c.u64("lines")?;
    let m = n_out.checked_mul(n_in).filter(|&m| m > 0).ok_or_else(|| c.err("no channels".into()))?;
    // Bound every count by the file size before allocating.
    let per_line = if v1 { 4 + 12 * m as u64 } else { 4 + 4 * n_out as u64 + 8 * m as u64 };
    let need = lines.checked_mul(per_line).filter(|&b| b <= bytes.len() as u64);
    if need.is_none() || n_out + n_in > bytes.len() {
        return Err(c.err(format!("{lines} lines of {n_out} x {n_in} do not fit in {} bytes", bytes.len())));
    }
    let mut names = Vec::with_capacity(n_out + n_in);
    for _ in 0..n_out + n_in {
        let len = c.u32("a channel name")? as usize;
        let raw = c.take(len, "a channel name")?;
        names.push(String::from_utf8(raw.to_vec()).map_err(|_| c.err("a channel name is not UTF-8".into()))?);
    }
    let lines = lines as usize;
    let mut idx = Vec::with_capacity(lines);
    for _ in 0..lines {
        let k = u64::from(c.u32("the line indices")?);
        if k > n / 2 || idx.last().is_some_and(|&p| k <= p) {
            return Err(c.err(format!("line index {k} is not increasing within 0..={}", n / 2)));
        }
        idx.push(k);
    }
    let mut series: Vec<FrfSeries> = Vec::with_capacity(m);
    for o in &names[..n_out] {
        for i in &names[n_out..] {
            series.push(FrfSeries::empty(o, i));
        }
    }
    let mut row_coherence = vec![0.0; n_out];
    for &k in &idx {
        let freq_hz = k as f64 / (n as f64 * dt);
        if !v1 {
            for r in row_coherence.iter_mut() {
                *r = c.f32("coherence")? as f64;
            }
        }
        for (p, s) in series.iter_mut().enumerate() {
            let (re, im) = (c.f32("H")? as f64, c.f32("H")? as f64);
            let coh = if v1 { c.f32("coherence")? as f64 } else { row_coherence[p / n_in] };
            s.push(freq_hz, re.hypot(im), im.atan2(re).to_degrees(), coh);
        }
    }
    if c.pos != bytes.len() {
        return Err(c.err(format!("{} bytes after the last line", bytes.len() - c.pos)));
    }
    Ok(FrfTable { series })
}

/// The table of `frf.csv`: at most [`CSV_MAX_LINES`] of the identified lines per pair, evenly
/// spaced (every `ceil(lines / CSV_MAX_LINES)`-th, starting with the first).
pub fn decimated_table(frf: &IdentifiedFrf) -> FrfTable {
    let mut t = FrfTable::from_identified(frf);
    for s in &mut t.series {
        let stride = s.freq_hz.len().div_ceil(CSV_MAX_LINES).max(1);
        let pick = |v: &mut Vec<f64>| *v = v.iter().step_by(stride).copied().collect();
        pick(&mut s.freq_hz);
        pick(&mut s.magnitude);
        pick(&mut s.phase_deg);
        pick(&mut s.coherence);
    }
    t
}

impl RunDir {
    /// `frf.bin`.
    pub fn frf_bin(&self) -> PathBuf {
        self.path().join("frf.bin")
    }

    /// Writes `frf.bin` (full resolution).
    pub fn write_frf_bin(&self, frf: &IdentifiedFrf) -> crate::Result<()> {
        crate::write_atomic(&self.frf_bin(), &encode_frf_bin(frf))
    }

    /// The FRF at the best resolution the directory holds: `frf.bin` when present, else
    /// `frf.csv`; `None` when neither is there.
    pub fn read_frf_full(&self) -> crate::Result<Option<FrfTable>> {
        let path = self.frf_bin();
        if !path.exists() {
            return self.read_frf();
        }
        let bytes =
            std::fs::read(&path).map_err(|source| RunDirError::Io { op: "read", path: path.clone(), source })?;
        parse_frf_bin(&bytes, &path).map(Some)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_complex::Complex64;

    /// What a test FRF view borrows: every line `0..=n/2`, the ones not kept inactive and NaN
    /// (so a writer that touched them would show it).
    struct Owned {
        outputs: Vec<String>,
        inputs: Vec<String>,
        n: usize,
        dt: f64,
        active: Vec<bool>,
        h: Vec<Complex64>,
        coherence: Vec<f64>,
    }

    impl Owned {
        fn view(&self) -> IdentifiedFrf<'_> {
            IdentifiedFrf {
                outputs: &self.outputs,
                inputs: &self.inputs,
                n: self.n,
                dt: self.dt,
                active: &self.active,
                h: &self.h,
                coherence: &self.coherence,
            }
        }
    }

    /// An FRF of `outputs` x `inputs` identified on the lines `keep` accepts, `H` and coherence
    /// by `(line, output, input)`.
    fn identified(
        (outputs, inputs): (&[&str], &[&str]),
        (n, dt): (usize, f64),
        keep: impl Fn(usize) -> bool,
        value: impl Fn(usize, usize, usize) -> (Complex64, f64),
    ) -> Owned {
        let active: Vec<bool> = (0..=n / 2).map(&keep).collect();
        let (mut h, mut coherence) = (Vec::new(), Vec::new());
        for (k, &a) in active.iter().enumerate() {
            for o in 0..outputs.len() {
                for i in 0..inputs.len() {
                    let (z, c) = if a { value(k, o, i) } else { (Complex64::new(f64::NAN, f64::NAN), f64::NAN) };
                    h.push(z);
                    coherence.push(c);
                }
            }
        }
        let names = |v: &[&str]| v.iter().map(|s| s.to_string()).collect();
        Owned { outputs: names(outputs), inputs: names(inputs), n, dt, active, h, coherence }
    }

    fn frf(n: usize) -> Owned {
        identified(
            (&["z", "zu"], &["f"]),
            (n, 0.01),
            |k| k % 3 != 1,
            |k, o, _| (Complex64::new(1.0 / (1.0 + k as f64), -(o as f64) - 0.5 * k as f64), 1.0 - 1e-3 * k as f64),
        )
    }

    /// A 2 x 2 FRF whose coherence differs per output and is repeated across the row's inputs.
    fn mimo(n: usize) -> Owned {
        identified(
            (&["a", "b"], &["f", "r"]),
            (n, 0.002),
            |k| k != 0,
            |k, o, i| {
                (
                    Complex64::new(1.0 + (o * 2 + i) as f64, 0.25 * k as f64 - i as f64),
                    0.9 - 0.1 * o as f64 - 1e-3 * k as f64,
                )
            },
        )
    }

    /// Every series of `back` equals `want`'s to f32 precision.
    fn assert_close(back: &FrfTable, want: &FrfTable) {
        assert_eq!(back.series.len(), want.series.len());
        for (a, b) in back.series.iter().zip(&want.series) {
            assert_eq!((&a.output, &a.input, &a.freq_hz), (&b.output, &b.input, &b.freq_hz));
            for r in 0..a.freq_hz.len() {
                assert!((a.magnitude[r] - b.magnitude[r]).abs() <= 1e-6 * b.magnitude[r]);
                assert!((a.phase_deg[r] - b.phase_deg[r]).abs() <= 1e-4);
                assert!((a.coherence[r] - b.coherence[r]).abs() <= 1e-6, "{} {}: {r}", a.output, a.input);
            }
        }
    }

    #[test]
    fn binary_round_trip_equals_the_table_to_f32_precision() {
        let owned = frf(64);
        let f = owned.view();
        let bytes = encode_frf_bin(&f);
        let lines = (0..33).filter(|k| k % 3 != 1).count();
        assert_eq!(f.identified_lines(), lines);
        assert_eq!(bytes.len(), 40 + (4 + 1) + (4 + 2) + (4 + 1) + lines * (4 + 4 * 2 + 8 * 2));
        let back = parse_frf_bin(&bytes, Path::new("frf.bin")).unwrap();
        assert_close(&back, &FrfTable::from_identified(&f));
        assert!(back.series.iter().all(|s| s.magnitude.iter().chain(&s.coherence).all(|x| x.is_finite())));
    }

    #[test]
    fn mimo_coherence_is_stored_once_per_output_and_read_back_per_pair() {
        let owned = mimo(32);
        let f = owned.view();
        let bytes = encode_frf_bin(&f);
        assert_eq!(bytes.len(), 40 + 4 * 4 + 4 + 16 * (4 + 4 * 2 + 8 * 4));
        let back = parse_frf_bin(&bytes, Path::new("frf.bin")).unwrap();
        assert_close(&back, &FrfTable::from_identified(&f));
    }

    #[test]
    fn first_version_files_are_still_read() {
        // RLFRF001 by hand: per line and pair Re H, Im H, coherence.
        let owned = mimo(8);
        let f = owned.view();
        let mut v1 = Vec::new();
        write_head(&mut v1, MAGIC_V1, &f);
        for k in f.lines() {
            for (h, c) in f.at(k).iter().zip(f.coherence_at(k)) {
                for x in [h.re as f32, h.im as f32, *c as f32] {
                    v1.extend_from_slice(&x.to_le_bytes());
                }
            }
        }
        let old = parse_frf_bin(&v1, Path::new("old.bin")).unwrap();
        let new = parse_frf_bin(&encode_frf_bin(&f), Path::new("new.bin")).unwrap();
        assert_eq!(old, new);
    }

    #[test]
    fn bad_files_name_the_offset_and_never_panic() {
        let good = encode_frf_bin(&frf(16).view());
        for cut in 0..good.len() {
            assert!(parse_frf_bin(&good[..cut], Path::new("x.bin")).is_err(), "cut at {cut}");
        }
        let mut bad = good.clone();
        bad[0] = b'X';
        let e = parse_frf_bin(&bad, Path::new("x.bin")).unwrap_err().to_string();
        assert!(e.contains("x.bin") && e.contains("byte 0"), "{e}");
        let mut long = good;
        long.push(0);
        assert!(parse_frf_bin(&long, Path::new("x.bin")).is_err());
    }

    #[test]
    fn decimated_csv_keeps_the_first_line_and_bounds_the_rows() {
        let owned = frf(3 * 2 * CSV_MAX_LINES * 2);
        let f = owned.view();
        let full = FrfTable::from_identified(&f);
        let t = decimated_table(&f);
        for (d, s) in t.series.iter().zip(&full.series) {
            assert!(d.freq_hz.len() <= CSV_MAX_LINES && d.freq_hz.len() * 2 >= CSV_MAX_LINES);
            assert_eq!(d.freq_hz[0], s.freq_hz[0]);
            assert_eq!(d.magnitude[1], s.magnitude[s.freq_hz.len().div_ceil(CSV_MAX_LINES)]);
        }
        // Small FRFs are kept whole.
        let owned = frf(64);
        let f = owned.view();
        assert_eq!(decimated_table(&f), FrfTable::from_identified(&f));
    }
}
