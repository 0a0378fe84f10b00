//! Plots for `rigloop report`: pure functions from in-memory data to SVG files.
//!
//! Every `plot_*` function renders one SVG with the [plotters] SVG backend (text is
//! written as `<text>` elements, so no system fonts are needed) and writes it to
//! `path`. None of them panics on awkward data: empty input, NaN/infinite samples and
//! zero or negative values on logarithmic axes are skipped (a gap in the line), and a
//! panel with nothing plottable still renders, saying "no data".
//!
//! The module also holds the plain-data CSV parsers (and matching writers) that
//! `rigloop report` uses to feed the plots from run artefacts.

use std::error::Error;
use std::ops::Range;
use std::path::{Path, PathBuf};

use plotters::coord::ranged1d::{KeyPointHint, KeyPointWeight, NoDefaultFormatting, Ranged, ValueFormatter};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// Size in pixels of single-panel plots (convergence, latency).
pub const DEFAULT_SIZE: (u32, u32) = (1000, 700);
/// Size in pixels of the two-panel signal plots (overlay, drive vs force).
pub const TALL_SIZE: (u32, u32) = (1000, 900);
/// Size in pixels of the three-panel FRF plot.
pub const FRF_SIZE: (u32, u32) = (1000, 1100);

/// Number of min/max buckets used when decimating a long signal for drawing: about one
/// per horizontal pixel of a panel, so every peak that would be visible is kept.
pub const DECIMATION_BUCKETS: usize = 1000;

const FONT: &str = "sans-serif";

/// Distinct, colour-blind friendly colours (Tableau 10 without its red, which is
/// reserved for tolerance and difference lines).
const PALETTE: [RGBColor; 9] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];
const RED: RGBColor = RGBColor(214, 39, 40);
const DARK_RED: RGBColor = RGBColor(160, 0, 0);

/// Why a plot could not be produced or a CSV could not be read.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// Drawing the SVG failed (a plotters error); names the file being drawn.
    #[error("cannot draw plot {}: {message}", path.display())]
    Draw {
        /// The SVG file that was being drawn.
        path: PathBuf,
        /// The underlying drawing error.
        message: String,
    },
    /// Writing the finished SVG failed; names the file.
    #[error("cannot write plot {}: {source}", path.display())]
    Io {
        /// The SVG file that could not be written.
        path: PathBuf,
        /// The underlying I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A CSV input is malformed; names the 1-based line (the header is line 1).
    #[error("line {line}: {message}")]
    Parse {
        /// 1-based line number in the CSV text.
        line: usize,
        /// What is wrong with that line.
        message: String,
    },
}

/// One frequency response function (one output/input pair) as read from an FRF CSV.
#[derive(Debug, Clone, PartialEq)]
pub struct FrfSeries {
    /// Name of the response channel (the FRF's output).
    pub output: String,
    /// Name of the drive channel (the FRF's input).
    pub input: String,
    /// Frequencies in Hz, in file order.
    pub freq_hz: Vec<f64>,
    /// |H| at each frequency (output unit per input unit).
    pub magnitude: Vec<f64>,
    /// Phase of H in degrees at each frequency.
    pub phase_deg: Vec<f64>,
    /// Coherence (0..1) at each frequency.
    pub coherence: Vec<f64>,
}

// ---------------------------------------------------------------------------------
// Public plot functions
// ---------------------------------------------------------------------------------

/// Plots the replication error of every channel (and the united error, dashed)
/// against iteration on a log-scale y axis, with the tolerance as a horizontal line,
/// so a reader sees at a glance which channels converge and when they reach tolerance.
///
/// `history[i].1[j]` is the error (%) of `channels[j]` at iteration `history[i].0`;
/// missing, non-finite and non-positive values are skipped. A `tolerance_pct` that is
/// not a positive finite number is not drawn.
pub fn plot_convergence(
    path: &Path,
    title: &str,
    channels: &[String],
    history: &[(u32, Vec<f64>)],
    united: &[(u32, f64)],
    tolerance_pct: f64,
) -> Result<(), PlotError> {
    let n_channels = history.iter().map(|(_, v)| v.len()).max().unwrap_or(0).max(channels.len());
    let mut sorted: Vec<&(u32, Vec<f64>)> = history.iter().collect();
    sorted.sort_by_key(|(it, _)| *it);
    let mut lines = Vec::with_capacity(n_channels + 1);
    for j in 0..n_channels {
        let name = channels.get(j).cloned().unwrap_or_else(|| format!("channel {j}"));
        let points = sorted.iter().map(|(it, v)| (f64::from(*it), v.get(j).copied().unwrap_or(f64::NAN))).collect();
        lines.push(Line::new(Some(name), PALETTE[j % PALETTE.len()], points).with_markers());
    }
    let mut united_sorted: Vec<(u32, f64)> = united.to_vec();
    united_sorted.sort_by_key(|(it, _)| *it);
    lines.push(Line {
        dashed: true,
        width: 2,
        ..Line::new(
            Some("united".to_string()),
            BLACK,
            united_sorted.iter().map(|(it, e)| (f64::from(*it), *e)).collect(),
        )
        .with_markers()
    });
    let hlines = if tolerance_pct.is_finite() && tolerance_pct > 0.0 {
        vec![HLine { y: tolerance_pct, label: format!("tolerance {}%", fmt_tick(tolerance_pct)), color: DARK_RED }]
    } else {
        Vec::new()
    };
    let panel = Panel {
        caption: String::new(),
        x_desc: "iteration".into(),
        y_desc: "error %".into(),
        x_kind: AxisKind::Linear,
        y_kind: AxisKind::Log10,
        x_min_step: 1.0,
        y_fixed: None,
        lines,
        hlines,
    };
    render(path, DEFAULT_SIZE, title, |area| draw_panel(area, &panel))
}

/// Plots a channel's target and final response overlaid against time (top panel) and
/// their difference `target - response` (bottom panel), so both the waveform match
/// and the residual error are visible.
///
/// Long signals are decimated with [`decimate_min_max`] (peaks kept, SVG small).
/// `dt` is the sample interval in seconds; if it is not a positive finite number the
/// x axis shows the sample index instead.
pub fn plot_overlay(
    path: &Path,
    title: &str,
    channel: &str,
    unit: &str,
    dt: f64,
    target: &[f64],
    response: &[f64],
) -> Result<(), PlotError> {
    let pair = SignalPair {
        name: channel,
        unit,
        dt,
        a_label: "target",
        a: target,
        b_label: "response",
        b: response,
        diff_label: "target − response",
        diff_a_minus_b: true,
    };
    render(path, TALL_SIZE, title, |area| draw_signal_pair(area, &pair))
}

/// Plots a frequency response function in three stacked panels sharing the
/// frequency axis: magnitude (log y), phase (degrees) and coherence (0..1), which is
/// what one inspects before trusting an FRF inverse.
///
/// The three value slices are paired with `freq_hz` index by index; extra values in
/// any of them are ignored. Non-positive magnitudes are skipped on the log axis.
// Plain slices (as stored in an `FrfSeries`) keep the call free of wrapper types.
#[allow(clippy::too_many_arguments)]
pub fn plot_frf(
    path: &Path,
    title: &str,
    output: &str,
    input: &str,
    freq_hz: &[f64],
    magnitude: &[f64],
    phase_deg: &[f64],
    coherence: &[f64],
) -> Result<(), PlotError> {
    // Long cycles have tens of thousands of lines: keep each panel's extremes per pixel bucket
    // (resonance peaks survive) so the SVG stays small.
    let pts = |ys: &[f64]| -> Vec<(f64, f64)> {
        let n = freq_hz.len().min(ys.len());
        if n <= 2 * DECIMATION_BUCKETS {
            return freq_hz.iter().copied().zip(ys.iter().copied()).collect();
        }
        decimate_min_max(&ys[..n], DECIMATION_BUCKETS).into_iter().map(|(i, y)| (freq_hz[i], y)).collect()
    };
    let name = format!("{output} / {input}");
    let mag = Panel {
        caption: format!("magnitude |H| ({name})"),
        x_desc: String::new(),
        y_desc: "magnitude".into(),
        x_kind: AxisKind::Linear,
        y_kind: AxisKind::Log10,
        x_min_step: 0.0,
        y_fixed: None,
        lines: vec![Line::new(None, PALETTE[0], pts(magnitude))],
        hlines: Vec::new(),
    };
    let phase = Panel {
        caption: format!("phase ({name})"),
        y_desc: "phase (deg)".into(),
        y_kind: AxisKind::Linear,
        lines: vec![Line::new(None, PALETTE[1], pts(phase_deg))],
        ..mag.clone()
    };
    let coh = Panel {
        caption: format!("coherence ({name})"),
        x_desc: "frequency (Hz)".into(),
        y_desc: "coherence".into(),
        y_kind: AxisKind::Linear,
        y_fixed: Some((0.0, 1.0)),
        lines: vec![Line::new(None, PALETTE[2], pts(coherence))],
        ..mag.clone()
    };
    // One shared frequency range for all three panels.
    let x_range = shared_x_range(&[&mag, &phase, &coh]);
    render(path, FRF_SIZE, title, |area| {
        let h = area.dim_in_pixel().1 as f64;
        let (top, rest) = area.split_vertically((h * 0.36) as i32);
        let (middle, bottom) = rest.split_vertically((h * 0.31) as i32);
        draw_panel_with_x(&top, &mag, x_range)?;
        draw_panel_with_x(&middle, &phase, x_range)?;
        draw_panel_with_x(&bottom, &coh, x_range)
    })
}

/// Plots the final drive of an actuator against the true force over time, with a
/// difference panel `force - drive`, to judge how well the iterated drive reproduces
/// the force that produced the road measurements.
///
/// Decimation and `dt` handling are as in [`plot_overlay`].
pub fn plot_drive_vs_force(
    path: &Path,
    title: &str,
    input: &str,
    unit: &str,
    dt: f64,
    drive: &[f64],
    force: &[f64],
) -> Result<(), PlotError> {
    let pair = SignalPair {
        name: input,
        unit,
        dt,
        a_label: "drive",
        a: drive,
        b_label: "true force",
        b: force,
        diff_label: "force − drive",
        diff_a_minus_b: false,
    };
    render(path, TALL_SIZE, title, |area| draw_signal_pair(area, &pair))
}

/// Plots latency percentile distributions HdrHistogram-style: the x axis is the
/// percentile on a log scale of 1/(1-p) (ticks 50%, 90%, 99%, 99.9%, ...), so the tail
/// gets as much room as the median; the y axis is latency in µs (log), one line per
/// histogram.
///
/// Each series is `(name, [(percentile 0..=100, value_ns)])`. Points outside 0..=100,
/// non-finite or non-positive latencies are skipped; the 100th percentile (infinite
/// on this scale) is drawn at the right edge of the axis.
pub fn plot_latency(path: &Path, title: &str, series: &[(String, Vec<(f64, f64)>)]) -> Result<(), PlotError> {
    let lines = series
        .iter()
        .enumerate()
        .map(|(i, (name, pts))| {
            let mut pts: Vec<(f64, f64)> = pts.iter().map(|&(p, ns)| (p, ns / 1000.0)).collect();
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            Line { width: 2, ..Line::new(Some(name.clone()), PALETTE[i % PALETTE.len()], pts) }
        })
        .collect();
    let panel = Panel {
        caption: String::new(),
        x_desc: "percentile".into(),
        y_desc: "latency (µs)".into(),
        x_kind: AxisKind::Percentile,
        y_kind: AxisKind::Log10,
        x_min_step: 0.0,
        y_fixed: None,
        lines,
        hlines: Vec::new(),
    };
    render(path, DEFAULT_SIZE, title, |area| draw_panel(area, &panel))
}

/// Decimates `samples` for drawing: splits them into `buckets` consecutive buckets and
/// keeps, per bucket, the minimum and the maximum (in sample order), so every peak
/// survives while the point count stays at most `2 * buckets`.
///
/// Returns `(sample index, value)` pairs. Signals of at most `2 * buckets` samples are
/// returned unchanged (non-finite values included, so they show as gaps). A bucket
/// with no finite sample yields one NaN point, keeping the gap visible.
pub fn decimate_min_max(samples: &[f64], buckets: usize) -> Vec<(usize, f64)> {
    let buckets = buckets.max(1);
    if samples.len() <= 2 * buckets {
        return samples.iter().copied().enumerate().collect();
    }
    let n = samples.len();
    let mut out = Vec::with_capacity(2 * buckets);
    for b in 0..buckets {
        let start = b * n / buckets;
        let end = ((b + 1) * n / buckets).min(n);
        let mut min: Option<(usize, f64)> = None;
        let mut max: Option<(usize, f64)> = None;
        for (i, &v) in samples[start..end].iter().enumerate() {
            if !v.is_finite() {
                continue;
            }
            if min.is_none_or(|(_, m)| v < m) {
                min = Some((start + i, v));
            }
            if max.is_none_or(|(_, m)| v > m) {
                max = Some((start + i, v));
            }
        }
        match (min, max) {
            (Some(lo), Some(hi)) if lo.0 == hi.0 => out.push(lo),
            (Some(lo), Some(hi)) if lo.0 < hi.0 => out.extend([lo, hi]),
            (Some(lo), Some(hi)) => out.extend([hi, lo]),
            _ => out.push((start, f64::NAN)),
        }
    }
    out
}

// ---------------------------------------------------------------------------------
// CSV parsers and writers
// ---------------------------------------------------------------------------------

/// Per-iteration errors: `(iteration, error_pct per channel)`, as read by
/// [`parse_convergence_csv`] and drawn by [`plot_convergence`].
pub type ConvergenceHistory = Vec<(u32, Vec<f64>)>;

/// Header expected by [`parse_convergence_csv`].
pub const CONVERGENCE_CSV_HEADER: &str = "iteration,channel,error_pct";
/// Header expected by [`parse_frf_csv`].
pub const FRF_CSV_HEADER: &str = "frequency_hz,output,input,magnitude,phase_deg,coherence";

/// Parses a convergence CSV (`iteration,channel,error_pct`, one row per iteration and
/// channel) into the `(channels, history)` shape that [`plot_convergence`] takes.
///
/// Channels are returned in first-seen order, iterations in first-seen order; an
/// iteration lacking a channel gets NaN there. Fields are not quoted (names must not
/// contain commas); blank lines are ignored. Errors name the offending line.
pub fn parse_convergence_csv(text: &str) -> Result<(Vec<String>, ConvergenceHistory), PlotError> {
    let mut lines = data_lines(text, CONVERGENCE_CSV_HEADER)?;
    let mut channels: Vec<String> = Vec::new();
    let mut history: ConvergenceHistory = Vec::new();
    for (line, fields) in lines.by_ref() {
        let [it, ch, err] = fields_exact::<3>(line, &fields)?;
        let iteration: u32 = it.parse().map_err(|_| PlotError::Parse {
            line,
            message: format!("iteration '{it}' is not a non-negative integer"),
        })?;
        if ch.is_empty() {
            return Err(PlotError::Parse { line, message: "empty channel name".into() });
        }
        let error_pct = parse_f64(line, "error_pct", err)?;
        let j = match channels.iter().position(|c| c == ch) {
            Some(j) => j,
            None => {
                channels.push(ch.to_string());
                channels.len() - 1
            }
        };
        let row = match history.iter().position(|(i, _)| *i == iteration) {
            Some(r) => r,
            None => {
                history.push((iteration, Vec::new()));
                history.len() - 1
            }
        };
        let values = &mut history[row].1;
        if values.len() <= j {
            values.resize(j + 1, f64::NAN);
        } else if !values[j].is_nan() {
            return Err(PlotError::Parse {
                line,
                message: format!("duplicate row for iteration {iteration}, channel '{ch}'"),
            });
        }
        values[j] = error_pct;
    }
    for (_, values) in &mut history {
        values.resize(channels.len(), f64::NAN);
    }
    Ok((channels, history))
}

/// Writes `(channels, history)` as a convergence CSV that [`parse_convergence_csv`]
/// reads back exactly (floats use Rust's shortest round-trip form). NaN entries are
/// left out, since the parser restores them for missing rows.
pub fn format_convergence_csv(channels: &[String], history: &[(u32, Vec<f64>)]) -> String {
    let mut out = format!("{CONVERGENCE_CSV_HEADER}\n");
    for (it, values) in history {
        for (ch, v) in channels.iter().zip(values) {
            if !v.is_nan() {
                out.push_str(&format!("{it},{ch},{v}\n"));
            }
        }
    }
    out
}

/// Parses an FRF CSV (`frequency_hz,output,input,magnitude,phase_deg,coherence`) into
/// one [`FrfSeries`] per (output, input) pair, in first-seen order, rows kept in file
/// order. Fields are not quoted; blank lines are ignored. Errors name the line.
pub fn parse_frf_csv(text: &str) -> Result<Vec<FrfSeries>, PlotError> {
    let lines = data_lines(text, FRF_CSV_HEADER)?;
    let mut out: Vec<FrfSeries> = Vec::new();
    for (line, fields) in lines {
        let [f, output, input, mag, phase, coh] = fields_exact::<6>(line, &fields)?;
        if output.is_empty() || input.is_empty() {
            return Err(PlotError::Parse { line, message: "empty output or input name".into() });
        }
        let f = parse_f64(line, "frequency_hz", f)?;
        let mag = parse_f64(line, "magnitude", mag)?;
        let phase = parse_f64(line, "phase_deg", phase)?;
        let coh = parse_f64(line, "coherence", coh)?;
        let idx = match out.iter().position(|s| s.output == output && s.input == input) {
            Some(i) => i,
            None => {
                out.push(FrfSeries {
                    output: output.to_string(),
                    input: input.to_string(),
                    freq_hz: Vec::new(),
                    magnitude: Vec::new(),
                    phase_deg: Vec::new(),
                    coherence: Vec::new(),
                });
                out.len() - 1
            }
        };
        let s = &mut out[idx];
        s.freq_hz.push(f);
        s.magnitude.push(mag);
        s.phase_deg.push(phase);
        s.coherence.push(coh);
    }
    Ok(out)
}

/// Writes FRF series as a CSV that [`parse_frf_csv`] reads back exactly, series after
/// series (floats use Rust's shortest round-trip form).
pub fn format_frf_csv(series: &[FrfSeries]) -> String {
    let mut out = format!("{FRF_CSV_HEADER}\n");
    for s in series {
        for i in 0..s.freq_hz.len() {
            let get = |v: &[f64]| v.get(i).copied().unwrap_or(f64::NAN);
            out.push_str(&format!(
                "{},{},{},{},{},{}\n",
                s.freq_hz[i],
                s.output,
                s.input,
                get(&s.magnitude),
                get(&s.phase_deg),
                get(&s.coherence)
            ));
        }
    }
    out
}

/// Checks the header and yields `(1-based line number, trimmed fields)` per non-blank
/// data line.
fn data_lines<'a>(text: &'a str, header: &str) -> Result<impl Iterator<Item = (usize, Vec<&'a str>)> + 'a, PlotError> {
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l));
    let found =
        lines.by_ref().find(|(_, l)| !l.trim().is_empty()).map(|(n, l)| (n, l.trim().trim_start_matches('\u{feff}')));
    match found {
        Some((_, l)) if normalise_header(l) == header => {}
        Some((n, l)) => {
            return Err(PlotError::Parse { line: n, message: format!("expected header '{header}', found '{l}'") })
        }
        None => return Err(PlotError::Parse { line: 1, message: format!("missing header '{header}'") }),
    }
    Ok(lines.filter(|(_, l)| !l.trim().is_empty()).map(|(n, l)| (n, l.split(',').map(str::trim).collect())))
}

fn normalise_header(l: &str) -> String {
    l.split(',').map(str::trim).collect::<Vec<_>>().join(",")
}

fn fields_exact<'a, const N: usize>(line: usize, fields: &[&'a str]) -> Result<[&'a str; N], PlotError> {
    <[&str; N]>::try_from(fields).map_err(|_| PlotError::Parse {
        line,
        message: format!("expected {N} comma-separated fields, found {}", fields.len()),
    })
}

fn parse_f64(line: usize, what: &str, s: &str) -> Result<f64, PlotError> {
    s.parse().map_err(|_| PlotError::Parse { line, message: format!("{what} '{s}' is not a number") })
}

// ---------------------------------------------------------------------------------
// Axes
// ---------------------------------------------------------------------------------

#[derive(Debug, Clone, Copy, PartialEq)]
enum AxisKind {
    /// Plain linear axis.
    Linear,
    /// log10 axis; only positive values are plottable.
    Log10,
    /// Percentile (0..100) mapped by log10(1/(1-p/100)), HdrHistogram style.
    Percentile,
}

impl AxisKind {
    fn accepts(self, v: f64) -> bool {
        match self {
            AxisKind::Linear => v.is_finite(),
            AxisKind::Log10 => v.is_finite() && v > 0.0,
            AxisKind::Percentile => v.is_finite() && (0.0..=100.0).contains(&v),
        }
    }
}

/// Largest number of nines shown on a percentile axis (99.9999999%).
const MAX_NINES: f64 = 9.0;

/// -log10(1 - p/100): 0 for 0%, 1 for 90%, 2 for 99%, ...
fn nines(p: f64) -> f64 {
    let q = (1.0 - p / 100.0).clamp(10f64.powf(-MAX_NINES), 1.0);
    -q.log10()
}

/// A one-dimensional coordinate with our own mapping, tick choice and labels.
#[derive(Debug, Clone, Copy)]
struct Axis {
    kind: AxisKind,
    lo: f64,
    hi: f64,
    min_step: f64,
}

impl Axis {
    fn transform(&self, v: f64) -> f64 {
        match self.kind {
            AxisKind::Linear => v,
            AxisKind::Log10 => v.max(f64::MIN_POSITIVE).log10(),
            AxisKind::Percentile => nines(v),
        }
    }

    fn label(&self, v: f64) -> String {
        match self.kind {
            AxisKind::Percentile => format!("{}%", trim_number(&format!("{v:.7}"))),
            _ => fmt_tick(v),
        }
    }

    fn linear_ticks(&self, max_points: usize, light: bool) -> Vec<f64> {
        let span = self.hi - self.lo;
        if !(span.is_finite() && span > 0.0) {
            return vec![self.lo];
        }
        let mut step = nice_step(span / max_points.max(2) as f64).max(self.min_step);
        if self.min_step > 0.0 {
            step = (step / self.min_step).ceil() * self.min_step;
        }
        if light {
            step /= 5.0;
            if self.min_step > 0.0 && step < self.min_step {
                step = self.min_step;
            }
        }
        let first = (self.lo / step).ceil() as i64;
        let last = (self.hi / step).floor() as i64;
        (first..=last)
            .take(1000)
            .map(|i| {
                let v = i as f64 * step;
                if v.abs() < step * 1e-9 {
                    0.0
                } else {
                    v
                }
            })
            .collect()
    }

    fn log_ticks(&self, max_points: usize, light: bool) -> Vec<f64> {
        let d0 = self.lo.log10().floor() as i32;
        let d1 = self.hi.log10().ceil() as i32;
        let n = (d1 - d0 + 1).max(1) as usize;
        let stride = n.div_ceil(max_points.max(1)).max(1);
        let in_range = |v: f64| v >= self.lo * (1.0 - 1e-9) && v <= self.hi * (1.0 + 1e-9);
        let mut out = Vec::new();
        for d in (d0..=d1).step_by(stride) {
            let base = 10f64.powi(d);
            if in_range(base) {
                out.push(base);
            }
            // Label 2x and 5x too when the axis spans a single decade.
            let multiples: &[u32] = if light && stride == 1 {
                &[2, 3, 4, 5, 6, 7, 8, 9]
            } else if d1 - d0 <= 1 {
                &[2, 5]
            } else {
                &[]
            };
            for &m in multiples {
                let v = base * f64::from(m);
                if in_range(v) {
                    out.push(v);
                }
            }
        }
        out
    }

    fn percentile_ticks(&self) -> Vec<f64> {
        let mut out = vec![0.0, 50.0];
        let mut k = 1;
        while f64::from(k) <= MAX_NINES {
            out.push(100.0 - 100.0 * 10f64.powi(-k));
            k += 1;
        }
        let top = nines(self.hi) + 1e-9;
        out.into_iter().filter(|p| nines(*p) <= top).collect()
    }
}

impl Ranged for Axis {
    type FormatOption = NoDefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        let (a, b) = (self.transform(self.lo), self.transform(self.hi));
        let mut f = (self.transform(*value) - a) / (b - a);
        if !f.is_finite() {
            f = 0.0;
        }
        let f = f.clamp(0.0, 1.0);
        (f64::from(limit.0) + f * f64::from(limit.1 - limit.0)).round() as i32
    }

    fn key_points<Hint: KeyPointHint>(&self, hint: Hint) -> Vec<f64> {
        let light = matches!(hint.weight(), KeyPointWeight::Any) && hint.max_num_points() > hint.bold_points();
        let bold_max = hint.bold_points();
        match self.kind {
            AxisKind::Linear => self.linear_ticks(bold_max, light),
            AxisKind::Log10 => self.log_ticks(bold_max, light),
            AxisKind::Percentile => self.percentile_ticks(),
        }
    }

    fn range(&self) -> Range<f64> {
        self.lo..self.hi
    }
}

impl ValueFormatter<f64> for Axis {
    fn format_ext(&self, value: &f64) -> String {
        self.label(*value)
    }
}

/// 1-2-5 step not smaller than `raw`.
fn nice_step(raw: f64) -> f64 {
    if !(raw.is_finite() && raw > 0.0) {
        return 1.0;
    }
    let mag = 10f64.powf(raw.log10().floor());
    let m = raw / mag;
    let nice = if m <= 1.0 {
        1.0
    } else if m <= 2.0 {
        2.0
    } else if m <= 5.0 {
        5.0
    } else {
        10.0
    };
    nice * mag
}

/// Compact tick label: plain decimals for ordinary magnitudes, `1e-5` style otherwise.
fn fmt_tick(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e6).contains(&a) {
        let s = format!("{v:.1e}");
        return s.replace(".0e", "e");
    }
    let decimals = (3 - a.log10().floor() as i32).clamp(0, 6) as usize;
    trim_number(&format!("{v:.decimals$}"))
}

fn trim_number(s: &str) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s.to_string()
    }
}

/// Axis range covering `lo..hi` for the given kind (data bounds, already filtered).
fn axis_for(kind: AxisKind, lo: f64, hi: f64, min_step: f64) -> Axis {
    let (lo, hi) = match kind {
        AxisKind::Linear => {
            if hi > lo {
                let pad = (hi - lo) * 0.04;
                (lo - pad, hi + pad)
            } else {
                let pad = if lo == 0.0 { 1.0 } else { lo.abs() * 0.1 };
                (lo - pad, hi + pad)
            }
        }
        AxisKind::Log10 => {
            let d0 = lo.log10().floor();
            let mut d1 = hi.log10().ceil();
            if d1 <= d0 {
                d1 = d0 + 1.0;
            }
            (10f64.powf(d0), 10f64.powf(d1))
        }
        AxisKind::Percentile => {
            let level = (nines(hi) - 1e-6).ceil().clamp(1.0, MAX_NINES);
            (0.0, 100.0 - 100.0 * 10f64.powf(-level))
        }
    };
    Axis { kind, lo, hi, min_step }
}

// ---------------------------------------------------------------------------------
// Panels
// ---------------------------------------------------------------------------------

type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;
type DrawResult = Result<(), Box<dyn Error>>;

#[derive(Debug, Clone)]
struct Line {
    label: Option<String>,
    color: RGBColor,
    dashed: bool,
    markers: bool,
    width: u32,
    /// May contain non-plottable points; they split the line into segments.
    points: Vec<(f64, f64)>,
}

impl Line {
    fn new(label: Option<String>, color: RGBColor, points: Vec<(f64, f64)>) -> Self {
        Line { label, color, dashed: false, markers: false, width: 1, points }
    }

    fn with_markers(self) -> Self {
        Line { markers: true, width: 2, ..self }
    }
}

#[derive(Debug, Clone)]
struct HLine {
    y: f64,
    label: String,
    color: RGBColor,
}

#[derive(Debug, Clone)]
struct Panel {
    caption: String,
    x_desc: String,
    y_desc: String,
    x_kind: AxisKind,
    y_kind: AxisKind,
    x_min_step: f64,
    y_fixed: Option<(f64, f64)>,
    lines: Vec<Line>,
    hlines: Vec<HLine>,
}

impl Panel {
    /// Plottable runs of each line.
    fn segments(&self) -> Vec<Vec<Vec<(f64, f64)>>> {
        self.lines
            .iter()
            .map(|l| {
                let mut segs = Vec::new();
                let mut cur = Vec::new();
                for &(x, y) in &l.points {
                    if self.x_kind.accepts(x) && self.y_kind.accepts(y) {
                        cur.push((x, y));
                    } else if !cur.is_empty() {
                        segs.push(std::mem::take(&mut cur));
                    }
                }
                if !cur.is_empty() {
                    segs.push(cur);
                }
                segs
            })
            .collect()
    }

    /// Data bounds in x. On a percentile axis the 100th percentile (infinitely far
    /// on that scale) does not widen the axis; it is drawn at the right edge.
    fn x_bounds(&self) -> Option<(f64, f64)> {
        let segments = self.segments();
        let xs = || segments.iter().flatten().flatten().map(|p| p.0);
        if self.x_kind == AxisKind::Percentile {
            if let Some(b) = bounds(xs().filter(|&x| x < 100.0)) {
                return Some(b);
            }
        }
        bounds(xs())
    }
}

fn bounds(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values.fold(None, |acc, v| match acc {
        None => Some((v, v)),
        Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
    })
}

fn shared_x_range(panels: &[&Panel]) -> Option<(f64, f64)> {
    panels.iter().filter_map(|p| p.x_bounds()).reduce(|a, b| (a.0.min(b.0), a.1.max(b.1)))
}

fn draw_panel(area: &Area, panel: &Panel) -> DrawResult {
    draw_panel_with_x(area, panel, panel.x_bounds())
}

/// Draws one chart in `area`; `x_data` overrides the x data bounds (shared axes).
fn draw_panel_with_x(area: &Area, panel: &Panel, x_data: Option<(f64, f64)>) -> DrawResult {
    let segments = panel.segments();
    let y_values = segments.iter().flatten().flatten().map(|p| p.1);
    let y_data = bounds(y_values.chain(panel.hlines.iter().map(|h| h.y).filter(|&y| panel.y_kind.accepts(y))));
    let has_data = segments.iter().flatten().next().is_some();
    let (Some((x0, x1)), Some((y0, y1)), true) = (x_data, y_data, has_data) else {
        return draw_no_data(area, &panel.caption);
    };
    let x_axis = axis_for(panel.x_kind, x0, x1, panel.x_min_step);
    let y_axis = match panel.y_fixed {
        Some((lo, hi)) => Axis { kind: panel.y_kind, lo: lo.min(y0), hi: hi.max(y1), min_step: 0.0 },
        None => axis_for(panel.y_kind, y0, y1, 0.0),
    };

    let mut builder = ChartBuilder::on(area);
    builder
        .margin(12)
        .margin_right(30)
        .x_label_area_size(if panel.x_desc.is_empty() { 30 } else { 50 })
        .y_label_area_size(85);
    if !panel.caption.is_empty() {
        builder.caption(&panel.caption, (FONT, 18));
    }
    let mut chart = builder.build_cartesian_2d(x_axis, y_axis)?;
    let mut mesh = chart.configure_mesh();
    mesh.x_labels(10)
        .y_labels(8)
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 16))
        .bold_line_style(RGBColor(205, 205, 205))
        .light_line_style(RGBColor(238, 238, 238));
    if !panel.x_desc.is_empty() {
        mesh.x_desc(panel.x_desc.as_str());
    }
    if !panel.y_desc.is_empty() {
        mesh.y_desc(panel.y_desc.as_str());
    }
    mesh.draw()?;

    let mut any_label = false;
    for h in &panel.hlines {
        if !panel.y_kind.accepts(h.y) {
            continue;
        }
        let style = ShapeStyle { color: h.color.to_rgba(), filled: false, stroke_width: 2 };
        chart
            .draw_series(LineSeries::new([(x_axis.lo, h.y), (x_axis.hi, h.y)], style))?
            .label(h.label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], style));
        any_label = true;
    }
    for (line, segs) in panel.lines.iter().zip(&segments) {
        let style = ShapeStyle { color: line.color.to_rgba(), filled: false, stroke_width: line.width };
        for (k, seg) in segs.iter().enumerate() {
            let anno = if line.dashed {
                chart.draw_series(DashedLineSeries::new(seg.iter().copied(), 8, 5, style))?
            } else {
                chart.draw_series(LineSeries::new(seg.iter().copied(), style))?
            };
            if k == 0 {
                if let Some(label) = &line.label {
                    // Legend sample: a solid or dashed stroke (element coordinates
                    // are relative to the anchor).
                    let (gap0, gap1) = if line.dashed { (9, 15) } else { (12, 12) };
                    anno.label(label.as_str()).legend(move |(x, y)| {
                        EmptyElement::at((x, y))
                            + PathElement::new(vec![(0, 0), (gap0, 0)], style)
                            + PathElement::new(vec![(gap1, 0), (24, 0)], style)
                    });
                    any_label = true;
                }
            }
            if line.markers || seg.len() == 1 {
                // Markers on request; an isolated sample would otherwise be invisible.
                chart.draw_series(seg.iter().map(|&p| Circle::new(p, 3, style.filled())))?;
            }
        }
    }
    if any_label {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .label_font((FONT, 14))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(150, 150, 150))
            .draw()?;
    }
    Ok(())
}

/// A framed panel that says "no data" (with the caption, if any).
fn draw_no_data(area: &Area, caption: &str) -> DrawResult {
    let (w, h) = area.dim_in_pixel();
    let (w, h) = (w as i32, h as i32);
    area.draw(&Rectangle::new([(12, 12), (w - 12, h - 12)], RGBColor(200, 200, 200)))?;
    if !caption.is_empty() {
        let style = TextStyle::from((FONT, 18).into_font()).color(&BLACK).pos(Pos::new(HPos::Center, VPos::Top));
        area.draw(&Text::new(caption.to_string(), (w / 2, 20), style))?;
    }
    let style = TextStyle::from((FONT, 24).into_font())
        .color(&RGBColor(120, 120, 120))
        .pos(Pos::new(HPos::Center, VPos::Center));
    area.draw(&Text::new("no data", (w / 2, h / 2), style))?;
    Ok(())
}

/// Two signals plus their difference, as drawn by the overlay and drive plots.
struct SignalPair<'a> {
    name: &'a str,
    unit: &'a str,
    dt: f64,
    a_label: &'a str,
    a: &'a [f64],
    b_label: &'a str,
    b: &'a [f64],
    diff_label: &'a str,
    /// `a - b` if true, `b - a` otherwise.
    diff_a_minus_b: bool,
}

fn draw_signal_pair(area: &Area, s: &SignalPair) -> DrawResult {
    let (dt, x_desc) = if s.dt.is_finite() && s.dt > 0.0 { (s.dt, "time (s)") } else { (1.0, "sample") };
    let y_desc = if s.unit.is_empty() { s.name.to_string() } else { format!("{} ({})", s.name, s.unit) };
    let to_points = |samples: &[f64]| -> Vec<(f64, f64)> {
        decimate_min_max(samples, DECIMATION_BUCKETS).into_iter().map(|(i, v)| (i as f64 * dt, v)).collect()
    };
    let diff: Vec<f64> = s.a.iter().zip(s.b).map(|(a, b)| if s.diff_a_minus_b { a - b } else { b - a }).collect();
    let top = Panel {
        caption: format!("{}: {} and {}", s.name, s.a_label, s.b_label),
        x_desc: x_desc.into(),
        y_desc,
        x_kind: AxisKind::Linear,
        y_kind: AxisKind::Linear,
        x_min_step: 0.0,
        y_fixed: None,
        lines: vec![
            Line::new(Some(s.a_label.to_string()), PALETTE[0], to_points(s.a)),
            Line::new(Some(s.b_label.to_string()), PALETTE[1], to_points(s.b)),
        ],
        hlines: Vec::new(),
    };
    let bottom = Panel {
        caption: format!("difference {}", s.diff_label),
        y_desc: if s.unit.is_empty() { "difference".into() } else { format!("difference ({})", s.unit) },
        lines: vec![Line::new(Some(s.diff_label.to_string()), RED, to_points(&diff))],
        ..top.clone()
    };
    let x_range = shared_x_range(&[&top, &bottom]);
    let h = area.dim_in_pixel().1 as f64;
    let (upper, lower) = area.split_vertically((h * 0.6) as i32);
    draw_panel_with_x(&upper, &top, x_range)?;
    draw_panel_with_x(&lower, &bottom, x_range)
}

/// Renders into memory, then writes the file, so a drawing error never leaves a
/// half-written SVG behind.
fn render(path: &Path, size: (u32, u32), title: &str, draw: impl FnOnce(&Area) -> DrawResult) -> Result<(), PlotError> {
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, size).into_drawing_area();
        let result = (|| -> DrawResult {
            root.fill(&WHITE)?;
            let body = if title.is_empty() { root.clone() } else { root.titled(title, (FONT, 26))? };
            draw(&body)?;
            root.present()?;
            Ok(())
        })();
        result.map_err(|e| PlotError::Draw { path: path.to_path_buf(), message: e.to_string() })?;
    }
    std::fs::write(path, buf).map_err(|source| PlotError::Io { path: path.to_path_buf(), source })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read_svg(path: &Path) -> String {
        let s = std::fs::read_to_string(path).expect("svg written");
        let t = s.trim();
        assert!(t.starts_with("<svg"), "does not start with <svg: {}", &t[..t.len().min(80)]);
        assert!(t.ends_with("</svg>"), "does not end with </svg>");
        assert_eq!(s.matches("<text").count(), s.matches("</text>").count());
        assert!(!s.contains("NaN"), "NaN leaked into the SVG");
        s
    }

    fn has_line(s: &str) -> bool {
        s.contains("<polyline") || s.contains("<path")
    }

    /// Keeps example SVGs for looking at when PLOTS_EXAMPLE_DIR is set.
    fn out_dir() -> (tempfile::TempDir, PathBuf) {
        let tmp = tempfile::tempdir().unwrap();
        let dir = std::env::var_os("PLOTS_EXAMPLE_DIR").map(PathBuf::from).unwrap_or_else(|| tmp.path().to_path_buf());
        std::fs::create_dir_all(&dir).unwrap();
        (tmp, dir)
    }

    fn channels() -> Vec<String> {
        vec!["fz_front_left".into(), "fx_rear".into(), "my_pitch".into()]
    }

    #[test]
    fn convergence_has_labels_lines_and_tolerance() {
        let (_tmp, dir) = out_dir();
        let path = dir.join("convergence.svg");
        let history: Vec<(u32, Vec<f64>)> = (0..12)
            .map(|i| {
                let k = f64::from(i);
                (i, vec![80.0 * 0.6f64.powf(k), 50.0 * 0.7f64.powf(k), 30.0 * 0.8f64.powf(k) + 1.0])
            })
            .collect();
        let united: Vec<(u32, f64)> =
            history.iter().map(|(i, v)| (*i, (v.iter().map(|e| e * e).sum::<f64>() / 3.0).sqrt())).collect();
        plot_convergence(&path, "Convergence — thesis-4dof-nl", &channels(), &history, &united, 5.0).unwrap();
        let s = read_svg(&path);
        for label in channels().iter().map(String::as_str).chain([
            "iteration",
            "error %",
            "united",
            "tolerance 5%",
            "Convergence — thesis-4dof-nl",
        ]) {
            assert!(s.contains(label), "missing label {label}");
        }
        assert!(has_line(&s));
    }

    #[test]
    fn convergence_empty_nan_and_nonpositive_give_valid_svg() {
        let (_tmp, dir) = out_dir();
        let path = dir.join("convergence_empty.svg");
        plot_convergence(&path, "empty", &[], &[], &[], 5.0).unwrap();
        assert!(read_svg(&path).contains("no data"));

        let path = dir.join("convergence_bad.svg");
        let history = vec![(0, vec![f64::NAN, 0.0]), (1, vec![-3.0, f64::INFINITY])];
        plot_convergence(&path, "bad", &channels(), &history, &[(0, f64::NAN)], f64::NAN).unwrap();
        assert!(read_svg(&path).contains("no data"));

        // A single plottable point still draws (marker), with partial NaNs around it.
        let path = dir.join("convergence_one.svg");
        let history = vec![(3, vec![f64::NAN, 12.0])];
        plot_convergence(&path, "one", &channels(), &history, &[], 0.0).unwrap();
        let s = read_svg(&path);
        assert!(!s.contains("no data"));
        assert!(s.contains("<circle"));
    }

    fn long_signal(n: usize) -> (Vec<f64>, Vec<f64>) {
        let target: Vec<f64> = (0..n)
            .map(|i| {
                let t = i as f64 / 512.0;
                (t * 3.1).sin() * 2.0 + (t * 17.0).sin() * 0.5
            })
            .collect();
        let response: Vec<f64> =
            target.iter().enumerate().map(|(i, v)| v * 0.97 + 0.02 * ((i as f64) * 0.01).cos()).collect();
        (target, response)
    }

    #[test]
    fn overlay_long_signal_is_small_and_labelled() {
        let (_tmp, dir) = out_dir();
        let path = dir.join("overlay.svg");
        let (mut target, response) = long_signal(65_536);
        target[40_000] = 9.0; // a single-sample peak must survive decimation
        plot_overlay(&path, "Overlay — fz_front_left", "fz_front_left", "kN", 1.0 / 512.0, &target, &response).unwrap();
        let s = read_svg(&path);
        assert!(s.len() < 1_000_000, "svg is {} bytes", s.len());
        for label in ["fz_front_left", "kN", "time (s)", "target", "response", "difference"] {
            assert!(s.contains(label), "missing label {label}");
        }
        assert!(has_line(&s));
    }

    #[test]
    fn overlay_empty_nan_and_mismatched_lengths() {
        let (_tmp, dir) = out_dir();
        let path = dir.join("overlay_empty.svg");
        plot_overlay(&path, "empty", "ch", "kN", 0.001, &[], &[]).unwrap();
        assert_eq!(read_svg(&path).matches("no data").count(), 2);

        let path = dir.join("overlay_nan.svg");
        let target = [1.0, f64::NAN, 3.0, 4.0, f64::INFINITY, 2.0];
        let response = [1.0, 2.0, f64::NAN];
        plot_overlay(&path, "nan", "ch", "", f64::NAN, &target, &response).unwrap();
        let s = read_svg(&path);
        assert!(s.contains("sample"));
        assert!(has_line(&s));
        assert!(s.contains("<circle"), "isolated samples are drawn as dots");
    }

    #[test]
    fn decimation_keeps_global_extremes_and_bounds_size() {
        let (mut signal, _) = long_signal(65_536);
        signal[12_345] = 50.0;
        signal[54_321] = -40.0;
        signal[100] = f64::NAN;
        let d = decimate_min_max(&signal, 1000);
        assert!(d.len() <= 2000, "{} points", d.len());
        let max = d.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
        let min = d.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
        assert_eq!(max, 50.0);
        assert_eq!(min, -40.0);
        assert!(d.contains(&(12_345, 50.0)) && d.contains(&(54_321, -40.0)));
        assert!(d.windows(2).all(|w| w[0].0 < w[1].0), "indices in order");
        // Short signals pass through unchanged; all-NaN buckets become one gap point.
        assert_eq!(decimate_min_max(&[1.0, 2.0], 1000), vec![(0, 1.0), (1, 2.0)]);
        let nan = vec![f64::NAN; 10];
        let d = decimate_min_max(&nan, 2);
        assert_eq!(d.len(), 2);
        assert!(d.iter().all(|p| p.1.is_nan()));
        assert!(decimate_min_max(&[], 0).is_empty());
    }

    fn example_frf() -> FrfSeries {
        let freq_hz: Vec<f64> = (0..400).map(|i| 0.25 * f64::from(i)).collect();
        let (f0, zeta) = (12.0, 0.08);
        let mut magnitude = Vec::new();
        let mut phase_deg = Vec::new();
        let mut coherence = Vec::new();
        for &f in &freq_hz {
            let r = f / f0;
            let re = 1.0 - r * r;
            let im = 2.0 * zeta * r;
            magnitude.push(2.5 / (re * re + im * im).sqrt());
            phase_deg.push(-im.atan2(re).to_degrees());
            coherence.push(if f < 2.0 { 0.5 + 0.2 * f } else { 0.98 - 0.003 * (f - 40.0).max(0.0) });
        }
        FrfSeries { output: "fz_front_left".into(), input: "act_1".into(), freq_hz, magnitude, phase_deg, coherence }
    }

    #[test]
    fn frf_has_three_panels_and_labels() {
        let (_tmp, dir) = out_dir();
        let path = dir.join("frf.svg");
        let mut f = example_frf();
        f.magnitude[0] = 0.0; // skipped on the log axis
        f.magnitude[5] = -1.0;
        f.phase_deg[7] = f64::NAN;
        plot_frf(
            &path,
            "FRF — fz_front_left / act_1",
            &f.output,
            &f.input,
            &f.freq_hz,
            &f.magnitude,
            &f.phase_deg,
            &f.coherence,
        )
        .unwrap();
        let s = read_svg(&path);
        for label in ["frequency (Hz)", "magnitude", "phase (deg)", "coherence", "fz_front_left", "act_1"] {
            assert!(s.contains(label), "missing label {label}");
        }
        assert!(s.matches("<polyline").count() >= 3);
    }

    #[test]
    fn frf_empty_gives_no_data_panels() {
        let (_tmp, dir) = out_dir();
        let path = dir.join("frf_empty.svg");
        plot_frf(&path, "FRF", "y", "u", &[], &[], &[], &[]).unwrap();
        assert_eq!(read_svg(&path).matches("no data").count(), 3);
        let path = dir.join("frf_bad.svg");
        plot_frf(&path, "FRF", "y", "u", &[1.0, 2.0], &[0.0, -1.0], &[f64::NAN], &[0.5, 0.6]).unwrap();
        let s = read_svg(&path);
        assert_eq!(s.matches("no data").count(), 2, "only coherence is plottable");
    }

    #[test]
    fn drive_vs_force_has_labels() {
        let (_tmp, dir) = out_dir();
        let path = dir.join("drive_vs_force.svg");
        let (force, drive) = long_signal(20_000);
        plot_drive_vs_force(&path, "Drive vs force — act_1", "act_1", "kN", 1.0 / 512.0, &drive, &force).unwrap();
        let s = read_svg(&path);
        for label in ["act_1", "drive", "true force", "force − drive", "time (s)", "kN"] {
            assert!(s.contains(label), "missing label {label}");
        }
        assert!(has_line(&s));
        let path = dir.join("drive_empty.svg");
        plot_drive_vs_force(&path, "", "act_1", "kN", 0.0, &[], &[f64::NAN]).unwrap();
        assert!(read_svg(&path).contains("no data"));
    }

    fn latency_series() -> Vec<(String, Vec<(f64, f64)>)> {
        let dist = |scale: f64| -> Vec<(f64, f64)> {
            let mut v: Vec<(f64, f64)> = (0..=60)
                .map(|k| {
                    let p = 100.0 * (1.0 - 10f64.powf(-f64::from(k) / 12.0));
                    (p, scale * (1.0 + 0.3 * f64::from(k)).powf(1.6))
                })
                .collect();
            v.push((100.0, scale * 400.0));
            v
        };
        vec![("loop_step".to_string(), dist(8_000.0)), ("ipc_roundtrip".to_string(), dist(1_500.0))]
    }

    #[test]
    fn latency_has_percentile_ticks_and_legend() {
        let (_tmp, dir) = out_dir();
        let path = dir.join("latency.svg");
        plot_latency(&path, "Latency — loop", &latency_series()).unwrap();
        let s = read_svg(&path);
        for label in
            ["percentile", "latency (µs)", "50%", "90%", "99%", "99.9%", "99.99%", "loop_step", "ipc_roundtrip"]
        {
            assert!(s.contains(&format!(">{label}<")) || s.contains(label), "missing label {label}");
        }
        assert!(s.contains("\n99.999%\n"), "five nines in data");
        assert!(!s.contains("\n99.9999%\n"), "axis ends at the data's nines");
        assert!(has_line(&s));
    }

    #[test]
    fn latency_empty_and_bad_values() {
        let (_tmp, dir) = out_dir();
        let path = dir.join("latency_empty.svg");
        plot_latency(&path, "Latency", &[]).unwrap();
        assert!(read_svg(&path).contains("no data"));
        let path = dir.join("latency_bad.svg");
        let bad = vec![("h".to_string(), vec![(f64::NAN, 1.0), (50.0, 0.0), (150.0, 10.0), (-1.0, 5.0), (90.0, -4.0)])];
        plot_latency(&path, "Latency", &bad).unwrap();
        assert!(read_svg(&path).contains("no data"));
    }

    #[test]
    fn write_error_names_the_file() {
        let path = Path::new("/nonexistent-dir-for-rigloop-plots/x.svg");
        let err = plot_latency(path, "t", &latency_series()).unwrap_err();
        assert!(matches!(err, PlotError::Io { .. }));
        assert!(err.to_string().contains("/nonexistent-dir-for-rigloop-plots/x.svg"));
    }

    const CONV_CSV: &str = "iteration,channel,error_pct\n\
        0,fz,80.5\n0,fx,40\n1,fz,20.25\n1,fx,10\n2,fz,5\n2,fx,2.5e-1\n";

    #[test]
    fn convergence_csv_round_trips() {
        let (channels, history) = parse_convergence_csv(CONV_CSV).unwrap();
        assert_eq!(channels, vec!["fz".to_string(), "fx".to_string()]);
        assert_eq!(history, vec![(0, vec![80.5, 40.0]), (1, vec![20.25, 10.0]), (2, vec![5.0, 0.25])]);
        let text = format_convergence_csv(&channels, &history);
        assert_eq!(parse_convergence_csv(&text).unwrap(), (channels, history));
        // Missing rows become NaN; CRLF, blank lines and spaces are tolerated.
        let (ch, h) = parse_convergence_csv("iteration, channel, error_pct\r\n\r\n0,a,1\r\n1,b,2\r\n").unwrap();
        assert_eq!(ch, vec!["a", "b"]);
        assert_eq!(h[0].1[0], 1.0);
        assert!(h[0].1[1].is_nan() && h[1].1[0].is_nan());
    }

    #[test]
    fn convergence_csv_rejects_bad_lines() {
        let err = parse_convergence_csv("iteration,channel,error_pct\n0,fz,1\n1,fz,abc\n").unwrap_err();
        assert!(matches!(err, PlotError::Parse { line: 3, .. }), "{err}");
        assert!(err.to_string().starts_with("line 3:"), "{err}");
        let err = parse_convergence_csv("iteration,channel,error_pct\n-1,fz,1\n").unwrap_err();
        assert!(matches!(err, PlotError::Parse { line: 2, .. }), "{err}");
        let err = parse_convergence_csv("iteration,channel,error_pct\n0,fz\n").unwrap_err();
        assert!(matches!(err, PlotError::Parse { line: 2, .. }), "{err}");
        let err = parse_convergence_csv("iteration,channel,error_pct\n0,fz,1\n0,fz,2\n").unwrap_err();
        assert!(matches!(err, PlotError::Parse { line: 3, .. }), "{err}");
        let err = parse_convergence_csv("it,ch,err\n").unwrap_err();
        assert!(matches!(err, PlotError::Parse { line: 1, .. }), "{err}");
        assert!(parse_convergence_csv("").is_err());
    }

    #[test]
    fn frf_csv_round_trips_and_groups() {
        let text = "frequency_hz,output,input,magnitude,phase_deg,coherence\n\
            1,fz,act_1,2.5,-10,0.9\n1,fz,act_2,0.5,170,0.4\n2,fz,act_1,3,-20.5,0.95\n2,fz,act_2,0.25,160,0.5\n";
        let series = parse_frf_csv(text).unwrap();
        assert_eq!(series.len(), 2);
        assert_eq!(series[0].input, "act_1");
        assert_eq!(series[0].freq_hz, vec![1.0, 2.0]);
        assert_eq!(series[0].magnitude, vec![2.5, 3.0]);
        assert_eq!(series[0].phase_deg, vec![-10.0, -20.5]);
        assert_eq!(series[1].coherence, vec![0.4, 0.5]);
        let again = parse_frf_csv(&format_frf_csv(&series)).unwrap();
        assert_eq!(again, series);
        assert!(parse_frf_csv(FRF_CSV_HEADER).unwrap().is_empty());
    }

    #[test]
    fn frf_csv_rejects_bad_lines() {
        let text = "frequency_hz,output,input,magnitude,phase_deg,coherence\n\
            1,fz,act_1,2.5,-10,0.9\n2,fz,act_1,x,-20,0.9\n";
        let err = parse_frf_csv(text).unwrap_err();
        assert!(err.to_string().starts_with("line 3:"), "{err}");
        assert!(err.to_string().contains("magnitude"), "{err}");
        let err =
            parse_frf_csv("frequency_hz,output,input,magnitude,phase_deg,coherence\n1,fz,act_1,2.5\n").unwrap_err();
        assert!(matches!(err, PlotError::Parse { line: 2, .. }), "{err}");
        assert!(parse_frf_csv("frequency_hz,output\n").is_err());
    }
}
