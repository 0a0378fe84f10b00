//! `rigloop soak`: campaigns back to back for a given time, each a child `rigloop run --json`
//! of this executable, checked and measured (`docs/reliability.md#soak`).
//!
//! Before the first campaign, every scenario's fault-free drive digest is computed once with
//! `rigloop solo`. Then campaigns are started (K at once with `--parallel`) until the duration
//! is over, cycling through the scenarios, each in its own process group with its own run id
//! (so its shared-memory files are known) and its own run directory under the soak directory.
//! With `--inject-random SEED` each campaign gets a seeded random fault schedule passed as
//! `--inject` arguments ([`plan::fault_schedule`]). Every 100 ms the soak samples the resident
//! memory and open files of itself, of every running `rigloop run` and of its pipeline
//! processes. When a campaign ends its digest is checked, its faults, lost blocks, deadline
//! misses and drive latency are taken from its summary, and `/dev/shm` and the iceoryx2 base
//! directory are searched for anything of its run id left behind. The report is `soak.json`,
//! `soak.csv` (samples), `campaigns.csv` (one row per campaign) and `soak.svg`.
//!
//! Memory is constant however long the soak runs: samples and campaign rows are streamed to
//! their CSV files, slopes are accumulated as sums ([`stats::Regression`]) and the drive latency
//! of all campaigns is one fixed-size histogram.

pub mod plan;
pub mod procfs;
pub mod stats;

use crate::error::CliError;
use plan::Fault;
use serde_json::{json, Value};
use stats::{Latency, Regression};
use std::collections::BTreeMap;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// The scenario a soak runs when none is given: a quick one, so an hour holds many campaigns.
pub const DEFAULT_SCENARIO: &str = "thesis-2dof-nl";
/// How often processes are sampled.
pub const SAMPLE_PERIOD: Duration = Duration::from_millis(100);
/// How often a progress line is printed on stderr.
const PROGRESS_PERIOD: Duration = Duration::from_secs(10);
/// How long a campaign asked to stop (a signal, its timeout) may take before its process group
/// is killed.
const STOP_GRACE: Duration = Duration::from_secs(30);
/// At most this many failed campaigns are described in `soak.json` `failures` (all are counted
/// and listed in `campaigns.csv`), so the report stays small whatever goes wrong.
const MAX_FAILURES_LISTED: usize = 100;
/// The process names reported, in report order: the soak itself, each campaign's supervisor
/// (`rigloop run`) and its pipeline processes.
pub const PROCESS_NAMES: [&str; 5] = ["soak", "supervisor", "rigloop-plant", "rigloop-estimator", "rigloop-recorder"];

/// Options of `rigloop soak`.
#[derive(Debug, Clone, clap::Args)]
pub struct SoakArgs {
    /// How long to start campaigns for, e.g. 90s, 10m, 1h, 1h30m (campaigns still running at the
    /// end are finished).
    #[arg(long, value_name = "D")]
    pub duration: String,
    /// A built-in scenario to run (repeatable; campaigns cycle through them). Default
    /// thesis-2dof-nl.
    #[arg(long = "scenario", value_name = "NAME")]
    pub scenarios: Vec<String>,
    /// Inject 0-2 random faults per campaign (SIGKILL or SIGSTOP of plant, estimator or recorder
    /// at a random cycle and block), drawn reproducibly from SEED and passed as `run --inject`.
    #[arg(long, value_name = "SEED")]
    pub inject_random: Option<u64>,
    /// Campaigns running at once (use --wait event beyond one on a small machine).
    #[arg(long, value_name = "K", default_value_t = 1)]
    pub parallel: u32,
    /// Print the report (soak.json) as one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
    /// The soak directory (default runs/soak-<UTC timestamp>); must be absent or empty.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Passed to every `rigloop run`: free or paced.
    #[arg(long, default_value = "free", value_parser = ["free", "paced"])]
    pub mode: String,
    /// Passed to every `rigloop run` with --mode paced: multiple of real time.
    #[arg(long, value_name = "X")]
    pub pace: Option<f64>,
    /// Passed to every `rigloop run`: spin or event.
    #[arg(long, default_value = "spin", value_parser = ["spin", "event"])]
    pub wait: String,
    /// Keep the run directories of successful campaigns. By default a successful campaign's
    /// directory is deleted once its figures are taken, so a long soak does not fill the disk;
    /// failed campaigns are always kept (with their stdout and stderr).
    #[arg(long)]
    pub keep_runs: bool,
    /// A campaign still running after this many seconds is stopped (SIGTERM, then SIGKILL of its
    /// process group 30 s later) and counted as failed.
    #[arg(long, value_name = "SECONDS", default_value_t = 600)]
    pub campaign_timeout: u64,
    /// No progress lines on stderr.
    #[arg(long)]
    pub quiet: bool,
    /// Tests and diagnostics: pass ARG to every `rigloop run` as well (repeatable, in order),
    /// e.g. `--run-arg=--test-skip-sequence --run-arg=5` to make every campaign lose a block.
    #[arg(long, hide = true, value_name = "ARG", allow_hyphen_values = true)]
    pub run_arg: Vec<String>,
}

/// A scenario of the soak and its fault-free reference.
#[derive(Debug, Clone)]
struct Reference {
    name: String,
    digest: String,
    iterations: u32,
    blocks_per_cycle: u32,
}

/// The highest `VmHWM` and open-file count of one process name within a campaign.
#[derive(Debug, Clone, Copy, Default)]
struct Peak {
    hwm_kib: u64,
    open_files: u64,
}

/// A campaign that is running.
struct Running {
    index: u64,
    scenario: usize,
    run_id: u64,
    child: Child,
    start_s: f64,
    started: Instant,
    run_dir: PathBuf,
    stdout: PathBuf,
    stderr: PathBuf,
    faults: Vec<Fault>,
    peaks: BTreeMap<&'static str, Peak>,
    /// When it was asked to stop (signal forwarded or timed out), and whether by its timeout.
    stop_sent: Option<(Instant, bool)>,
    killed: bool,
}

/// Per process name: the slopes and extremes over the soak.
#[derive(Debug, Clone, Default)]
struct ProcessFigures {
    rss: Regression,
    open_files: Regression,
    peak_rss_kib: u64,
    max_open_files: u64,
}

/// How a campaign ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Outcome {
    Ok,
    Failed,
    Interrupted,
}

impl Outcome {
    fn as_str(self) -> &'static str {
        match self {
            Outcome::Ok => "ok",
            Outcome::Failed => "failed",
            Outcome::Interrupted => "interrupted",
        }
    }
}

/// The soak's running totals (what `soak.json` reports).
#[derive(Default)]
struct Totals {
    campaigns: u64,
    failed: u64,
    interrupted: u64,
    faults_scheduled: u64,
    faults_injected: u64,
    faults_recovered: u64,
    lost_blocks: u64,
    deadline_misses: u64,
    leaked_files: u64,
    digest_mismatches: u64,
    detect_ms_max: Option<f64>,
    failures: Vec<Value>,
}

/// Runs `rigloop soak`; returns the exit code (0 passed, 1 a check failed, 130/143 interrupted).
pub fn soak(args: &SoakArgs) -> Result<u8, CliError> {
    let duration = plan::parse_duration(&args.duration).map_err(CliError::input)?;
    if args.parallel == 0 {
        return Err(CliError::input("--parallel 0 is not a number of campaigns: give 1 or more"));
    }
    if let Some(p) = args.pace {
        if !(p.is_finite() && p > 0.0) {
            return Err(CliError::input(format!("--pace {p} is not a positive number")));
        }
    }
    if args.campaign_timeout == 0 {
        return Err(CliError::input("--campaign-timeout 0 is not a number of seconds: give 1 or more"));
    }
    let names: Vec<String> =
        if args.scenarios.is_empty() { vec![DEFAULT_SCENARIO.to_string()] } else { args.scenarios.clone() };
    for n in &names {
        if rigloop_scenario::builtin::builtin(n).is_none() {
            return Err(CliError::input(format!(
                "--scenario {n}: no built-in scenario of that name (rigloop scenarios lists them)"
            )));
        }
    }
    let exe =
        std::env::current_exe().map_err(|e| CliError::runtime(format!("cannot find the rigloop executable: {e}")))?;
    let dir = soak_dir(args.out.as_deref())?;
    let campaigns_dir = dir.join("campaigns");
    std::fs::create_dir_all(&campaigns_dir)
        .map_err(|e| CliError::runtime(format!("{}: cannot create: {e}", campaigns_dir.display())))?;
    rigloop_runtime::stop::install();
    let t0 = Instant::now();
    let started_utc = utc_stamp(true);
    let say = |msg: &str| {
        if !args.quiet {
            eprintln!("soak: {msg}");
        }
    };

    // Fault-free digests, once per scenario.
    let mut refs = Vec::new();
    for n in &names {
        if refs.iter().any(|r: &Reference| &r.name == n) {
            continue;
        }
        say(&format!("fault-free reference of {n} (rigloop solo)"));
        let r = reference(&exe, n, &dir.join("reference").join(n));
        if let Some(sig) = rigloop_runtime::stop::requested() {
            // a terminal's Ctrl-C also reached the reference run: stop here, nothing to report
            return Err(CliError {
                code: rigloop_runtime::stop::exit_code(sig),
                message: format!(
                    "the soak was interrupted by {} while computing the fault-free references; no campaign ran",
                    rigloop_runtime::stop::signal_name(sig)
                ),
            });
        }
        refs.push(r?);
    }
    let scenario_of: Vec<usize> = names.iter().map(|n| refs.iter().position(|r| &r.name == n).unwrap_or(0)).collect();

    let samples_path = dir.join("soak.csv");
    let mut samples = csv_file(&samples_path, "t_s,campaign,process,pid,rss_kib,hwm_kib,open_files")?;
    let campaigns_path = dir.join("campaigns.csv");
    let mut rows = csv_file(
        &campaigns_path,
        "campaign,scenario,run_id,start_s,end_s,exit_code,outcome,status,iterations,digest_ok,\
         faults_injected,faults_recovered,lost_blocks,deadline_misses,leaked_files,drive_p50_ns,drive_p99_ns,\
         drive_p999_ns,drive_max_ns,peak_rss_kib_supervisor,peak_rss_kib_plant,peak_rss_kib_estimator,\
         peak_rss_kib_recorder,max_open_files_supervisor,max_open_files_plant,max_open_files_estimator,\
         max_open_files_recorder,faults,error",
    )?;

    let mut figures: BTreeMap<&'static str, ProcessFigures> = BTreeMap::new();
    let mut totals = Totals::default();
    let mut latency = stats::latency_histogram();
    let mut campaign_histogram = stats::latency_histogram();
    let mut running: Vec<Running> = Vec::new();
    let mut next_index: u64 = 0;
    let mut stop_signal: Option<i32> = None;
    let mut next_sample = Instant::now();
    let mut next_progress = Instant::now() + PROGRESS_PERIOD;
    let me = std::process::id() as i32;
    let inject = args.inject_random;
    say(&format!("running campaigns for {} ({}), report in {}", args.duration.trim(), names.join(", "), dir.display()));

    loop {
        if stop_signal.is_none() {
            if let Some(sig) = rigloop_runtime::stop::requested() {
                stop_signal = Some(sig);
                say(&format!(
                    "{} received: no new campaigns, stopping the {} running",
                    rigloop_runtime::stop::signal_name(sig),
                    running.len()
                ));
                for r in &mut running {
                    signal(r.child.id() as i32, sig);
                    r.stop_sent.get_or_insert((Instant::now(), false));
                }
            }
        }
        let in_time = t0.elapsed() < duration;
        while stop_signal.is_none() && in_time && running.len() < args.parallel as usize {
            let slot = (next_index % names.len() as u64) as usize;
            let r = &refs[scenario_of[slot]];
            let faults = match inject {
                Some(seed) => plan::fault_schedule(seed, next_index, r.iterations, r.blocks_per_cycle),
                None => Vec::new(),
            };
            running.push(start_campaign(&exe, args, &campaigns_dir, next_index, scenario_of[slot], r, faults, t0)?);
            next_index += 1;
        }
        if running.is_empty() {
            break;
        }

        // Reap the campaigns that ended.
        let mut i = 0;
        while i < running.len() {
            match running[i].child.try_wait() {
                Ok(Some(status)) => {
                    let r = running.swap_remove(i);
                    let code = status
                        .code()
                        .unwrap_or_else(|| 128 + std::os::unix::process::ExitStatusExt::signal(&status).unwrap_or(0));
                    finish_campaign(
                        r,
                        code,
                        &refs,
                        t0,
                        stop_signal.is_some(),
                        args.keep_runs,
                        &mut totals,
                        &mut figures,
                        &mut latency,
                        &mut campaign_histogram,
                        &mut rows,
                    )?;
                }
                Ok(None) => i += 1,
                Err(e) => return Err(CliError::runtime(format!("cannot wait for a campaign: {e}"))),
            }
        }
        // Campaigns past their time: ask them to stop, then kill their process group.
        for r in &mut running {
            match r.stop_sent {
                None if r.started.elapsed() > Duration::from_secs(args.campaign_timeout) => {
                    signal(r.child.id() as i32, libc::SIGTERM);
                    r.stop_sent = Some((Instant::now(), true));
                }
                Some((at, _)) if !r.killed && at.elapsed() > STOP_GRACE => {
                    // SAFETY: killpg of the process group this soak created for the campaign.
                    unsafe {
                        libc::killpg(r.child.id() as i32, libc::SIGKILL);
                    }
                    r.killed = true;
                }
                _ => {}
            }
        }

        if Instant::now() >= next_sample {
            next_sample += SAMPLE_PERIOD;
            if next_sample < Instant::now() {
                next_sample = Instant::now() + SAMPLE_PERIOD;
            }
            let t = t0.elapsed().as_secs_f64();
            if let Some(s) = procfs::sample(me) {
                write_sample(&mut samples, t, None, "soak", &s)?;
                let f = figures.entry("soak").or_default();
                f.rss.add(t / 3600.0, s.rss_kib as f64);
                f.open_files.add(t / 3600.0, s.open_files as f64);
                f.peak_rss_kib = f.peak_rss_kib.max(s.rss_kib);
                f.max_open_files = f.max_open_files.max(s.open_files);
            }
            for r in &mut running {
                let sup = r.child.id() as i32;
                let mut found = vec![("supervisor", sup)];
                for pid in procfs::children(sup) {
                    if let Some(name) = procfs::program_name(pid).and_then(|n| known_name(&n)) {
                        found.push((name, pid));
                    }
                }
                for (name, pid) in found {
                    if let Some(s) = procfs::sample(pid) {
                        write_sample(&mut samples, t, Some(r.index), name, &s)?;
                        let p = r.peaks.entry(name).or_default();
                        p.hwm_kib = p.hwm_kib.max(s.hwm_kib);
                        p.open_files = p.open_files.max(s.open_files);
                    }
                }
            }
            samples.flush().map_err(|e| CliError::runtime(format!("{}: cannot write: {e}", samples_path.display())))?;
        }
        if !args.quiet && Instant::now() >= next_progress {
            next_progress += PROGRESS_PERIOD;
            let left = duration.saturating_sub(t0.elapsed());
            eprintln!(
                "soak: {} campaign(s) done ({} failed), faults {}/{} recovered, {} left",
                totals.campaigns,
                totals.failed,
                totals.faults_recovered,
                totals.faults_injected,
                fmt_duration(left)
            );
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    drop(samples);
    drop(rows);

    let elapsed_s = t0.elapsed().as_secs_f64();
    let mut checks = Vec::new();
    if totals.failed > 0 {
        checks.push(format!("{} campaign(s) failed", totals.failed));
    }
    if totals.digest_mismatches > 0 {
        checks.push(format!(
            "{} campaign(s) ended with another drive digest than without faults",
            totals.digest_mismatches
        ));
    }
    if totals.leaked_files > 0 {
        checks.push(format!(
            "{} file(s) of finished runs were left in /dev/shm or the iceoryx2 base directory",
            totals.leaked_files
        ));
    }
    if totals.faults_recovered < totals.faults_injected {
        checks.push(format!(
            "{} of {} injected fault(s) were not recovered",
            totals.faults_injected - totals.faults_recovered,
            totals.faults_injected
        ));
    }
    let (status, code, message) = match stop_signal {
        Some(sig) => (
            "interrupted",
            rigloop_runtime::stop::exit_code(sig),
            format!(
                "the soak was interrupted by {} after {} campaign(s); the report covers what was done",
                rigloop_runtime::stop::signal_name(sig),
                totals.campaigns
            ),
        ),
        None if checks.is_empty() => {
            ("passed", 0, format!("the soak passed: {} campaign(s), every check held", totals.campaigns))
        }
        None => ("failed", 1, format!("the soak failed: {}", checks.join(", "))),
    };
    let per = |f: &dyn Fn(&ProcessFigures) -> Value| -> Value {
        let mut m = serde_json::Map::new();
        for name in PROCESS_NAMES {
            if let Some(p) = figures.get(name) {
                m.insert(name.to_string(), f(p));
            }
        }
        Value::Object(m)
    };
    let report = json!({
        "status": status,
        "exit_code": code,
        "message": message,
        "soak_dir": dir.display().to_string(),
        "started_utc": started_utc,
        "duration_s": duration.as_secs(),
        "elapsed_s": elapsed_s,
        "scenarios": names,
        "parallel": args.parallel,
        "mode": args.mode,
        "wait": args.wait,
        "inject_random": args.inject_random,
        "reference_digests": refs.iter().map(|r| (r.name.clone(), Value::String(r.digest.clone()))).collect::<serde_json::Map<_, _>>(),
        "campaigns": totals.campaigns,
        "campaigns_failed": totals.failed,
        "campaigns_interrupted": totals.interrupted,
        "faults_scheduled": totals.faults_scheduled,
        "faults_injected": totals.faults_injected,
        "faults_recovered": totals.faults_recovered,
        "fault_detected_after_ms_max": totals.detect_ms_max,
        "lost_blocks": totals.lost_blocks,
        "deadline_misses": totals.deadline_misses,
        "leaked_files": totals.leaked_files,
        "digest_mismatches": totals.digest_mismatches,
        "drive_latency": Latency::of(&latency),
        "rss_growth_kib_per_hour": per(&|p| json!(p.rss.slope())),
        "peak_rss_kib": per(&|p| json!(p.peak_rss_kib)),
        "open_files_growth_per_hour": per(&|p| json!(p.open_files.slope())),
        "max_open_files": per(&|p| json!(p.max_open_files)),
        "rss_samples": per(&|p| json!(p.rss.count())),
        "failures": totals.failures,
        "files": {
            "report": dir.join("soak.json").display().to_string(),
            "samples": samples_path.display().to_string(),
            "campaigns": campaigns_path.display().to_string(),
            "plot": dir.join("soak.svg").display().to_string(),
        },
    });
    let text = serde_json::to_string_pretty(&report).unwrap_or_else(|_| "{}".into()) + "\n";
    let soak_json = dir.join("soak.json");
    std::fs::write(&soak_json, text)
        .map_err(|e| CliError::runtime(format!("{}: cannot write: {e}", soak_json.display())))?;
    if let Err(e) = draw(&dir, &samples_path, &campaigns_path, &names) {
        eprintln!("warning: {e}");
    }
    if args.json {
        println!("{report}");
    } else {
        print!("{}", report_text(&report));
    }
    if code != 0 {
        eprintln!("rigloop: {message}");
    }
    Ok(code)
}

/// The soak directory: `out` or `runs/soak-<UTC timestamp>`, absolute, absent or empty (exit 2
/// otherwise), created.
fn soak_dir(out: Option<&Path>) -> Result<PathBuf, CliError> {
    let path = match out {
        Some(p) => p.to_path_buf(),
        None => PathBuf::from("runs").join(format!("soak-{}", utc_stamp(false))),
    };
    let abs = std::path::absolute(&path)
        .map_err(|e| CliError::input(format!("--out {}: cannot make the path absolute: {e}", path.display())))?;
    if abs.exists() {
        let empty = std::fs::read_dir(&abs)
            .map_err(|e| CliError::input(format!("--out {}: cannot read: {e}", abs.display())))?
            .next()
            .is_none();
        if !empty {
            return Err(CliError::input(format!(
                "--out {}: the directory is not empty (a soak writes into a fresh directory)",
                abs.display()
            )));
        }
    }
    std::fs::create_dir_all(&abs).map_err(|e| CliError::runtime(format!("{}: cannot create: {e}", abs.display())))?;
    Ok(abs)
}

/// `20250101T120000Z`, or with `iso` `2025-01-01T12:00:00Z`.
fn utc_stamp(iso: bool) -> String {
    let t = rigloop_formats::clock::UtcTime::now();
    if iso {
        format!("{:04}-{:02}-{:02}T{:02}:{:02}:{:02}Z", t.year, t.month, t.day, t.hour, t.minute, t.second)
    } else {
        format!("{:04}{:02}{:02}T{:02}{:02}{:02}Z", t.year, t.month, t.day, t.hour, t.minute, t.second)
    }
}

/// The fault-free reference of scenario `name`: `rigloop solo` into `out`.
fn reference(exe: &Path, name: &str, out: &Path) -> Result<Reference, CliError> {
    let o = Command::new(exe)
        .args(["solo", "--scenario", name, "--json", "--quiet", "--out"])
        .arg(out)
        .stdin(Stdio::null())
        .stderr(Stdio::piped())
        .output()
        .map_err(|e| CliError::runtime(format!("cannot start {} solo: {e}", exe.display())))?;
    let v: Value = serde_json::from_slice(&o.stdout).unwrap_or(Value::Null);
    let code = o.status.code().unwrap_or(3);
    if !matches!(code, 0 | 1) || v.get("drive_digest").is_none() {
        let why = v["message"].as_str().map(str::to_string).unwrap_or_else(|| last_line(&o.stderr));
        let msg = format!("the fault-free reference of {name} (rigloop solo) failed with exit code {code}: {why}");
        return Err(if code == 2 { CliError::input(msg) } else { CliError::runtime(msg) });
    }
    let b = rigloop_scenario::builtin::builtin(name)
        .ok_or_else(|| CliError::input(format!("--scenario {name}: no built-in scenario of that name")))?;
    let sc =
        rigloop_scenario::Scenario::from_toml_str(&b.toml, name, &[]).map_err(|e| CliError::input(e.to_string()))?;
    let samples = sc.samples.unwrap_or(sc.block).max(1);
    Ok(Reference {
        name: name.to_string(),
        digest: v["drive_digest"].as_str().unwrap_or_default().to_string(),
        iterations: v["iterations"].as_u64().unwrap_or(1) as u32,
        blocks_per_cycle: samples.div_ceil(sc.block.max(1)) as u32,
    })
}

fn last_line(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes)
        .lines()
        .rev()
        .find(|l| !l.trim().is_empty())
        .unwrap_or("no message")
        .trim()
        .to_string()
}

/// Starts campaign `index` of scenario `r` as `rigloop run --json` in its own process group.
#[allow(clippy::too_many_arguments)]
fn start_campaign(
    exe: &Path,
    args: &SoakArgs,
    campaigns_dir: &Path,
    index: u64,
    scenario: usize,
    r: &Reference,
    faults: Vec<Fault>,
    t0: Instant,
) -> Result<Running, CliError> {
    use std::os::unix::process::CommandExt as _;
    let run_id = rigloop_runtime::RunIpc::fresh_run_id();
    let stem = format!("{index:06}-{}", r.name);
    let run_dir = campaigns_dir.join(&stem);
    let stdout = campaigns_dir.join(format!("{stem}.json"));
    let stderr = campaigns_dir.join(format!("{stem}.stderr"));
    let file = |p: &Path| {
        std::fs::File::create(p).map_err(|e| CliError::runtime(format!("{}: cannot create: {e}", p.display())))
    };
    let mut cmd = Command::new(exe);
    cmd.args(["run", "--scenario", &r.name, "--json", "--quiet", "--mode", &args.mode, "--wait", &args.wait])
        .arg("--run-id")
        .arg(format!("{run_id:016x}"))
        .arg("--out")
        .arg(&run_dir);
    if let Some(p) = args.pace {
        cmd.arg("--pace").arg(p.to_string());
    }
    for f in &faults {
        cmd.arg("--inject").arg(f.spec());
    }
    cmd.args(&args.run_arg);
    let child = cmd
        .stdin(Stdio::null())
        .stdout(file(&stdout)?)
        .stderr(file(&stderr)?)
        .process_group(0)
        .spawn()
        .map_err(|e| CliError::runtime(format!("cannot start {} run: {e}", exe.display())))?;
    Ok(Running {
        index,
        scenario,
        run_id,
        child,
        start_s: t0.elapsed().as_secs_f64(),
        started: Instant::now(),
        run_dir,
        stdout,
        stderr,
        faults,
        peaks: BTreeMap::new(),
        stop_sent: None,
        killed: false,
    })
}

/// Sends `sig` to process `pid` (a campaign this soak started).
fn signal(pid: i32, sig: i32) {
    // SAFETY: kill(2) of a child process of this soak.
    unsafe {
        libc::kill(pid, sig);
    }
}

/// The report name of a pipeline program, or `None` for any other program.
fn known_name(program: &str) -> Option<&'static str> {
    PROCESS_NAMES[2..].iter().copied().find(|n| *n == program)
}

/// Files of run `run_id` left behind: its `/dev/shm` entries, its iceoryx2 root directory (and
/// what it holds) and its owner file.
pub fn leftovers(run_id: u64) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let prefix = rigloop_runtime::prefix_for(run_id);
    if let Ok(d) = std::fs::read_dir("/dev/shm") {
        out.extend(d.flatten().filter(|e| e.file_name().to_string_lossy().starts_with(&prefix)).map(|e| e.path()));
    }
    let root = rigloop_runtime::root_dir_for(run_id);
    if root.exists() {
        let mut stack = vec![root.clone()];
        while let Some(p) = stack.pop() {
            if let Ok(d) = std::fs::read_dir(&p) {
                stack.extend(d.flatten().map(|e| e.path()));
            }
            out.push(p);
        }
    }
    let owner = rigloop_runtime::owner::owner_file_for(run_id);
    if owner.exists() {
        out.push(owner);
    }
    out.sort();
    out
}

/// What a campaign's summary says about its faults.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FaultCounts {
    /// Entries of `faults` with `injected` true.
    pub injected: u64,
    /// Of those, entries with `recovered` true.
    pub recovered: u64,
    /// The largest `detected_after_ms` of any entry.
    pub detected_after_ms_max: Option<f64>,
}

/// Counts the summary's `faults` list (`[{"process", "kind", "cycle", "block", "injected",
/// "recovered", "detected_after_ms"}]`); a summary without one has no faults.
pub fn fault_counts(summary: &Value) -> FaultCounts {
    let mut c = FaultCounts::default();
    for f in summary["faults"].as_array().map(Vec::as_slice).unwrap_or_default() {
        if f["injected"].as_bool() == Some(true) {
            c.injected += 1;
            if f["recovered"].as_bool() == Some(true) {
                c.recovered += 1;
            }
        }
        if let Some(ms) = f["detected_after_ms"].as_f64() {
            c.detected_after_ms_max = Some(c.detected_after_ms_max.map_or(ms, |m| m.max(ms)));
        }
    }
    c
}

/// Blocks lost according to a failed run's message (`sequence gap on service S: expected block
/// E, got G`), 0 when it names no gap.
pub fn gap_in_message(message: &str) -> u64 {
    let num = |s: &str| -> Option<u64> { s.chars().take_while(char::is_ascii_digit).collect::<String>().parse().ok() };
    let Some(at) = message.find("expected block ") else { return 0 };
    let rest = &message[at + "expected block ".len()..];
    let Some(expected) = num(rest) else { return 0 };
    let Some(g) = rest.find("got ") else { return 0 };
    num(&rest[g + 4..]).map(|got| got.saturating_sub(expected)).unwrap_or(0)
}

/// Takes the figures of a campaign that ended with exit `code`, writes its row and, when it
/// succeeded, deletes its run directory (unless `keep_runs`).
#[allow(clippy::too_many_arguments)]
fn finish_campaign(
    r: Running,
    code: i32,
    refs: &[Reference],
    t0: Instant,
    stopping: bool,
    keep_runs: bool,
    totals: &mut Totals,
    figures: &mut BTreeMap<&'static str, ProcessFigures>,
    latency: &mut hdrhistogram::Histogram<u64>,
    campaign_histogram: &mut hdrhistogram::Histogram<u64>,
    rows: &mut std::io::BufWriter<std::fs::File>,
) -> Result<(), CliError> {
    let end_s = t0.elapsed().as_secs_f64();
    let reference = &refs[r.scenario];
    let summary: Value =
        std::fs::read(&r.stdout).ok().and_then(|b| serde_json::from_slice(&b).ok()).unwrap_or(Value::Null);
    let has_summary = summary.get("drive_digest").is_some();
    let timed_out = matches!(r.stop_sent, Some((_, true)));
    let mut error = String::new();
    let status = summary["status"].as_str().unwrap_or("").to_string();
    let outcome = if timed_out {
        error = "timed out (--campaign-timeout)".into();
        Outcome::Failed
    } else if stopping && (matches!(code, 130 | 143) || status == "interrupted") {
        Outcome::Interrupted
    } else if has_summary && matches!(code, 0 | 1) {
        Outcome::Ok
    } else {
        error = summary["message"]
            .as_str()
            .map(str::to_string)
            .unwrap_or_else(|| last_line(&std::fs::read(&r.stderr).unwrap_or_default()));
        Outcome::Failed
    };
    let mut digest_ok = None;
    let mut lost = gap_in_message(&error);
    let mut misses = 0;
    let (mut injected, mut recovered) = (0u64, 0u64);
    let mut drive: Option<Latency> = None;
    if outcome == Outcome::Ok {
        let ok = summary["drive_digest"].as_str() == Some(reference.digest.as_str());
        digest_ok = Some(ok);
        if !ok {
            totals.digest_mismatches += 1;
            error = format!(
                "drive digest {} differs from the fault-free {}",
                summary["drive_digest"].as_str().unwrap_or(""),
                reference.digest
            );
        }
        lost += summary["lost_blocks"].as_u64().unwrap_or(0);
        misses = summary["deadline_misses"].as_u64().unwrap_or(0);
        let f = fault_counts(&summary);
        (injected, recovered) = (f.injected, f.recovered);
        if let Some(ms) = f.detected_after_ms_max {
            totals.detect_ms_max = Some(totals.detect_ms_max.map_or(ms, |m: f64| m.max(ms)));
        }
        let hlog = r.run_dir.join("histograms").join("timing.hlog");
        campaign_histogram.reset();
        match stats::add_hlog(&hlog, "drive_latency", campaign_histogram) {
            Ok(_) => {
                drive = Latency::of(campaign_histogram);
                latency
                    .add(&*campaign_histogram)
                    .map_err(|e| CliError::runtime(format!("{}: {e:?}", hlog.display())))?;
            }
            Err(e) => eprintln!("warning: {e}"),
        }
        if drive.is_none() {
            let d = &summary["timing"]["drive_latency"];
            if let Some(count) = d["count"].as_u64() {
                let g = |k: &str| d[k].as_u64().unwrap_or(0);
                drive = Some(Latency {
                    count,
                    p50_ns: g("p50_ns"),
                    p99_ns: g("p99_ns"),
                    p999_ns: g("p999_ns"),
                    max_ns: g("max_ns"),
                });
            }
        }
    }
    let leaked = leftovers(r.run_id);
    if !leaked.is_empty() && error.is_empty() {
        error =
            format!("left behind: {}", leaked.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(" "));
    }
    match outcome {
        Outcome::Interrupted => totals.interrupted += 1,
        _ => {
            totals.campaigns += 1;
            if outcome == Outcome::Failed {
                totals.failed += 1;
            }
        }
    }
    if outcome != Outcome::Interrupted {
        totals.faults_scheduled += r.faults.len() as u64;
        totals.faults_injected += injected;
        totals.faults_recovered += recovered;
        totals.lost_blocks += lost;
        totals.deadline_misses += misses;
        let hours = end_s / 3600.0;
        for (name, p) in &r.peaks {
            let f = figures.entry(name).or_default();
            f.rss.add(hours, p.hwm_kib as f64);
            f.open_files.add(hours, p.open_files as f64);
            f.peak_rss_kib = f.peak_rss_kib.max(p.hwm_kib);
            f.max_open_files = f.max_open_files.max(p.open_files);
        }
    }
    totals.leaked_files += leaked.len() as u64;
    // a finished campaign whose digest or clean-up is wrong is kept and listed with the failures
    let clean = outcome == Outcome::Ok && digest_ok == Some(true) && leaked.is_empty();
    let kept = !clean || keep_runs;
    if !clean && outcome != Outcome::Interrupted && totals.failures.len() < MAX_FAILURES_LISTED {
        totals.failures.push(json!({
            "campaign": r.index,
            "scenario": reference.name,
            "exit_code": code,
            "outcome": outcome.as_str(),
            "faults": r.faults.iter().map(Fault::spec).collect::<Vec<_>>(),
            "leaked_files": leaked.len(),
            "run_dir": r.run_dir.display().to_string(),
            "error": error,
        }));
    }
    if !kept {
        let _ = std::fs::remove_dir_all(&r.run_dir);
        let _ = std::fs::remove_file(&r.stdout);
        let _ = std::fs::remove_file(&r.stderr);
    }
    let peak = |n: &str, files: bool| -> String {
        r.peaks.get(n).map(|p| if files { p.open_files } else { p.hwm_kib }.to_string()).unwrap_or_default()
    };
    let lat = |f: fn(&Latency) -> u64| drive.as_ref().map(|d| f(d).to_string()).unwrap_or_default();
    let specs: Vec<String> = r.faults.iter().map(Fault::spec).collect();
    let fields = [
        r.index.to_string(),
        reference.name.clone(),
        format!("{:016x}", r.run_id),
        format!("{:.3}", r.start_s),
        format!("{end_s:.3}"),
        code.to_string(),
        outcome.as_str().to_string(),
        status,
        summary["iterations"].as_u64().map(|v| v.to_string()).unwrap_or_default(),
        digest_ok.map(|b| b.to_string()).unwrap_or_default(),
        injected.to_string(),
        recovered.to_string(),
        lost.to_string(),
        misses.to_string(),
        leaked.len().to_string(),
        lat(|d| d.p50_ns),
        lat(|d| d.p99_ns),
        lat(|d| d.p999_ns),
        lat(|d| d.max_ns),
        peak("supervisor", false),
        peak("rigloop-plant", false),
        peak("rigloop-estimator", false),
        peak("rigloop-recorder", false),
        peak("supervisor", true),
        peak("rigloop-plant", true),
        peak("rigloop-estimator", true),
        peak("rigloop-recorder", true),
        specs.join(" "),
        error,
    ];
    let line: Vec<String> = fields.iter().map(|f| csv_field(f)).collect();
    writeln!(rows, "{}", line.join(","))
        .and_then(|_| rows.flush())
        .map_err(|e| CliError::runtime(format!("campaigns.csv: cannot write: {e}")))?;
    Ok(())
}

/// A CSV field, quoted when it holds a comma, a quote or a line break.
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\"").replace(['\n', '\r'], " "))
    } else {
        s.to_string()
    }
}

fn csv_file(path: &Path, header: &str) -> Result<std::io::BufWriter<std::fs::File>, CliError> {
    let f = std::fs::File::create(path)
        .map_err(|e| CliError::runtime(format!("{}: cannot create: {e}", path.display())))?;
    let mut w = std::io::BufWriter::new(f);
    writeln!(w, "{header}").map_err(|e| CliError::runtime(format!("{}: cannot write: {e}", path.display())))?;
    Ok(w)
}

fn write_sample(
    w: &mut std::io::BufWriter<std::fs::File>,
    t: f64,
    campaign: Option<u64>,
    name: &str,
    s: &procfs::ProcSample,
) -> Result<(), CliError> {
    let c = campaign.map(|c| c.to_string()).unwrap_or_default();
    writeln!(w, "{t:.3},{c},{name},{},{},{},{}", s.pid, s.rss_kib, s.hwm_kib, s.open_files)
        .map_err(|e| CliError::runtime(format!("soak.csv: cannot write: {e}")))
}

/// `1h02m03s`-style remaining time.
fn fmt_duration(d: Duration) -> String {
    let s = d.as_secs();
    match (s / 3600, s / 60 % 60, s % 60) {
        (0, 0, s) => format!("{s}s"),
        (0, m, s) => format!("{m}m{s:02}s"),
        (h, m, s) => format!("{h}h{m:02}m{s:02}s"),
    }
}

/// Draws `soak.svg` from the two CSV files (read back, so the soak keeps nothing in memory).
fn draw(dir: &Path, samples: &Path, campaigns: &Path, names: &[String]) -> Result<(), String> {
    let read = |p: &Path| std::fs::read_to_string(p).map_err(|e| format!("{}: cannot read: {e}", p.display()));
    let mut memory: BTreeMap<&str, Vec<(f64, f64)>> = BTreeMap::new();
    for line in read(samples)?.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        if f.len() < 5 {
            continue;
        }
        if let (Ok(t), Some(name), Ok(rss)) =
            (f[0].parse::<f64>(), PROCESS_NAMES.iter().find(|n| **n == f[2]), f[4].parse::<f64>())
        {
            memory.entry(name).or_default().push((t / 60.0, rss / 1024.0));
        }
    }
    let mut lat: [Vec<(f64, f64)>; 4] = Default::default();
    let text = read(campaigns)?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n);
    let cols = [col("drive_p50_ns"), col("drive_p99_ns"), col("drive_p999_ns"), col("drive_max_ns")];
    let end = col("end_s");
    for line in lines {
        // the numeric columns come before the only ones that may be quoted (faults, error)
        let f: Vec<&str> = line.split(',').collect();
        let Some(t) = end.and_then(|i| f.get(i)).and_then(|v| v.parse::<f64>().ok()) else { continue };
        for (k, c) in cols.iter().enumerate() {
            if let Some(v) = c.and_then(|i| f.get(i)).and_then(|v| v.parse::<f64>().ok()) {
                lat[k].push((t / 60.0, v));
            }
        }
    }
    let memory: Vec<(String, Vec<(f64, f64)>)> =
        PROCESS_NAMES.iter().filter_map(|n| memory.remove(n).map(|v| (n.to_string(), v))).collect();
    let latency: Vec<(String, Vec<(f64, f64)>)> =
        ["p50", "p99", "p99.9", "max"].iter().zip(lat).map(|(n, v)| (n.to_string(), v)).collect();
    let path = dir.join("soak.svg");
    rigloop_plots::plot_soak(&path, &format!("rigloop soak — {}", names.join(", ")), &memory, &latency)
        .map_err(|e| e.to_string())
}

/// The readable form of the report (what `soak` prints without `--json`).
fn report_text(r: &Value) -> String {
    let n = |k: &str| r[k].as_u64().unwrap_or(0);
    let mut s = format!(
        "soak {}: {} campaign(s) in {:.0} s ({} failed, {} interrupted), scenarios {}\n",
        r["status"].as_str().unwrap_or(""),
        n("campaigns"),
        r["elapsed_s"].as_f64().unwrap_or(0.0),
        n("campaigns_failed"),
        n("campaigns_interrupted"),
        r["scenarios"]
            .as_array()
            .map(|a| a.iter().filter_map(Value::as_str).collect::<Vec<_>>().join(", "))
            .unwrap_or_default()
    );
    s += &format!(
        "  faults: {} scheduled, {} injected, {} recovered\n  digest mismatches {}, lost blocks {}, deadline misses {}, leaked files {}\n",
        n("faults_scheduled"),
        n("faults_injected"),
        n("faults_recovered"),
        n("digest_mismatches"),
        n("lost_blocks"),
        n("deadline_misses"),
        n("leaked_files")
    );
    if let Some(d) = r["drive_latency"].as_object() {
        let us = |k: &str| d.get(k).and_then(Value::as_u64).unwrap_or(0) as f64 / 1000.0;
        s += &format!(
            "  drive latency over all campaigns: p50 {:.1} µs, p99 {:.1} µs, p99.9 {:.1} µs, max {:.1} µs ({} blocks)\n",
            us("p50_ns"),
            us("p99_ns"),
            us("p999_ns"),
            us("max_ns"),
            d.get("count").and_then(Value::as_u64).unwrap_or(0)
        );
    }
    for name in PROCESS_NAMES {
        let g = &r["rss_growth_kib_per_hour"][name];
        if r["peak_rss_kib"][name].is_null() {
            continue;
        }
        let growth = g.as_f64().map(|v| format!("{v:+.1} KiB/h")).unwrap_or_else(|| "n/a".into());
        let files = r["open_files_growth_per_hour"][name]
            .as_f64()
            .map(|v| format!("{v:+.2}/h"))
            .unwrap_or_else(|| "n/a".into());
        s += &format!(
            "  {name:<18} peak RSS {} KiB, RSS growth {growth}, open files max {} (growth {files})\n",
            r["peak_rss_kib"][name].as_u64().unwrap_or(0),
            r["max_open_files"][name].as_u64().unwrap_or(0)
        );
    }
    s += &format!(
        "  {}\n  report {}\n",
        r["message"].as_str().unwrap_or(""),
        r["files"]["report"].as_str().unwrap_or("")
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaps_in_messages() {
        assert_eq!(gap_in_message("sequence gap on service rl00_resp: expected block 7, got 9"), 2);
        assert_eq!(gap_in_message("the rigloop-plant process was killed by signal 9"), 0);
        assert_eq!(gap_in_message("expected block x, got 3"), 0);
    }

    #[test]
    fn csv_fields_and_durations() {
        assert_eq!(csv_field("a"), "a");
        assert_eq!(csv_field("kill-plant@cycle=1,block=2"), "\"kill-plant@cycle=1,block=2\"");
        assert_eq!(csv_field("say \"x\"\n"), "\"say \"\"x\"\" \"");
        assert_eq!(fmt_duration(Duration::from_secs(59)), "59s");
        assert_eq!(fmt_duration(Duration::from_secs(3723)), "1h02m03s");
        assert_eq!(known_name("rigloop-plant"), Some("rigloop-plant"));
        assert_eq!(known_name("rigloop"), None);
    }

    #[test]
    fn faults_of_a_summary() {
        assert_eq!(fault_counts(&json!({"status": "converged"})), FaultCounts::default());
        let s = json!({"faults": [
            {"process": "plant", "kind": "kill", "cycle": 0, "block": 1, "injected": true, "recovered": true, "detected_after_ms": 12.5},
            {"process": "estimator", "kind": "stall", "cycle": 2, "block": 0, "injected": true, "recovered": false, "detected_after_ms": 250},
            {"process": "recorder", "kind": "kill", "cycle": 9, "block": 0, "injected": false, "recovered": false, "detected_after_ms": null},
        ]});
        assert_eq!(fault_counts(&s), FaultCounts { injected: 2, recovered: 1, detected_after_ms_max: Some(250.0) });
    }

    #[test]
    fn leftovers_are_found_by_run_id() {
        let id = 0x7e57_0000_0000_0000 | u64::from(std::process::id());
        assert!(leftovers(id).is_empty());
        let shm = PathBuf::from(format!("/dev/shm/{}soaktest", rigloop_runtime::prefix_for(id)));
        if std::fs::write(&shm, b"x").is_ok() {
            let found = leftovers(id);
            let _ = std::fs::remove_file(&shm);
            assert_eq!(found, vec![shm]);
        }
    }
}
