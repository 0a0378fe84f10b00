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

mod format;
mod points;
mod results;

pub use format::{markdown, plot_lines, table};
pub use points::{parse_blocks, parse_rates, parse_rt, plan, Point, SweepOptions, FREE_PRESETS, SWEEP_SCENARIO};
pub use results::{free_from_summary, point_from_summary, FreeResult, PointResult, SweepReport};

use format::{scheduling_line, us};
use points::fmt_num;

use crate::error::CliError;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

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
        return Err(CliError::new(
            rigloop_runtime::stop::exit_code(sig),
            format!("stopped by {}", rigloop_runtime::stop::signal_name(sig)),
        ));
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
        let mut r = point_from_summary(p, &summary, status);
        if let Some(s) = std::fs::read_to_string(dir.join("scheduling.json"))
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        {
            r.scheduling = s;
        }
        if !opts.quiet {
            let l = r.lateness.as_ref();
            eprintln!(
                "[{}/{}] {} Hz, block {}, {}: lateness p99.9 {} µs, max {} µs, {} misses ({}); {}",
                i + 1,
                plan.len(),
                fmt_num(p.rate_hz),
                p.block,
                if p.rt { "--rt" } else { "no --rt" },
                l.map_or("-".into(), |s| us(s.p999_ns)),
                l.map_or("-".into(), |s| us(s.max_ns)),
                r.deadline_misses.map_or("-".into(), |m| m.to_string()),
                r.status,
                scheduling_line(&r.scheduling)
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
    use std::path::PathBuf;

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
