//! `rigloop soak`: campaigns back to back for a given time, each a child `rigloop run --json`
//! of this executable, checked and measured (`docs/reliability.md#soak`).
//!
//! Before the first campaign, every scenario's fault-free drive digest is computed once with
//! `rigloop solo` ([`reference`]); the soak's clock starts after them. Then campaigns are
//! started (K at once with `--parallel`) until the duration is over or `--campaigns` were
//! started, cycling through the scenarios, each in its own process group with its own run id
//! (so its shared-memory files are known) and its own run directory under the soak directory
//! ([`campaign`]). With `--inject-random SEED` each campaign gets a seeded random fault schedule
//! passed as `--inject` arguments ([`plan::fault_schedule`]). Every 100 ms the soak samples the
//! resident memory and open files of itself, of every running `rigloop run` and of its pipeline
//! processes ([`procfs`]). When a campaign ends it is judged from what it printed (digest,
//! faults, lost blocks, deadline misses, drive latency) and `/dev/shm` and the iceoryx2 base
//! directory are searched for anything of its run id left behind ([`leftovers`]). The report is
//! `soak.json`, `soak.csv` (samples), `campaigns.csv` (one row per campaign) and `soak.svg`
//! ([`report`], [`files`]); a soak that finished no campaign fails.
//!
//! Memory is constant however long the soak runs: samples and campaign rows are streamed to
//! their CSV files, slopes are accumulated as sums ([`stats::Regression`]) and the drive latency
//! of all campaigns is one fixed-size histogram.

pub mod campaign;
pub mod files;
pub mod leftovers;
pub mod plan;
pub mod procfs;
pub mod reference;
pub mod report;
pub mod run;
pub mod stats;

use crate::error::CliError;
use std::path::PathBuf;
use std::time::Duration;

pub use leftovers::leftovers;

/// The scenario a soak runs when none is given: a quick one, so an hour holds many campaigns.
pub const DEFAULT_SCENARIO: &str = "thesis-2dof-nl";
/// How often processes are sampled.
pub const SAMPLE_PERIOD: Duration = Duration::from_millis(100);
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
    /// Start at most N campaigns (the soak ends when they have, or when the duration is over,
    /// whichever comes first).
    #[arg(long, value_name = "N")]
    pub campaigns: Option<u64>,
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

/// Runs `rigloop soak`; returns the exit code (0 passed, 1 a check failed, 130/143 interrupted).
pub fn soak(args: &SoakArgs) -> Result<u8, CliError> {
    let budget = budget(args)?;
    let names = scenarios(args)?;
    let exe =
        std::env::current_exe().map_err(|e| CliError::runtime(format!("cannot find the rigloop executable: {e}")))?;
    let dir = files::soak_dir(args.out.as_deref())?;
    let campaigns_dir = dir.join("campaigns");
    std::fs::create_dir_all(&campaigns_dir)
        .map_err(|e| CliError::runtime(format!("{}: cannot create: {e}", campaigns_dir.display())))?;
    rigloop_runtime::stop::install();
    let say = |msg: &str| {
        if !args.quiet {
            eprintln!("soak: {msg}");
        }
    };
    let refs = reference::references(&exe, &names, &dir, &say)?;
    let mut soak = run::Soak::start(args, exe, dir.clone(), names.clone(), refs, budget)?;
    soak.run()?;
    let (report, code) = soak.report();
    write_report(&dir, &report, &names, args.json)?;
    if code != 0 {
        eprintln!("rigloop: {}", report["message"].as_str().unwrap_or(""));
    }
    Ok(code)
}

/// The soak's budget from `--duration`, `--campaigns` and the checks of the other numbers.
fn budget(args: &SoakArgs) -> Result<run::Budget, CliError> {
    let duration = plan::parse_duration(&args.duration).map_err(CliError::input)?;
    if args.campaigns == Some(0) {
        return Err(CliError::input("--campaigns 0 is not a number of campaigns: give 1 or more"));
    }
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
    Ok(run::Budget { duration, campaigns: args.campaigns })
}

/// The `--scenario` list (default [`DEFAULT_SCENARIO`]), every name a built-in scenario.
fn scenarios(args: &SoakArgs) -> Result<Vec<String>, CliError> {
    let names: Vec<String> =
        if args.scenarios.is_empty() { vec![DEFAULT_SCENARIO.to_string()] } else { args.scenarios.clone() };
    for n in &names {
        if rigloop_scenario::builtin::builtin(n).is_none() {
            return Err(CliError::input(format!(
                "--scenario {n}: no built-in scenario of that name (rigloop scenarios lists them)"
            )));
        }
    }
    Ok(names)
}

/// Writes `soak.json` and `soak.svg` and prints the report (its JSON object with `json`).
fn write_report(
    dir: &std::path::Path,
    report: &serde_json::Value,
    names: &[String],
    json: bool,
) -> Result<(), CliError> {
    let text = serde_json::to_string_pretty(report).unwrap_or_else(|_| "{}".into()) + "\n";
    let soak_json = dir.join("soak.json");
    std::fs::write(&soak_json, text)
        .map_err(|e| CliError::runtime(format!("{}: cannot write: {e}", soak_json.display())))?;
    if let Err(e) = report::draw(dir, &dir.join("soak.csv"), &dir.join("campaigns.csv"), names) {
        eprintln!("warning: {e}");
    }
    if json {
        println!("{report}");
    } else {
        print!("{}", report::report_text(report));
    }
    Ok(())
}
