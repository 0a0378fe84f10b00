//! `rigloop report RUN_DIR`: (re)draws a run directory's plots from its files alone, and its
//! self-contained `report.html` (`crate::report_html`).

use crate::error::CliError;
use rigloop_formats::rpc3::read_rpc3;
use rigloop_formats::TimeHistory;
use rigloop_plots as plots;
use rigloop_rundir::{RunDir, Summary};
use std::path::{Path, PathBuf};

fn plot_err(e: plots::PlotError) -> CliError {
    CliError::runtime(e)
}

/// A figure of two signals of one channel (`plots::plot_overlay`, `plots::plot_drive_vs_force`):
/// path, title, channel, unit, dt, the first signal and the second.
type PairPlot = fn(&Path, &str, &str, &str, f64, &[f64], &[f64]) -> Result<(), plots::PlotError>;

/// File-name-safe form of a channel name.
fn safe(name: &str) -> String {
    name.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect()
}

/// Draws the plots after a campaign; a failure only warns, since the results are already written.
pub fn render_or_warn(dir: &Path) {
    if let Err(e) = render(dir) {
        eprintln!("warning: plots not drawn: {e}");
    }
}

/// Draws every plot the run directory's files allow; returns the files written.
pub fn render(dir: &Path) -> Result<Vec<PathBuf>, CliError> {
    if !dir.is_dir() {
        return Err(CliError::input(format!("{}: not a run directory", dir.display())));
    }
    let run = RunDir::new(dir);
    let inputs = [run.summary_json(), run.convergence_csv(), run.frf_csv(), run.target_rsp(), run.response_rsp()];
    if !inputs.iter().any(|p| p.is_file()) {
        return Err(CliError::input(format!(
            "{}: not a run directory (it holds none of summary.json, convergence.csv, frf.csv, target.rsp, response.rsp)",
            dir.display()
        )));
    }
    let summary: Option<Summary> = run.read_summary().map_err(CliError::input)?;
    let name = summary.as_ref().map(|s| s.scenario.clone()).unwrap_or_else(|| dir.display().to_string());
    let plots_dir = dir.join("plots");
    std::fs::create_dir_all(&plots_dir)
        .map_err(|e| CliError::runtime(format!("{}: cannot create: {e}", plots_dir.display())))?;
    let mut written = Vec::new();

    if let Some(table) = run.read_convergence().map_err(CliError::input)? {
        let (channels, history) = (table.channels, table.history);
        let united: Vec<(u32, f64)> = summary
            .as_ref()
            .map(|s| s.history.iter().map(|h| (h.iteration, h.united_error_pct)).collect())
            .unwrap_or_default();
        let tol = summary.as_ref().map(|s| s.tolerance_pct).unwrap_or(f64::NAN);
        let p = plots_dir.join("convergence.svg");
        plots::plot_convergence(&p, &format!("Convergence — {name}"), &channels, &history, &united, tol)
            .map_err(plot_err)?;
        written.push(p);
    }

    let load = |f: &str| -> Result<Option<TimeHistory>, CliError> {
        let p = dir.join(f);
        if p.exists() {
            read_rpc3(&p).map(Some).map_err(CliError::input)
        } else {
            Ok(None)
        }
    };
    let pairs: [(&str, &str, &str, &str, PairPlot); 2] = [
        ("target.rsp", "response.rsp", "overlay", "Target and final response", plots::plot_overlay),
        ("drive.drv", "force.drv", "drive_vs_force", "Final drive and true force", plots::plot_drive_vs_force),
    ];
    for (first, second, file, title, draw) in pairs {
        let (Some(a), Some(b)) = (load(first)?, load(second)?) else { continue };
        // channel by channel, as far as the second file has channels
        for (c, ch) in a.channels.iter().enumerate().take(b.data.len()) {
            let p = plots_dir.join(format!("{file}_{}.svg", safe(&ch.name)));
            draw(&p, &format!("{title} — {name}"), &ch.name, &ch.unit, a.dt, &a.data[c], &b.data[c])
                .map_err(plot_err)?;
            written.push(p);
        }
    }

    if let Some(table) = run.read_frf_full().map_err(CliError::input)? {
        for s in table.series {
            let p = plots_dir.join(format!("frf_{}_{}.svg", safe(&s.output), safe(&s.input)));
            plots::plot_frf(
                &p,
                &format!("FRF {} / {} — {name}", s.output, s.input),
                &s.output,
                &s.input,
                &s.freq_hz,
                &s.magnitude,
                &s.phase_deg,
                &s.coherence,
            )
            .map_err(plot_err)?;
            written.push(p);
        }
    }

    let latency = latency_series(dir, summary.as_ref());
    if !latency.is_empty() {
        let p = plots_dir.join("latency.svg");
        plots::plot_latency(&p, &format!("Latency percentiles — {name}"), &latency).map_err(plot_err)?;
        written.push(p);
    }
    written.push(crate::report_html::write(dir, summary.as_ref())?);
    Ok(written)
}

/// Percentile distributions: from the recorder's `*.hgrm` percentile files when present, else
/// the summary's p50/p99/p99.9/max.
fn latency_series(dir: &Path, summary: Option<&Summary>) -> Vec<(String, Vec<(f64, f64)>)> {
    let mut out = Vec::new();
    let hist_dir = dir.join("histograms");
    if let Ok(entries) = std::fs::read_dir(&hist_dir) {
        let mut files: Vec<PathBuf> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e == "hgrm"))
            .collect();
        files.sort();
        for f in files {
            if let Ok(text) = std::fs::read_to_string(&f) {
                let pts = parse_hgrm(&text);
                if !pts.is_empty() {
                    out.push((f.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default(), pts));
                }
            }
        }
    }
    if out.is_empty() {
        if let Some(t) = summary.and_then(|s| s.timing.as_ref()) {
            for (name, st) in t {
                if st.count > 0 {
                    out.push((
                        name.clone(),
                        vec![
                            (50.0, st.p50_ns as f64),
                            (99.0, st.p99_ns as f64),
                            (99.9, st.p999_ns as f64),
                            (100.0, st.max_ns as f64),
                        ],
                    ));
                }
            }
        }
    }
    out
}

/// Reads HdrHistogram's percentile-distribution text (`Value Percentile TotalCount 1/(1-P)`),
/// values in ns.
pub fn parse_hgrm(text: &str) -> Vec<(f64, f64)> {
    text.lines()
        .filter_map(|l| {
            let mut it = l.split_whitespace();
            let v: f64 = it.next()?.parse().ok()?;
            let p: f64 = it.next()?.parse().ok()?;
            (p.is_finite() && (0.0..=1.0).contains(&p)).then_some((p * 100.0, v))
        })
        .collect()
}
