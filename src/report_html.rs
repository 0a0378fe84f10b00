//! `report.html`: one self-contained page per run directory (inline SVG and CSS only: no
//! scripts, no fonts, no network), written by `rigloop report` and after every `solo`/`run`
//! campaign. Sections: the campaign (summary.json), convergence (convergence.csv), the
//! durability table of `rigloop assess` on target.rsp vs response.rsp, per channel the PSD
//! overlay, level crossings and rainflow range histogram, and the drive against its limits
//! (drive.drv, `iteration.drive_limit` of scenario.toml). `docs/run-directory.md` documents it.

use crate::assess::{assess_histories, failure_text, Assessment};
use crate::error::CliError;
use rigloop_durability::{rainflow, range_histogram, welch_psd, AcceptanceCriteria, Bins, DEFAULT_SLOPES};
use rigloop_estimator::acceptance::AcceptancePlan;
use rigloop_formats::rpc3::read_rpc3;
use rigloop_formats::TimeHistory;
use rigloop_rundir::{RunDir, Summary};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Escapes text for HTML element content and attribute values.
pub fn esc(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

const COLORS: [&str; 8] = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#8c564b", "#e377c2"];

/// How a series is drawn.
#[derive(Clone, Copy, PartialEq)]
enum Style {
    Line,
    Dashed,
    /// Bars of this half width (x units) from the bottom of the plot, offset by the second value.
    Bars(f64, f64),
}

struct Series {
    label: String,
    color: &'static str,
    points: Vec<(f64, f64)>,
    style: Style,
}

/// A small 2-D chart rendered as an inline SVG.
struct Chart {
    title: String,
    x_label: String,
    y_label: String,
    log_x: bool,
    log_y: bool,
    series: Vec<Series>,
    /// Horizontal lines: (y, label, color).
    hlines: Vec<(f64, String, &'static str)>,
}

const W: f64 = 640.0;
const H: f64 = 300.0;
const ML: f64 = 70.0;
const MR: f64 = 16.0;
const MT: f64 = 28.0;
const MB: f64 = 62.0;

fn fmt_tick(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if !(1e-3..1e5).contains(&a) {
        format!("{v:.0e}")
    } else if a >= 100.0 {
        format!("{v:.0}")
    } else if a >= 1.0 {
        let s = format!("{v:.2}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        let s = format!("{v:.4}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

/// Ticks of [lo, hi]: decades on a log axis, 1-2-5 steps on a linear one.
fn ticks(lo: f64, hi: f64, log: bool) -> Vec<f64> {
    if log {
        let (a, b) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
        let step = ((b - a) / 8).max(1);
        return (a..=b)
            .step_by(step as usize)
            .map(|e| 10f64.powi(e))
            .filter(|&t| t >= lo * 0.999 && t <= hi * 1.001)
            .collect();
    }
    let span = hi - lo;
    let raw = span / 6.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0].iter().map(|m| m * mag).find(|s| span / s <= 7.0).unwrap_or(10.0 * mag);
    let mut t = (lo / step).ceil() * step;
    let mut out = Vec::new();
    while t <= hi + step * 1e-9 && out.len() < 20 {
        out.push(if t.abs() < step * 1e-9 { 0.0 } else { t });
        t += step;
    }
    out
}

impl Chart {
    fn new(title: impl Into<String>, x_label: impl Into<String>, y_label: impl Into<String>) -> Chart {
        Chart {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            log_x: false,
            log_y: false,
            series: Vec::new(),
            hlines: Vec::new(),
        }
    }

    fn add(&mut self, label: impl Into<String>, color: &'static str, points: Vec<(f64, f64)>, style: Style) {
        self.series.push(Series { label: label.into(), color, points, style });
    }

    fn usable(&self, x: f64, y: f64) -> bool {
        x.is_finite() && y.is_finite() && (!self.log_x || x > 0.0) && (!self.log_y || y > 0.0)
    }

    fn render(&self) -> String {
        let mut xs = (f64::INFINITY, f64::NEG_INFINITY);
        let mut ys = (f64::INFINITY, f64::NEG_INFINITY);
        for s in &self.series {
            for &(x, y) in &s.points {
                if self.usable(x, y) {
                    let (lo, hi) = match s.style {
                        Style::Bars(hw, _) => (x - hw, x + hw),
                        _ => (x, x),
                    };
                    xs = (xs.0.min(lo), xs.1.max(hi));
                    ys = (ys.0.min(y), ys.1.max(y));
                }
            }
            if matches!(s.style, Style::Bars(..)) && !self.log_y {
                ys.0 = ys.0.min(0.0);
            }
        }
        for (y, _, _) in &self.hlines {
            if y.is_finite() && (!self.log_y || *y > 0.0) {
                ys = (ys.0.min(*y), ys.1.max(*y));
            }
        }
        let mut out = String::new();
        let _ = write!(
            out,
            r##"<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {W} {H}" width="{W}" height="{H}" role="img" class="chart"><title>{}</title><rect x="0" y="0" width="{W}" height="{H}" fill="#fff"/>"##,
            esc(&self.title)
        );
        let _ = write!(
            out,
            r##"<text x="{}" y="18" text-anchor="middle" font-size="13" font-weight="bold">{}</text>"##,
            W / 2.0,
            esc(&self.title)
        );
        if !(xs.0.is_finite() && ys.0.is_finite()) {
            let _ = write!(
                out,
                r##"<text x="{}" y="{}" text-anchor="middle" font-size="12">no data</text></svg>"##,
                W / 2.0,
                H / 2.0
            );
            return out;
        }
        let pad = |(lo, hi): (f64, f64), log: bool| -> (f64, f64) {
            if log {
                if hi / lo < 10.0 {
                    (lo / 2.0, hi * 2.0)
                } else {
                    (lo / 1.2, hi * 1.2)
                }
            } else if hi - lo <= f64::EPSILON * hi.abs().max(1.0) {
                (lo - 1.0_f64.max(lo.abs() * 0.1), hi + 1.0_f64.max(hi.abs() * 0.1))
            } else {
                let m = (hi - lo) * 0.05;
                (lo - m, hi + m)
            }
        };
        let xs = if self.log_x || xs.1 <= xs.0 { pad(xs, self.log_x) } else { xs };
        let ys = pad(ys, self.log_y);
        let (pw, ph) = (W - ML - MR, H - MT - MB);
        let tx = |v: f64| if self.log_x { v.log10() } else { v };
        let ty = |v: f64| if self.log_y { v.log10() } else { v };
        let (x0, x1) = (tx(xs.0), tx(xs.1).max(tx(xs.0) + 1e-12));
        let (y0, y1) = (ty(ys.0), ty(ys.1).max(ty(ys.0) + 1e-12));
        let px = |v: f64| ML + (tx(v) - x0) / (x1 - x0) * pw;
        let py = |v: f64| MT + ph - (ty(v) - y0) / (y1 - y0) * ph;
        // Grid and ticks.
        for t in ticks(xs.0, xs.1, self.log_x) {
            let x = px(t);
            let _ = write!(
                out,
                r##"<line x1="{x:.1}" y1="{MT}" x2="{x:.1}" y2="{:.1}" stroke="#e3e3e3"/><text x="{x:.1}" y="{:.1}" text-anchor="middle" font-size="10">{}</text>"##,
                MT + ph,
                MT + ph + 13.0,
                fmt_tick(t)
            );
        }
        for t in ticks(ys.0, ys.1, self.log_y) {
            let y = py(t);
            let _ = write!(
                out,
                r##"<line x1="{ML}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="#e3e3e3"/><text x="{:.1}" y="{:.1}" text-anchor="end" font-size="10">{}</text>"##,
                ML + pw,
                ML - 4.0,
                y + 3.5,
                fmt_tick(t)
            );
        }
        let _ = write!(
            out,
            r##"<rect x="{ML}" y="{MT}" width="{pw}" height="{ph}" fill="none" stroke="#555"/><text x="{:.1}" y="{:.1}" text-anchor="middle" font-size="11">{}</text><text transform="translate(14 {:.1}) rotate(-90)" text-anchor="middle" font-size="11">{}</text>"##,
            ML + pw / 2.0,
            MT + ph + 28.0,
            esc(&self.x_label),
            MT + ph / 2.0,
            esc(&self.y_label)
        );
        out.push_str("<g>");
        for s in &self.series {
            match s.style {
                Style::Bars(hw, off) => {
                    for &(x, y) in &s.points {
                        if !self.usable(x, y) {
                            continue;
                        }
                        let base = if self.log_y { ys.0 } else { 0.0_f64.max(ys.0) };
                        let (xa, xb) = (px(x - hw + off), px(x + off + hw));
                        let (ya, yb) = (py(y), py(base));
                        let _ = write!(
                            out,
                            r##"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="{}" fill-opacity="0.75"/>"##,
                            xa.min(xb),
                            ya.min(yb),
                            (xb - xa).abs().max(0.5),
                            (yb - ya).abs(),
                            s.color
                        );
                    }
                }
                _ => {
                    let mut d = String::new();
                    let mut pen_up = true;
                    for &(x, y) in &s.points {
                        if !self.usable(x, y) {
                            pen_up = true;
                            continue;
                        }
                        let _ = write!(d, "{}{:.1},{:.1}", if pen_up { "M" } else { "L" }, px(x), py(y));
                        pen_up = false;
                    }
                    let dash = if s.style == Style::Dashed { r##" stroke-dasharray="6 4""## } else { "" };
                    let _ =
                        write!(out, r##"<path d="{d}" fill="none" stroke="{}" stroke-width="1.3"{dash}/>"##, s.color);
                }
            }
        }
        for (y, label, color) in &self.hlines {
            if !(y.is_finite() && (!self.log_y || *y > 0.0)) {
                continue;
            }
            let yy = py(*y);
            let _ = write!(
                out,
                r##"<line x1="{ML}" y1="{yy:.1}" x2="{:.1}" y2="{yy:.1}" stroke="{color}" stroke-dasharray="3 3"/><text x="{:.1}" y="{:.1}" text-anchor="end" font-size="10" fill="{color}">{}</text>"##,
                ML + pw,
                ML + pw - 4.0,
                yy - 3.0,
                esc(label)
            );
        }
        out.push_str("</g>");
        // Legend below the plot.
        let mut lx = ML;
        for s in &self.series {
            let ly = H - 12.0;
            let _ = write!(
                out,
                r##"<rect x="{lx:.1}" y="{:.1}" width="14" height="4" fill="{}"/><text x="{:.1}" y="{ly:.1}" font-size="11">{}</text>"##,
                ly - 5.0,
                s.color,
                lx + 18.0,
                esc(&s.label)
            );
            lx += 30.0 + 6.5 * s.label.chars().count() as f64;
        }
        out.push_str("</svg>");
        out
    }
}

fn decimated(dt: f64, samples: &[f64]) -> Vec<(f64, f64)> {
    rigloop_plots::decimate_min_max(samples, 600).into_iter().map(|(i, v)| (i as f64 * dt, v)).collect()
}

fn num(v: f64, digits: usize) -> String {
    if v.is_finite() {
        format!("{v:.digits$}")
    } else {
        "-".into()
    }
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map(|v| num(v, digits)).unwrap_or_else(|| "-".into())
}

/// Drive limits per input from scenario.toml's `iteration.drive_limit` (a number or a list).
fn drive_limits(dir: &Path, inputs: usize) -> Option<Vec<f64>> {
    let text = std::fs::read_to_string(RunDir::new(dir).scenario_toml()).ok()?;
    let v: toml::Value = toml::from_str(&text).ok()?;
    let l = v.get("iteration")?.get("drive_limit")?;
    let as_f = |x: &toml::Value| x.as_float().or_else(|| x.as_integer().map(|i| i as f64));
    match l {
        toml::Value::Array(a) => {
            let v: Vec<f64> = a.iter().filter_map(as_f).collect();
            match v.len() {
                1 => Some(vec![v[0]; inputs]),
                _ => Some(v),
            }
        }
        x => as_f(x).map(|f| vec![f; inputs]),
    }
}

const STYLE: &str = "body{font-family:sans-serif;margin:24px auto;max-width:1240px;color:#222;background:#fafafa}\
h1{font-size:22px}h2{font-size:18px;border-bottom:1px solid #ccc;padding-bottom:4px;margin-top:32px}h3{font-size:15px}\
table{border-collapse:collapse;margin:8px 0;background:#fff}td,th{border:1px solid #ccc;padding:3px 8px;font-size:13px}\
th{background:#eee}td.num{text-align:right;font-variant-numeric:tabular-nums}.pass{color:#176b2c;font-weight:bold}\
.fail{color:#b00020;font-weight:bold}.figs{display:flex;flex-wrap:wrap;gap:8px}.figs svg{width:calc(50% - 10px);height:auto;\
border:1px solid #ddd}.note{color:#666;font-size:13px}";

/// Writes `report.html` in `dir` from its files; returns its path.
pub fn write(dir: &Path, summary: Option<&Summary>) -> Result<PathBuf, CliError> {
    let html = render(dir, summary)?;
    let path = dir.join("report.html");
    let tmp = dir.join(".report.html.tmp");
    std::fs::write(&tmp, html).map_err(|e| CliError::runtime(format!("{}: cannot write: {e}", tmp.display())))?;
    std::fs::rename(&tmp, &path).map_err(|e| CliError::runtime(format!("{}: cannot write: {e}", path.display())))?;
    Ok(path)
}

fn load(dir: &Path, f: &str) -> Result<Option<TimeHistory>, CliError> {
    let p = dir.join(f);
    if p.is_file() {
        read_rpc3(&p).map(Some).map_err(CliError::input)
    } else {
        Ok(None)
    }
}

/// The page's HTML.
/// The run's acceptance plan from its `scenario.toml` (the `[acceptance]` criteria, or the
/// defaults), for the channels of `target`; `None` with a note when the scenario cannot be read.
fn acceptance_plan(run: &RunDir, target: &TimeHistory) -> (Option<AcceptancePlan>, Option<String>) {
    let scenario = match run.read_scenario() {
        Ok(s) => s,
        Err(e) => return (None, Some(format!("scenario.toml not read ({e}): the default damage band is used"))),
    };
    let outputs: Vec<String> = target.channels.iter().map(|c| c.name.trim().to_string()).collect();
    match AcceptancePlan::new(scenario.acceptance.as_ref(), &outputs, target.samples(), target.dt) {
        Ok(p) => (Some(p), None),
        Err(e) => (None, Some(format!("scenario.toml: {e}: the default damage band is used"))),
    }
}

/// `a` with each channel held to its own criteria of `plan` (per-channel `[acceptance]` tables).
fn with_channel_criteria(mut a: Assessment, plan: Option<&AcceptancePlan>) -> Assessment {
    let Some(plan) = plan else { return a };
    for (k, ch) in a.channels.iter_mut().enumerate() {
        if let Some(c) = plan.criteria.get(k) {
            ch.verdict = rigloop_durability::evaluate(c, &ch.figures);
        }
    }
    a.pass = a.channels.iter().all(|c| c.verdict.pass);
    a
}

pub fn render(dir: &Path, summary: Option<&Summary>) -> Result<String, CliError> {
    let run = RunDir::new(dir);
    let name = summary.map(|s| s.scenario.clone()).unwrap_or_else(|| dir.display().to_string());
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>rigloop report — {}</title><style>{STYLE}</style></head><body>\n<h1>rigloop report — {}</h1>\n",
        esc(&name),
        esc(&name)
    );

    // Campaign.
    h.push_str("<h2 id=\"campaign\">Campaign</h2>\n");
    match summary {
        Some(s) => {
            let errs: Vec<String> = s.error_pct.iter().map(|e| num(*e, 4)).collect();
            let rows = [
                ("scenario", s.scenario.clone()),
                ("status", s.status.clone()),
                (
                    "law",
                    match &s.law_ran {
                        Some(r) if *r != s.law => format!("{} (ran {r})", s.law),
                        _ => s.law.clone(),
                    },
                ),
                ("iterations", format!("{} (best {})", s.iterations, s.best_iteration)),
                ("tolerance", format!("{} % ({})", s.tolerance_pct, s.criterion)),
                (
                    "stopped by",
                    s.reason.clone().unwrap_or_else(|| match s.status.as_str() {
                        "converged" => "the tolerance".into(),
                        other => other.into(),
                    }),
                ),
                ("error per channel", format!("[{}] %", errs.join(", "))),
                ("united error", format!("{} %", num(s.united_error_pct, 4))),
                ("wall time", format!("{:.3} s, {} process(es)", s.wall_s, s.processes)),
                ("drive digest", s.drive_digest.clone()),
                ("rigloop", s.rigloop_version.clone()),
            ];
            h.push_str("<table id=\"campaign-table\">");
            for (k, v) in rows {
                let class = if k == "status" {
                    if s.converged {
                        " class=\"pass\""
                    } else {
                        " class=\"fail\""
                    }
                } else {
                    ""
                };
                let _ = write!(h, "<tr><th>{}</th><td{class}>{}</td></tr>", esc(k), esc(&v));
            }
            h.push_str("</table>\n");
            for w in &s.warnings {
                let _ = write!(h, "<p class=\"note\">warning: {}</p>", esc(w));
            }
        }
        None => h.push_str("<p class=\"note\">no summary.json in this run directory.</p>\n"),
    }

    // Convergence.
    h.push_str("<h2 id=\"convergence\">Convergence</h2>\n");
    match run.read_convergence().map_err(CliError::input)? {
        Some(table) if !table.history.is_empty() => {
            let mut c = Chart::new(format!("Error per iteration — {name}"), "iteration", "error %");
            c.log_y = true;
            for (i, ch) in table.channels.iter().enumerate() {
                let pts = table.history.iter().map(|(it, e)| (*it as f64, e.get(i).copied().unwrap_or(f64::NAN)));
                c.add(ch.clone(), COLORS[i % COLORS.len()], pts.collect(), Style::Line);
            }
            if let Some(s) = summary {
                if !s.history.is_empty() {
                    let pts = s.history.iter().map(|e| (e.iteration as f64, e.united_error_pct)).collect();
                    c.add("united", "#444", pts, Style::Dashed);
                }
                c.hlines.push((s.tolerance_pct, format!("tolerance {} %", s.tolerance_pct), "#b00020"));
            }
            let _ = writeln!(h, "<div class=\"figs\">{}</div>", c.render());
        }
        _ => h.push_str("<p class=\"note\">no convergence.csv in this run directory.</p>\n"),
    }

    // Durability.
    h.push_str("<h2 id=\"durability\">Durability: response.rsp against target.rsp</h2>\n");
    let target = load(dir, "target.rsp")?;
    let response = load(dir, "response.rsp")?;
    let mut assessment: Option<Assessment> = None;
    match (&target, &response) {
        (Some(t), Some(r)) => {
            let (plan, note) = acceptance_plan(&run, t);
            if let Some(n) = note {
                let _ = writeln!(h, "<p class=\"note\">{}</p>", esc(&n));
            }
            let (criteria, slopes, segment, range) = match &plan {
                Some(p) => (
                    p.criteria.first().cloned().unwrap_or_default(),
                    p.settings.slopes.clone(),
                    Some(p.settings.segment_len),
                    p.settings.psd_range,
                ),
                None => (AcceptanceCriteria::default(), DEFAULT_SLOPES.to_vec(), None, None),
            };
            match assess_histories(t, "target.rsp", r, "response.rsp", &criteria, &slopes, segment, range)
                .map(|a| with_channel_criteria(a, plan.as_ref()))
            {
                Ok(a) => {
                    h.push_str(&durability_table(&a));
                    assessment = Some(a);
                }
                Err(e) => {
                    let _ = writeln!(h, "<p class=\"fail\">not assessed: {}</p>", esc(&e.message));
                }
            }
        }
        _ => h.push_str("<p class=\"note\">target.rsp or response.rsp is missing: no durability figures.</p>\n"),
    }

    // Per channel figures.
    if let (Some(a), Some(t), Some(r)) = (&assessment, &target, &response) {
        h.push_str("<h2 id=\"channels\">Per channel: PSD, level crossings, rainflow ranges</h2>\n");
        for (k, ch) in a.channels.iter().enumerate() {
            let ti = t.channels.iter().position(|c| c.name.trim() == ch.name).unwrap_or(k);
            let ri = r.channels.iter().position(|c| c.name.trim() == ch.response_name).unwrap_or(k);
            let (tx, rx) = (&t.data[ti], &r.data[ri]);
            let unit = if ch.unit.is_empty() { String::new() } else { format!(" [{}]", ch.unit) };
            let _ = writeln!(h, "<h3>{}</h3><div class=\"figs\">", esc(&ch.name));
            // PSD overlay.
            let seg = a.settings.segment_len;
            if let (Ok(tp), Ok(rp)) = (welch_psd(tx, a.dt, seg), welch_psd(rx, a.dt, seg)) {
                let mut c = Chart::new(
                    format!("PSD — {}", ch.name),
                    "frequency [Hz]",
                    format!("PSD [({})²/Hz]", if ch.unit.is_empty() { "unit" } else { ch.unit.as_str() }),
                );
                c.log_y = true;
                let pts = |p: &rigloop_durability::Psd| -> Vec<(f64, f64)> {
                    p.frequencies.iter().copied().zip(p.values.iter().copied()).skip(1).collect()
                };
                c.add("target", COLORS[0], pts(&tp), Style::Line);
                c.add("response", COLORS[1], pts(&rp), Style::Dashed);
                h.push_str(&c.render());
            }
            // Level crossings: level against up-crossings.
            let f = &ch.figures;
            let mut c = Chart::new(format!("Level crossings — {}", ch.name), "up-crossings", format!("level{unit}"));
            c.log_x = true;
            let steps =
                |n: &[u64]| -> Vec<(f64, f64)> { f.levels.iter().zip(n).map(|(l, &n)| (n as f64, *l)).collect() };
            c.add("target", COLORS[0], steps(&f.target_crossings), Style::Line);
            c.add("response", COLORS[1], steps(&f.response_crossings), Style::Dashed);
            h.push_str(&c.render());
            // Rainflow range histogram on common edges.
            if let (Ok(tc), Ok(rc)) = (rainflow(tx), rainflow(rx)) {
                let max = tc.iter().chain(&rc).map(|c| c.range).fold(0.0, f64::max);
                if max > 0.0 {
                    let nb = 24;
                    let edges: Vec<f64> = (0..=nb).map(|i| max * i as f64 / nb as f64).collect();
                    let bins = Bins::Edges(edges.clone());
                    if let (Ok(th), Ok(rh)) = (range_histogram(&tc, &bins), range_histogram(&rc, &bins)) {
                        let w = max / nb as f64;
                        let mut c =
                            Chart::new(format!("Rainflow ranges — {}", ch.name), format!("range{unit}"), "cycles");
                        c.log_y = true;
                        let bars = |hg: &rigloop_durability::Histogram| -> Vec<(f64, f64)> {
                            hg.counts.iter().enumerate().map(|(i, n)| (edges[i] + w / 2.0, *n)).collect()
                        };
                        c.add("target", COLORS[0], bars(&th), Style::Bars(w * 0.22, -w * 0.22));
                        c.add("response", COLORS[1], bars(&rh), Style::Bars(w * 0.22, w * 0.22));
                        h.push_str(&c.render());
                    }
                }
            }
            h.push_str("</div>\n");
        }
    }

    // Drive against its limits.
    h.push_str("<h2 id=\"drive\">Drive against its limits</h2>\n");
    match load(dir, "drive.drv")? {
        Some(d) => {
            let limits = drive_limits(dir, d.n_channels());
            h.push_str("<div class=\"figs\">");
            for (i, ch) in d.channels.iter().enumerate() {
                let unit = if ch.unit.is_empty() { String::new() } else { format!(" [{}]", ch.unit) };
                let mut c = Chart::new(format!("Drive — {}", ch.name), "time [s]", format!("drive{unit}"));
                c.add(ch.name.clone(), COLORS[i % COLORS.len()], decimated(d.dt, &d.data[i]), Style::Line);
                let peak = d.data[i].iter().fold(0.0_f64, |m, v| m.max(v.abs()));
                if let Some(l) = limits.as_ref().and_then(|l| l.get(i)) {
                    c.hlines.push((*l, format!("limit {l}"), "#b00020"));
                    c.hlines.push((-*l, format!("-{l}"), "#b00020"));
                }
                c.hlines.push((peak, format!("peak {}", num(peak, 1)), "#555"));
                h.push_str(&c.render());
            }
            h.push_str("</div>\n");
            match &limits {
                Some(l) => {
                    let v: Vec<String> = l.iter().map(|x| x.to_string()).collect();
                    let _ = writeln!(
                        h,
                        "<p class=\"note\">drive limit (iteration.drive_limit): [{}]</p>",
                        esc(&v.join(", "))
                    );
                }
                None => h.push_str("<p class=\"note\">scenario.toml sets no iteration.drive_limit.</p>\n"),
            }
        }
        None => h.push_str("<p class=\"note\">no drive.drv in this run directory.</p>\n"),
    }
    h.push_str("<p class=\"note\">Written by rigloop report; definitions in docs/durability.md.</p>\n</body></html>\n");
    Ok(h)
}

fn durability_table(a: &Assessment) -> String {
    let mut h = String::new();
    let slopes: Vec<String> =
        a.settings.slopes.iter().map(|m| format!("<th>damage m={}</th>", esc(&m.to_string()))).collect();
    let _ = write!(
        h,
        "<table id=\"durability-table\"><thead><tr><th>channel</th><th>rms error %</th>{}<th>max |PSD error| dB</th><th>at Hz</th><th>peak ratio</th><th>crest target</th><th>crest response</th><th>correlation</th><th>verdict</th></tr></thead><tbody>",
        slopes.join("")
    );
    for c in &a.channels {
        let f = &c.figures;
        let _ = write!(
            h,
            "<tr class=\"channel-row\"><td>{}</td><td class=\"num\">{}</td>",
            esc(&c.name),
            num(f.rms_error_percent, 3)
        );
        for d in &f.damage {
            let _ = write!(h, "<td class=\"num\">{}</td>", num(d.ratio, 4));
        }
        let verdict = if c.verdict.pass {
            "<td class=\"pass\">PASS</td>".to_string()
        } else {
            let why: Vec<String> = c.verdict.failures().map(failure_text).collect();
            format!("<td class=\"fail\">FAIL: {}</td>", esc(&why.join("; ")))
        };
        let _ = write!(
            h,
            "<td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td>{verdict}</tr>",
            num(f.psd_max_abs_error_db, 2),
            num(f.psd_worst_line.frequency, 2),
            num(f.peak_ratio, 4),
            opt(f.target.crest_factor, 2),
            opt(f.response.crest_factor, 2),
            opt(f.correlation, 5)
        );
    }
    let [lo, hi] = a.criteria.damage_ratio.unwrap_or([f64::NAN, f64::NAN]);
    let _ = writeln!(
        h,
        "</tbody></table>\n<p class=\"note\">{}: damage ratio (rainflow pseudo-damage, response / target) within [{lo}, {hi}] at every slope; Welch PSD of {} samples; channels matched by {}.</p>",
        if a.pass { "PASS" } else { "FAIL" },
        a.settings.segment_len,
        esc(&a.mapped_by)
    );
    h
}
