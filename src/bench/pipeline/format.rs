//! The sweep's report as text: the plain table, the Markdown rows BENCHMARKS.md keeps and the
//! lines of the lateness plots.

use super::points::fmt_num;
use super::results::{PointResult, SweepReport};
use rigloop_rundir::TimingStats;

pub(super) fn us(ns: u64) -> String {
    let x = ns as f64 / 1000.0;
    if x >= 100.0 {
        format!("{x:.0}")
    } else if x >= 10.0 {
        format!("{x:.1}")
    } else {
        format!("{x:.2}")
    }
}

fn granted(p: &PointResult) -> String {
    let g = &p.rt_granted;
    if !p.rt {
        return "-".into();
    }
    let mut parts = Vec::new();
    if g["mlockall"].as_bool() == Some(true) {
        parts.push("mlockall".to_string());
    }
    match g["priority"].as_i64() {
        Some(pr) if g["sched_fifo"].as_bool() == Some(true) => parts.push(format!("FIFO {pr}")),
        _ => parts.push("no FIFO".into()),
    }
    parts.join("+")
}

/// A point's `scheduling` in one line (how the loops waited, what each process was granted,
/// the real-time bandwidth); `scheduling not reported` when the run left none.
pub(super) fn scheduling_line(v: &serde_json::Value) -> String {
    match serde_json::from_value::<rigloop_rundir::SchedulingSummary>(v.clone()) {
        Ok(s) => s.text().replace('\n', "; "),
        Err(_) => "scheduling not reported".into(),
    }
}

/// The distinct scheduling lines of the points of one `--rt` setting, in run order.
fn scheduling_lines(r: &SweepReport, rt: bool) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    for p in r.points.iter().filter(|p| p.rt == rt) {
        let l = scheduling_line(&p.scheduling);
        if !lines.contains(&l) {
            lines.push(l);
        }
    }
    lines
}

/// The scheduling notes under the tables: per `--rt` setting, how the points waited and ran.
fn scheduling_notes(r: &SweepReport, bullet: &str) -> String {
    let mut out = String::new();
    for rt in [false, true] {
        for l in scheduling_lines(r, rt) {
            out += &format!("{bullet}{}: {l}\n", if rt { "with --rt" } else { "without --rt" });
        }
    }
    out
}

fn cells(p: &PointResult) -> Vec<String> {
    let l = p.lateness.as_ref();
    let f = |g: fn(&TimingStats) -> u64| l.map_or("-".into(), |s| us(g(s)));
    vec![
        fmt_num(p.rate_hz / 1000.0),
        p.block.to_string(),
        format!("{:.3}", p.period_us / 1000.0),
        granted(p),
        l.map_or("-".into(), |s| s.count.to_string()),
        f(|s| s.p50_ns),
        f(|s| s.p99_ns),
        f(|s| s.p999_ns),
        f(|s| s.max_ns),
        match (p.deadline_misses, p.miss_ratio) {
            (Some(m), Some(r)) => format!("{m} ({:.1} %)", r * 100.0),
            (Some(m), None) => m.to_string(),
            _ => "-".into(),
        },
        p.drive_latency.as_ref().map_or("-".into(), |d| format!("{:.3}", d.p50_ns as f64 / 1e6)),
        p.status.clone(),
    ]
}

const HEAD: [&str; 12] = [
    "kHz",
    "block",
    "period ms",
    "rt",
    "blocks",
    "late p50 µs",
    "p99 µs",
    "p99.9 µs",
    "max µs",
    "misses",
    "drive lat. p50 ms",
    "status",
];

/// The plain-text table of a report (paced points, then the free-mode rows).
pub fn table(r: &SweepReport) -> String {
    let mut rows: Vec<Vec<String>> = vec![HEAD.iter().map(|s| s.to_string()).collect()];
    rows.extend(r.points.iter().map(cells));
    let widths: Vec<usize> =
        (0..HEAD.len()).map(|c| rows.iter().map(|row| row[c].chars().count()).max().unwrap_or(0)).collect();
    let mut out = format!("paced sweep: {} (one drive cycle, {} s per play)\n", r.scenario, r.duration_s);
    for row in &rows {
        let line: Vec<String> = row.iter().zip(&widths).map(|(c, w)| format!("{c:>w$}", w = *w)).collect();
        out += line.join("  ").trim_end();
        out += "\n";
    }
    out += &scheduling_notes(r, "");
    if !r.free.is_empty() {
        out += "\nfree mode (whole run: start, identification, cycles, run directory):\n";
        out += "preset       scenario                block  samples played   wall s   samples/s  status\n";
        for f in &r.free {
            out += &format!(
                "{:<12} {:<22} {:>6} {:>15} {:>8.2} {:>11.0}  {}\n",
                f.preset, f.scenario, f.block, f.samples_played, f.wall_s, f.samples_per_s, f.status
            );
        }
    }
    out
}

/// Markdown tables of a report (the rows BENCHMARKS.md keeps).
pub fn markdown(r: &SweepReport) -> String {
    let mut out = format!("| {} |\n|{}\n", HEAD.join(" | "), " --- |".repeat(HEAD.len()));
    for p in &r.points {
        out += &format!("| {} |\n", cells(p).join(" | "));
    }
    let notes = scheduling_notes(r, "- ");
    if !notes.is_empty() {
        out += "\n";
        out += &notes;
    }
    if !r.free.is_empty() {
        out += "\n| preset | scenario | block | samples played | wall s | samples/s |\n| --- | --- | --- | --- | --- | --- |\n";
        for f in &r.free {
            out += &format!(
                "| {} | {} | {} | {} | {:.2} | {:.0} |\n",
                f.preset, f.scenario, f.block, f.samples_played, f.wall_s, f.samples_per_s
            );
        }
    }
    out
}

/// The plot lines of one `--rt` setting: per rate, p50 (dashed) and p99.9 (solid) lateness
/// against block period in ms.
pub fn plot_lines(points: &[PointResult], rt: bool) -> Vec<(usize, rigloop_plots::SweepLine)> {
    let mut rates: Vec<f64> = Vec::new();
    for p in points.iter().filter(|p| p.rt == rt) {
        if !rates.contains(&p.rate_hz) {
            rates.push(p.rate_hz);
        }
    }
    let mut lines = Vec::new();
    for (i, &rate) in rates.iter().enumerate() {
        let of = |g: fn(&TimingStats) -> u64| -> Vec<(f64, f64)> {
            points
                .iter()
                .filter(|p| p.rt == rt && p.rate_hz == rate)
                .filter_map(|p| p.lateness.as_ref().map(|l| (p.period_us / 1000.0, g(l) as f64)))
                .collect()
        };
        let khz = fmt_num(rate / 1000.0);
        lines.push((i, (format!("{khz} kHz p99.9"), of(|s| s.p999_ns), false)));
        lines.push((i, (format!("{khz} kHz p50"), of(|s| s.p50_ns), true)));
    }
    lines
}
