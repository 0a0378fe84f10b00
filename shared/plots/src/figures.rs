//! The figures of `rigloop report` (and `compare`, `soak`), each a pure function from in-memory
//! data to one SVG file.

use std::path::Path;

use plotters::style::BLACK;

use crate::axis::{fmt_tick, AxisKind};
use crate::decimate::{decimate_min_max, DECIMATION_BUCKETS};
use crate::panel::{
    draw_panel, draw_panel_with_x, draw_signal_pair, shared_x_range, HLine, Line, PairLabels, Panel, SignalPair,
};
use crate::render::{render, PlotError};
use crate::style::{DARK_RED, PALETTE};

/// Size in pixels of single-panel plots (convergence, latency).
pub const DEFAULT_SIZE: (u32, u32) = (1000, 700);
/// Size in pixels of the two-panel signal plots (overlay, drive vs force).
pub const TALL_SIZE: (u32, u32) = (1000, 900);
/// Size in pixels of the three-panel FRF plot.
pub const FRF_SIZE: (u32, u32) = (1000, 1100);

/// Per-iteration errors `(iteration, error_pct per channel)`: the history that
/// [`plot_convergence`] draws, named for the code that builds it (e.g. from a convergence CSV).
pub type ConvergenceHistory = Vec<(u32, Vec<f64>)>;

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
    render_error_panel(path, title, lines, tolerance_pct, "iteration", "error %")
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
    let pair = SignalPair { name: channel, unit, dt, a: target, b: response, labels: &OVERLAY };
    render(path, TALL_SIZE, title, |area| draw_signal_pair(area, &pair))
}

/// The labels of [`plot_overlay`].
const OVERLAY: PairLabels = PairLabels { a: "target", b: "response", diff: "target − response", a_minus_b: true };

/// Plots a frequency response function in three stacked panels sharing the
/// frequency axis: magnitude (log y), phase (degrees) and coherence (0..1), which is
/// what one inspects before trusting an FRF inverse.
///
/// The three value slices are paired with `freq_hz` index by index; extra values in
/// any of them are ignored. Non-positive magnitudes are skipped on the log axis.
// Plain slices (as an FRF table stores them) keep the call free of wrapper types.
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
    let pair = SignalPair { name: input, unit, dt, a: drive, b: force, labels: &DRIVE_VS_FORCE };
    render(path, TALL_SIZE, title, |area| draw_signal_pair(area, &pair))
}

/// The labels of [`plot_drive_vs_force`].
const DRIVE_VS_FORCE: PairLabels =
    PairLabels { a: "drive", b: "true force", diff: "force − drive", a_minus_b: false };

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

/// One line of [`plot_lateness_sweep`]: a name (e.g. `2 kHz p99.9`), its points
/// `(block period in ms, lateness in ns)`, and whether it is drawn dashed.
pub type SweepLine = (String, Vec<(f64, f64)>, bool);

/// Plots paced lateness against block period (`rigloop bench pipeline`), both axes log10, so a
/// reader sees at which block period each sample rate's tail falls below a budget. `group`
/// decides the colour of each line (lines of one sample rate share it; a dashed line is the
/// median, a solid one a tail percentile).
///
/// Non-finite and non-positive points are skipped.
pub fn plot_lateness_sweep(path: &Path, title: &str, lines: &[(usize, SweepLine)]) -> Result<(), PlotError> {
    let lines = lines
        .iter()
        .map(|(group, (name, pts, dashed))| {
            let mut pts: Vec<(f64, f64)> = pts.iter().map(|&(ms, ns)| (ms, ns / 1000.0)).collect();
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            let line = Line::new(Some(name.clone()), PALETTE[group % PALETTE.len()], pts).with_markers();
            Line { dashed: *dashed, width: if *dashed { 1 } else { 2 }, ..line }
        })
        .collect();
    let panel = Panel {
        caption: String::new(),
        x_desc: "block period (ms)".into(),
        y_desc: "paced lateness (µs)".into(),
        x_kind: AxisKind::Log10,
        y_kind: AxisKind::Log10,
        x_min_step: 0.0,
        y_fixed: None,
        lines,
        hlines: Vec::new(),
    };
    render(path, DEFAULT_SIZE, title, |area| draw_panel(area, &panel))
}

/// Plots the criterion error against drive cycle for several correction laws on one case
/// (`rigloop compare`), one line per law, log-scale y axis, the tolerance as a horizontal line.
///
/// Each series is `(law, [(cycle, error_pct)])`; non-finite and non-positive errors are skipped.
pub fn plot_law_comparison(
    path: &Path,
    title: &str,
    series: &[(String, Vec<(u32, f64)>)],
    tolerance_pct: f64,
) -> Result<(), PlotError> {
    let lines = series
        .iter()
        .enumerate()
        .map(|(i, (name, pts))| {
            let pts = pts.iter().map(|&(it, e)| (f64::from(it), e)).collect();
            Line { width: 2, ..Line::new(Some(name.clone()), PALETTE[i % PALETTE.len()], pts).with_markers() }
        })
        .collect();
    render_error_panel(path, title, lines, tolerance_pct, "drive cycle", "criterion error %")
}

/// Draws error-per-cycle `lines` on a log axis with the tolerance as a labelled horizontal line
/// (none when the tolerance is not a positive number): the panel both convergence figures share.
fn render_error_panel(
    path: &Path,
    title: &str,
    lines: Vec<Line>,
    tolerance_pct: f64,
    x_desc: &str,
    y_desc: &str,
) -> Result<(), PlotError> {
    let hlines = if tolerance_pct.is_finite() && tolerance_pct > 0.0 {
        vec![HLine { y: tolerance_pct, label: format!("tolerance {}%", fmt_tick(tolerance_pct)), color: DARK_RED }]
    } else {
        Vec::new()
    };
    let panel = Panel {
        caption: String::new(),
        x_desc: x_desc.into(),
        y_desc: y_desc.into(),
        x_kind: AxisKind::Linear,
        y_kind: AxisKind::Log10,
        x_min_step: 1.0,
        y_fixed: None,
        lines,
        hlines,
    };
    render(path, DEFAULT_SIZE, title, |area| draw_panel(area, &panel))
}

/// Time series of `(x, y)` points, one per named line (what [`plot_soak`] draws).
pub type NamedSeries = Vec<(String, Vec<(f64, f64)>)>;

/// Plots a soak (`rigloop soak`) in two panels sharing the time axis (minutes since the start):
/// resident memory per process in MiB (top), so growth shows as a rising line, and drive latency
/// percentiles per campaign in µs on a log axis (bottom).
///
/// `memory` is `(process, [(minutes, MiB)])`, `latency` is `(percentile name, [(minutes, ns)])`.
/// Long series are decimated with [`decimate_min_max`] (peaks kept); non-finite points and, on
/// the log axis, non-positive ones are skipped.
pub fn plot_soak(
    path: &Path,
    title: &str,
    memory: &[(String, Vec<(f64, f64)>)],
    latency: &[(String, Vec<(f64, f64)>)],
) -> Result<(), PlotError> {
    let thin = |pts: &[(f64, f64)]| -> Vec<(f64, f64)> {
        if pts.len() <= 2 * DECIMATION_BUCKETS {
            return pts.to_vec();
        }
        let ys: Vec<f64> = pts.iter().map(|p| p.1).collect();
        decimate_min_max(&ys, DECIMATION_BUCKETS).into_iter().map(|(i, y)| (pts[i].0, y)).collect()
    };
    let lines = |series: &[(String, Vec<(f64, f64)>)], scale: f64, markers: bool| -> Vec<Line> {
        series
            .iter()
            .enumerate()
            .map(|(i, (name, pts))| {
                let pts: Vec<(f64, f64)> = pts.iter().map(|&(x, y)| (x, y * scale)).collect();
                let line = Line { width: 2, ..Line::new(Some(name.clone()), PALETTE[i % PALETTE.len()], thin(&pts)) };
                if markers && pts.len() <= 200 {
                    line.with_markers()
                } else {
                    line
                }
            })
            .collect()
    };
    let mem = Panel {
        caption: "resident memory per process".into(),
        x_desc: String::new(),
        y_desc: "resident memory (MiB)".into(),
        x_kind: AxisKind::Linear,
        y_kind: AxisKind::Linear,
        x_min_step: 0.0,
        y_fixed: None,
        lines: lines(memory, 1.0, false),
        hlines: Vec::new(),
    };
    let lat = Panel {
        caption: "drive latency per campaign".into(),
        x_desc: "time since the start of the soak (min)".into(),
        y_desc: "drive latency (µs)".into(),
        y_kind: AxisKind::Log10,
        lines: lines(latency, 1e-3, true),
        ..mem.clone()
    };
    let x_range = shared_x_range(&[&mem, &lat]);
    render(path, TALL_SIZE, title, |area| {
        let h = area.dim_in_pixel().1 as f64;
        let (top, bottom) = area.split_vertically((h * 0.5) as i32);
        draw_panel_with_x(&top, &mem, x_range)?;
        draw_panel_with_x(&bottom, &lat, x_range)
    })
}
