//! `rigloop bench pipeline`: the real three-process pipeline (`rigloop run` children) in paced
//! mode over a sweep of sample rates and block sizes, with and without `--rt`, plus the
//! sustained throughput of the whole loop in free mode for each model preset.
//!
//! The sweep plans and formats in pure functions ([`plan`], [`point_from_summary`], [`table`],
//! [`markdown`]); [`run`] is the shell that starts one `rigloop run` per point (one at a time,
//! each with a bounded duration: a late block is still processed when it arrives, so a point
//! whose block period is too short for the machine ends after about the time the loop needs,
//! and a wall-clock limit stops it with SIGTERM beyond that), reads its summary and removes its
//! run directory. Every child cleans its own shared memory; a SIGINT/SIGTERM to the benchmark is
//! passed on to the running child, which winds down and cleans up before the benchmark exits.

use crate::error::CliError;
use rigloop_rundir::TimingStats;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The scenario the paced sweep runs: the cubic half car (2 inputs, 4 outputs), the product's
/// default scenario, with `dt`, `block` and `samples` set per point and one drive cycle.
pub const SWEEP_SCENARIO: &str = "thesis-4dof-nl";

/// The model presets of the free-mode part and the built-in scenario that runs each.
pub const FREE_PRESETS: [(&str, &str); 4] = [
    ("sdof", "thesis-1dof-nl-random"),
    ("quarter-car", "thesis-2dof-nl"),
    ("half-car", "thesis-4dof-nl"),
    ("full-car", "full-car-nl"),
];

/// What to measure (the command line of `bench pipeline`).
#[derive(Debug, Clone)]
pub struct SweepOptions {
    /// Sample rates, Hz.
    pub rates_hz: Vec<f64>,
    /// Block sizes, samples.
    pub blocks: Vec<u32>,
    /// `--rt` settings to run each point with (false, true or both).
    pub rt: Vec<bool>,
    /// Length of one play (drive cycle) of a paced point, seconds.
    pub duration_s: f64,
    /// Samples per cycle of each free-mode run (0: no free-mode part).
    pub free_samples: u64,
    /// Where the results, plots and (with `keep_runs`) the points' run directories go.
    pub out: PathBuf,
    /// Keep every point's run directory under `out/points/`.
    pub keep_runs: bool,
    /// No progress on stderr.
    pub quiet: bool,
    /// First run id (16 hex digits) of the points, for tests that check `/dev/shm`; point `i`
    /// uses `run_id + i`.
    pub run_id: Option<u64>,
}

/// One paced point of the sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// Block size, samples.
    pub block: u32,
    /// Run with `--rt`.
    pub rt: bool,
    /// Samples per play: `duration_s * rate` rounded up to whole blocks (at least two blocks).
    pub samples: u64,
}

impl Point {
    /// The block period, seconds.
    pub fn period_s(&self) -> f64 {
        f64::from(self.block) / self.rate_hz
    }

    /// A file-name-safe label, e.g. `2000hz-b8-rt`.
    pub fn label(&self) -> String {
        format!("{}hz-b{}-{}", fmt_num(self.rate_hz), self.block, if self.rt { "rt" } else { "nort" })
    }

    /// The `rigloop run` arguments of this point (without `--out`, `--json`, `--quiet`).
    pub fn run_args(&self) -> Vec<String> {
        let mut a: Vec<String> =
            ["run", "--scenario", SWEEP_SCENARIO, "--mode", "paced", "--pace", "1", "--wait", "spin"]
                .iter()
                .map(|s| s.to_string())
                .collect();
        for kv in [
            format!("dt={:?}", 1.0 / self.rate_hz),
            format!("block={}", self.block),
            format!("samples={}", self.samples),
            "iteration.max_iterations=1".to_string(),
        ] {
            a.push("--set".into());
            a.push(kv);
        }
        if self.rt {
            a.push("--rt".into());
        }
        a
    }
}

/// A number without a trailing `.0` (`2000`, `2500.5`).
fn fmt_num(x: f64) -> String {
    if x.fract() == 0.0 && x.abs() < 1e15 {
        format!("{}", x as i64)
    } else {
        format!("{x}")
    }
}

/// The paced points of `opts` in run order (rate, then block, then rt), with the samples per play.
pub fn plan(opts: &SweepOptions) -> Vec<Point> {
    let mut points = Vec::new();
    for &rate_hz in &opts.rates_hz {
        for &block in &opts.blocks {
            let per_play = (opts.duration_s * rate_hz).ceil().max(1.0) as u64;
            let b = u64::from(block);
            let samples = per_play.div_ceil(b).max(2) * b;
            for &rt in &opts.rt {
                points.push(Point { rate_hz, block, rt, samples });
            }
        }
    }
    points
}

/// Parses `--rates` (`1k,2k,5000`, Hz; a `k` suffix is kHz).
pub fn parse_rates(s: &str) -> Result<Vec<f64>, String> {
    let mut v = Vec::new();
    for item in s.split(',').map(str::trim).filter(|i| !i.is_empty()) {
        let (num, mult) = match item.strip_suffix(['k', 'K']) {
            Some(n) => (n, 1000.0),
            None => (item.strip_suffix("Hz").unwrap_or(item), 1.0),
        };
        let x: f64 = num.trim().parse().map_err(|_| format!("--rates: '{item}' is not a sample rate in Hz"))?;
        let hz = x * mult;
        if !(hz.is_finite() && hz > 0.0 && hz <= 1e6) {
            return Err(format!("--rates: '{item}' must be a rate above 0 and at most 1 MHz"));
        }
        v.push(hz);
    }
    if v.is_empty() {
        return Err("--rates: give at least one sample rate".into());
    }
    Ok(v)
}

/// Parses `--blocks` (`1,2,4,8`, samples per block, 1 to 65536).
pub fn parse_blocks(s: &str) -> Result<Vec<u32>, String> {
    let mut v = Vec::new();
    for item in s.split(',').map(str::trim).filter(|i| !i.is_empty()) {
        let b: u32 = item.parse().map_err(|_| format!("--blocks: '{item}' is not a whole number of samples"))?;
        if !(1..=65536).contains(&b) {
            return Err(format!("--blocks: '{item}' must be between 1 and 65536 samples"));
        }
        v.push(b);
    }
    if v.is_empty() {
        return Err("--blocks: give at least one block size".into());
    }
    Ok(v)
}

/// Parses `--rt` (`off`, `on` or `both`).
pub fn parse_rt(s: &str) -> Result<Vec<bool>, String> {
    match s {
        "off" => Ok(vec![false]),
        "on" => Ok(vec![true]),
        "both" => Ok(vec![false, true]),
        _ => Err(format!("--rt: '{s}' must be off, on or both")),
    }
}

/// The measured figures of one paced point.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct PointResult {
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// Block size, samples.
    pub block: u32,
    /// Block period, microseconds.
    pub period_us: f64,
    /// Run with `--rt`.
    pub rt: bool,
    /// What the kernel granted with `--rt` (the run summary's `rt` object; null without).
    pub rt_granted: serde_json::Value,
    /// Samples per play.
    pub samples: u64,
    /// `paced_lateness`: processing start minus the block's slot.
    pub lateness: Option<TimingStats>,
    /// Drive blocks not queued at their slot.
    pub deadline_misses: Option<u64>,
    /// Misses over paced blocks (0 to 1).
    pub miss_ratio: Option<f64>,
    /// `drive_latency`: estimator publish to plant receipt (includes the time a block waits
    /// in the queue ahead of its slot, up to the estimator's lead of 4 blocks).
    pub drive_latency: Option<TimingStats>,
    /// The run's campaign status (`max-iterations` normally), `timed-out` or `failed`.
    pub status: String,
    /// The run's wall time, seconds.
    pub wall_s: f64,
}

/// The measured throughput of one free-mode run.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct FreeResult {
    /// Model preset.
    pub preset: String,
    /// Built-in scenario that ran it.
    pub scenario: String,
    /// The scenario's block size, samples.
    pub block: u32,
    /// Samples per play.
    pub samples: u64,
    /// Samples the plant integrated over all plays (drive blocks times block size).
    pub samples_played: u64,
    /// The run's wall time (process start, identification, corrections, run directory and
    /// plots included), seconds.
    pub wall_s: f64,
    /// `samples_played / wall_s`: what the whole loop sustains, setup and writing included.
    pub samples_per_s: f64,
    /// `drive_latency` of the run (pure transport in free mode).
    pub drive_latency: Option<TimingStats>,
    /// The run's campaign status.
    pub status: String,
}

/// Everything `bench pipeline` measured (the `--json` object).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct SweepReport {
    /// The sweep's scenario.
    pub scenario: String,
    /// Length of one play per paced point, seconds.
    pub duration_s: f64,
    /// The paced points.
    pub points: Vec<PointResult>,
    /// The free-mode throughput per preset.
    pub free: Vec<FreeResult>,
    /// The SVG plots written.
    pub plots: Vec<String>,
    /// Where the results were written.
    pub out: String,
}

fn stats(summary: &serde_json::Value, name: &str) -> Option<TimingStats> {
    serde_json::from_value(summary.get("timing")?.get(name)?.clone()).ok()
}

/// The figures of `point` from its run's summary JSON (`status` overrides the summary's, e.g.
/// `timed-out`).
pub fn point_from_summary(point: &Point, summary: &serde_json::Value, status: Option<&str>) -> PointResult {
    let lateness = stats(summary, "paced_lateness");
    let deadline_misses = summary.get("deadline_misses").and_then(|v| v.as_u64());
    let miss_ratio = match (&lateness, deadline_misses) {
        (Some(l), Some(m)) if l.count > 0 => Some(m as f64 / l.count as f64),
        _ => None,
    };
    PointResult {
        rate_hz: point.rate_hz,
        block: point.block,
        period_us: point.period_s() * 1e6,
        rt: point.rt,
        rt_granted: summary.get("rt").cloned().unwrap_or(serde_json::Value::Null),
        samples: point.samples,
        lateness,
        deadline_misses,
        miss_ratio,
        drive_latency: stats(summary, "drive_latency"),
        status: status
            .map(str::to_string)
            .or_else(|| summary.get("status").and_then(|s| s.as_str()).map(str::to_string))
            .unwrap_or_else(|| "failed".into()),
        wall_s: summary.get("wall_s").and_then(|v| v.as_f64()).unwrap_or(f64::NAN),
    }
}

/// The throughput of a free-mode run from its summary.
pub fn free_from_summary(preset: &str, scenario: &str, samples: u64, summary: &serde_json::Value) -> FreeResult {
    let drive_latency = stats(summary, "drive_latency");
    let block = summary_block(summary);
    let blocks = drive_latency.as_ref().map_or(0, |d| d.count);
    let samples_played = blocks * u64::from(block);
    let wall_s = summary.get("wall_s").and_then(|v| v.as_f64()).unwrap_or(f64::NAN);
    FreeResult {
        preset: preset.into(),
        scenario: scenario.into(),
        block,
        samples,
        samples_played,
        wall_s,
        samples_per_s: samples_played as f64 / wall_s,
        drive_latency,
        status: summary.get("status").and_then(|s| s.as_str()).unwrap_or("failed").into(),
    }
}

/// The block size a free-mode run used (the bench reads it back from the run directory's
/// scenario before the directory goes; 0 when unknown).
fn summary_block(summary: &serde_json::Value) -> u32 {
    summary.get("block").and_then(|b| b.as_u64()).unwrap_or(0) as u32
}

fn us(ns: u64) -> String {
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

/// How long a child may take before the benchmark stops it: generous against the nominal
/// paced time (`plays` plays of `samples * dt`), so only a wedged run reaches it.
fn time_limit(play_s: f64, plays: f64) -> Duration {
    Duration::from_secs_f64(60.0 + 10.0 * plays * play_s)
}

/// Runs `rigloop ARGS --json --quiet --out DIR` and returns its summary JSON, or `None` with
/// the status when it timed out without one. Bad input in the child (exit 2) fails the sweep.
fn run_child(
    exe: &Path,
    args: &[String],
    dir: &Path,
    run_id: Option<u64>,
    limit: Duration,
) -> Result<(serde_json::Value, Option<&'static str>), CliError> {
    let mut cmd = Command::new(exe);
    cmd.args(args).args(["--json", "--quiet", "--force", "--out"]).arg(dir);
    if let Some(id) = run_id {
        cmd.args(["--run-id", &format!("{id:016x}")]);
    }
    let stdout_path = dir.with_extension("stdout.json");
    let stdout = std::fs::File::create(&stdout_path)
        .map_err(|e| CliError::runtime(format!("{}: cannot create: {e}", stdout_path.display())))?;
    let mut child = cmd
        .stdout(stdout)
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| CliError::runtime(format!("cannot start {}: {e}", exe.display())))?;
    let stderr = child.stderr.take();
    let err_reader = std::thread::spawn(move || {
        let mut s = String::new();
        if let Some(mut e) = stderr {
            let _ = std::io::Read::read_to_string(&mut e, &mut s);
        }
        s
    });
    let t0 = Instant::now();
    let mut timed_out = false;
    let mut forwarded = false;
    let status = loop {
        match child.try_wait() {
            Ok(Some(st)) => break st,
            Ok(None) => {}
            Err(e) => return Err(CliError::runtime(format!("waiting for {}: {e}", exe.display()))),
        }
        let stop = rigloop_runtime::stop::requested();
        if (stop.is_some() || (t0.elapsed() > limit && !timed_out)) && !forwarded {
            timed_out = stop.is_none();
            forwarded = true;
            // SAFETY: kill(2) on our own child's pid with a valid signal.
            unsafe {
                libc::kill(child.id() as i32, stop.unwrap_or(libc::SIGTERM));
            }
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let err_text = err_reader.join().unwrap_or_default();
    let text = std::fs::read_to_string(&stdout_path).unwrap_or_default();
    let _ = std::fs::remove_file(&stdout_path);
    if let Some(sig) = rigloop_runtime::stop::requested() {
        return Err(CliError {
            code: rigloop_runtime::stop::exit_code(sig),
            message: format!("stopped by {}", rigloop_runtime::stop::signal_name(sig)),
        });
    }
    let summary: serde_json::Value = serde_json::from_str(text.trim()).unwrap_or(serde_json::Value::Null);
    match status.code() {
        Some(0 | 1) => Ok((summary, None)),
        _ if timed_out => Ok((summary, Some("timed-out"))),
        Some(2) => {
            Err(CliError::input(format!("rigloop {} refused its input: {}", args.join(" "), last_line(&err_text))))
        }
        _ => Ok((summary, Some("failed"))),
    }
}

fn last_line(s: &str) -> &str {
    let line = s.lines().rev().find(|l| !l.trim().is_empty()).unwrap_or("(no message)");
    line.strip_prefix("rigloop: ").unwrap_or(line)
}

/// Runs the sweep and the free-mode part, writes `pipeline.json` and the plots into
/// `opts.out`, and returns the report.
pub fn run(opts: &SweepOptions) -> Result<SweepReport, CliError> {
    if !(opts.duration_s.is_finite() && opts.duration_s > 0.0 && opts.duration_s <= 3600.0) {
        return Err(CliError::input(format!("--duration-s {} must be above 0 and at most 3600", opts.duration_s)));
    }
    let exe = std::env::current_exe().map_err(|e| CliError::runtime(format!("cannot find this executable: {e}")))?;
    let points_dir = opts.out.join("points");
    std::fs::create_dir_all(&points_dir)
        .map_err(|e| CliError::runtime(format!("{}: cannot create: {e}", points_dir.display())))?;
    rigloop_runtime::stop::install();
    let plan = plan(opts);
    let mut next_id = opts.run_id;
    let mut take_id = || {
        let id = next_id;
        next_id = next_id.map(|i| i + 1);
        id
    };
    let mut points = Vec::new();
    for (i, p) in plan.iter().enumerate() {
        let dir = points_dir.join(p.label());
        let limit = time_limit(p.samples as f64 / p.rate_hz, 8.0);
        let (summary, status) = run_child(&exe, &p.run_args(), &dir, take_id(), limit)?;
        let r = point_from_summary(p, &summary, status);
        if !opts.quiet {
            let l = r.lateness.as_ref();
            eprintln!(
                "[{}/{}] {} Hz, block {}, {}: lateness p99.9 {} µs, max {} µs, {} misses ({})",
                i + 1,
                plan.len(),
                fmt_num(p.rate_hz),
                p.block,
                if p.rt { "--rt" } else { "no --rt" },
                l.map_or("-".into(), |s| us(s.p999_ns)),
                l.map_or("-".into(), |s| us(s.max_ns)),
                r.deadline_misses.map_or("-".into(), |m| m.to_string()),
                r.status
            );
        }
        points.push(r);
        if !opts.keep_runs {
            let _ = std::fs::remove_dir_all(&dir);
        }
    }
    let mut free = Vec::new();
    if opts.free_samples > 0 {
        for (preset, scenario) in FREE_PRESETS {
            let dir = points_dir.join(format!("free-{preset}"));
            let args: Vec<String> = [
                "run",
                "--scenario",
                scenario,
                "--mode",
                "free",
                "--wait",
                "spin",
                "--set",
                &format!("samples={}", opts.free_samples),
                "--set",
                "iteration.max_iterations=1",
            ]
            .iter()
            .map(|s| s.to_string())
            .collect();
            let (mut summary, status) = run_child(&exe, &args, &dir, take_id(), Duration::from_secs(600))?;
            if let (Some(obj), Some(block)) = (summary.as_object_mut(), scenario_block(&dir)) {
                obj.insert("block".into(), block.into());
            }
            let mut f = free_from_summary(preset, scenario, opts.free_samples, &summary);
            if let Some(s) = status {
                f.status = s.into();
            }
            if !opts.quiet {
                eprintln!(
                    "free {preset} ({scenario}): {} samples in {:.2} s, {:.0} samples/s",
                    f.samples_played, f.wall_s, f.samples_per_s
                );
            }
            free.push(f);
            if !opts.keep_runs {
                let _ = std::fs::remove_dir_all(&dir);
            }
        }
    }
    if !opts.keep_runs {
        let _ = std::fs::remove_dir(&points_dir);
    }
    let mut report = SweepReport {
        scenario: SWEEP_SCENARIO.into(),
        duration_s: opts.duration_s,
        points,
        free,
        plots: Vec::new(),
        out: opts.out.display().to_string(),
    };
    for rt in [false, true] {
        if !report.points.iter().any(|p| p.rt == rt) {
            continue;
        }
        let path = opts.out.join(format!("lateness-rt-{}.svg", if rt { "on" } else { "off" }));
        let title = format!(
            "Paced lateness vs block period — {SWEEP_SCENARIO}, {}",
            if rt { "with --rt" } else { "without --rt" }
        );
        rigloop_plots::plot_lateness_sweep(&path, &title, &plot_lines(&report.points, rt))
            .map_err(|e| CliError::runtime(e.to_string()))?;
        report.plots.push(path.display().to_string());
    }
    let json_path = opts.out.join("pipeline.json");
    let text = serde_json::to_string_pretty(&report).map_err(CliError::runtime)?;
    std::fs::write(&json_path, text)
        .map_err(|e| CliError::runtime(format!("{}: cannot write: {e}", json_path.display())))?;
    Ok(report)
}

/// The `block` of the scenario a run wrote into its run directory.
fn scenario_block(dir: &Path) -> Option<u64> {
    let text = std::fs::read_to_string(dir.join("scenario.toml")).ok()?;
    let v: toml::Value = toml::from_str(&text).ok()?;
    v.get("block")?.as_integer().map(|b| b as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn opts() -> SweepOptions {
        SweepOptions {
            rates_hz: vec![1000.0, 2000.0],
            blocks: vec![1, 256],
            rt: vec![false, true],
            duration_s: 1.0,
            free_samples: 0,
            out: PathBuf::from("x"),
            keep_runs: false,
            quiet: true,
            run_id: None,
        }
    }

    #[test]
    fn plan_covers_the_sweep_in_whole_blocks() {
        let p = plan(&opts());
        assert_eq!(p.len(), 8);
        assert_eq!(p[0], Point { rate_hz: 1000.0, block: 1, rt: false, samples: 1000 });
        assert_eq!(p[2].samples, 1024); // 1000 samples rounded up to 4 blocks of 256
        assert!((p[7].period_s() - 0.128).abs() < 1e-12);
        assert_eq!(p[7].label(), "2000hz-b256-rt");
        let a = p[7].run_args().join(" ");
        assert!(a.contains("--set dt=0.0005 --set block=256 --set samples=2048") && a.ends_with("--rt"), "{a}");
    }

    #[test]
    fn parsers_name_the_flag() {
        assert_eq!(parse_rates("1k, 2K,5000").unwrap(), vec![1000.0, 2000.0, 5000.0]);
        assert!(parse_rates("0").unwrap_err().contains("--rates"));
        assert!(parse_rates("fast").unwrap_err().contains("'fast'"));
        assert_eq!(parse_blocks("1,8").unwrap(), vec![1, 8]);
        assert!(parse_blocks("0").unwrap_err().contains("--blocks"));
        assert_eq!(parse_rt("both").unwrap(), vec![false, true]);
        assert!(parse_rt("maybe").is_err());
    }

    #[test]
    fn point_reads_the_summary_and_counts_misses() {
        let s = serde_json::json!({
            "status": "max-iterations", "wall_s": 2.0, "deadline_misses": 5,
            "timing": {
                "paced_lateness": {"count": 100, "p50_ns": 1000, "p99_ns": 2000, "p999_ns": 3000, "max_ns": 4000},
                "drive_latency": {"count": 100, "p50_ns": 5000, "p99_ns": 6000, "p999_ns": 7000, "max_ns": 8000}
            }
        });
        let p = plan(&opts())[0].clone();
        let r = point_from_summary(&p, &s, None);
        assert_eq!(r.deadline_misses, Some(5));
        assert_eq!(r.miss_ratio, Some(0.05));
        assert_eq!(r.lateness.as_ref().unwrap().p999_ns, 3000);
        assert_eq!(r.status, "max-iterations");
        let r = point_from_summary(&p, &serde_json::Value::Null, Some("timed-out"));
        assert_eq!((r.lateness, r.status.as_str()), (None, "timed-out"));
        let report = SweepReport {
            scenario: SWEEP_SCENARIO.into(),
            duration_s: 1.0,
            points: vec![point_from_summary(&p, &s, None)],
            free: vec![],
            plots: vec![],
            out: "x".into(),
        };
        assert!(markdown(&report).contains("| 1 | 1 | 1.000 | - | 100 | 1.00 | 2.00 | 3.00 | 4.00 | 5 (5.0 %) |"));
        assert_eq!(plot_lines(&report.points, false).len(), 2);
    }
}
