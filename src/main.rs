//! `rigloop`: time waveform replication for servo-hydraulic test rigs. The orchestrator CLI.

use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};
use rigloop::error::CliError;
use rigloop::load::ScenarioArgs;
use std::path::PathBuf;
use std::process::ExitCode;

/// Find the drive signals that make a test rig reproduce measured road responses: identify the
/// rig's FRF, invert it, iterate drive += gain * H+ * error until the responses match.
///
/// Exit codes: 0 converged (thesis: all ran), 1 finished without converging, 2 bad input or
/// configuration, 3 runtime failure, 130/143 stopped by SIGINT/SIGTERM (results so far written).
#[derive(Parser)]
#[command(name = "rigloop", version, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a campaign as three processes (plant, estimator, recorder) over iceoryx2.
    Run {
        #[command(flatten)]
        scenario: ScenarioArgs,
        #[command(flatten)]
        pipeline: rigloop::supervisor::PipelineArgs,
        #[command(flatten)]
        from: rigloop::from::FromArgs,
    },
    /// Run a campaign in this one process (same numerics, same drive digest as `run`).
    Solo {
        #[command(flatten)]
        scenario: ScenarioArgs,
        #[command(flatten)]
        from: rigloop::from::FromArgs,
    },
    /// Run a campaign through files, for a rig whose controller plays drive files and records
    /// responses: `start` writes the identification drives, `identify` takes their responses and
    /// writes the first drive, `next` takes each drive's response and writes the next drive or
    /// ends the campaign (docs/offline.md). Every step is atomic and may be run again.
    Offline {
        #[command(subcommand)]
        step: rigloop::offline::OfflineStep,
    },
    /// Play a drive file on the scenario's simulated rig and write its response: the rig of an
    /// offline campaign when there is no real one (docs/offline.md). Exit 1 when the simulated
    /// specimen diverged (no response written).
    Play(rigloop::play::PlayArgs),
    /// List the built-in scenarios, or print one as TOML.
    Scenarios {
        /// Print scenario NAME as TOML (a starting point for your own file).
        #[arg(long, value_name = "NAME")]
        show: Option<String>,
    },
    /// Check a scenario file without running it.
    Validate {
        /// The scenario file.
        file: PathBuf,
    },
    /// Run every thesis-* scenario and print the thesis' figures beside ours.
    Thesis {
        /// Print one JSON object {"rows": [..]} on stdout.
        #[arg(long, conflicts_with = "markdown")]
        json: bool,
        /// Print the table as Markdown between the markers README.md keeps it in (what the
        /// README's thesis table is generated from; a test checks they agree).
        #[arg(long)]
        markdown: bool,
        /// Also write a run directory per scenario below DIR.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// No progress output.
        #[arg(long)]
        quiet: bool,
    },
    /// Run one case under several correction laws and print them side by side.
    Compare {
        #[command(flatten)]
        scenario: ScenarioArgs,
        /// Comma-separated laws (see `iteration.law` in docs/scenario.md).
        #[arg(long, default_value = "fixed-frf,padded,auto")]
        laws: String,
        /// Keep the scenario's gain and first_gain for every law (default: only fixed-frf keeps
        /// them, the other laws run with their default gain).
        #[arg(long)]
        keep_gains: bool,
        /// Print Markdown table rows labelled CASE (what benches/laws.sh builds BENCHMARKS.md's
        /// law table from).
        #[arg(long, value_name = "CASE", conflicts_with = "json")]
        markdown: Option<String>,
        /// With --markdown: print the table header first.
        #[arg(long, requires = "markdown")]
        header: bool,
        /// With --markdown: the durability columns instead (damage ratio per slope, PSD error,
        /// response peak ratio and acceptance, each the worst channel's; what benches/durability.sh
        /// builds BENCHMARKS.md's durability table from).
        #[arg(long, requires = "markdown")]
        durability: bool,
    },
    /// Convert between RPC-III (.rsp/.drv/.tim) and CSV (.csv), chosen by extension.
    Convert {
        /// Input file.
        input: PathBuf,
        /// Output file.
        output: PathBuf,
        /// Sample interval in seconds for a CSV without a time column.
        #[arg(long, value_name = "SECONDS")]
        dt: Option<f64>,
    },
    /// Judge a response against its target as a durability lab does: per channel rms error,
    /// rainflow damage ratios, PSD error, peaks, crest factors, correlation, and a PASS/FAIL
    /// against acceptance criteria (docs/durability.md). Exit 0 all channels pass, 1 some fail,
    /// 2 bad input.
    Assess(rigloop::assess::AssessArgs),
    /// Regenerate a run directory's plots (plots/*.svg) and its report.html.
    Report {
        /// The run directory.
        run_dir: PathBuf,
    },
    /// Remove what dead runs of this user left in /dev/shm and the iceoryx2 root directory (a
    /// live run, one still starting and other users' runs are left alone).
    Clean {
        /// Only say what would be removed.
        #[arg(long)]
        dry_run: bool,
        /// Print one JSON object {"removed": [..], "kept": [..]} on stdout.
        #[arg(long)]
        json: bool,
    },
    /// Run campaigns back to back for a given time (`rigloop run` each, optionally with random
    /// faults) and report digests, faults, lost blocks, leaked files, memory and open-file
    /// growth and drive latency (soak.json, soak.csv, campaigns.csv, soak.svg). Successful
    /// campaigns' run directories are deleted once their figures are taken (failed ones are
    /// kept; --keep-runs keeps all). Exit 0 when every check held, 1 otherwise, 130/143 when
    /// stopped by SIGINT/SIGTERM (the report covers what was done).
    Soak(rigloop::soak::SoakArgs),
    /// Serve campaigns for `rigloop run --rig` on this (rig) host: listen on LOCATOR, run each
    /// campaign's plant here, one campaign after another, until SIGINT/SIGTERM (docs/remote.md).
    RigHost {
        /// Zenoh locator to listen on: `tcp/ADDR:PORT` (or `tls/ADDR:PORT` with TLS in --auth).
        #[arg(long, value_name = "LOCATOR")]
        listen: String,
        /// Accept only campaigns with these credentials (TOML: user, password, optional TLS
        /// certificate paths; docs/remote.md).
        #[arg(long, value_name = "FILE")]
        auth: Option<PathBuf>,
        /// Allow FMU plants, loaded only from this directory and by file name (an FMU is native
        /// code: the host refuses any path and never takes a file from a workstation;
        /// docs/fmu.md). Without it the host runs no FMU plant.
        #[arg(long, value_name = "DIR")]
        fmu_dir: Option<PathBuf>,
    },
    /// FMUs as the plant (docs/fmu.md): inspect one, or write an example.
    Fmu {
        #[command(subcommand)]
        which: rigloop::fmu::FmuCommand,
    },
    /// Benchmarks.
    Bench {
        #[command(subcommand)]
        which: BenchCommand,
    },
    /// The far side of `bench latency` (started by it; not for direct use).
    #[command(hide = true, name = "bench-pong")]
    BenchPong {
        #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
        args: Vec<String>,
    },
}

#[derive(Subcommand)]
enum BenchCommand {
    /// One-way latency of rigloop's block type over iceoryx2 beside a Unix-socket baseline
    /// (half the round trip of a two-process ping-pong).
    Latency {
        /// Payload sizes, e.g. 1KiB,64KiB,1MiB.
        #[arg(long, default_value = "1KiB,64KiB,1MiB")]
        sizes: String,
        /// Round trips per size and transport.
        #[arg(long, default_value_t = 10_000)]
        iterations: u64,
        /// full: write and read every payload byte; none: only the header.
        #[arg(long, default_value = "full")]
        touch: String,
        /// Transports to measure: iceoryx2, uds (alternating in rounds within this run) and/or
        /// zenoh (loopback TCP, measured after them by rigloop-bridge).
        #[arg(long, default_value = "iceoryx2,uds")]
        transport: String,
        /// Print one JSON object {"results": [..]} on stdout.
        #[arg(long)]
        json: bool,
    },
    /// The real plant/estimator/recorder pipeline (`rigloop run` children, spin wait) in paced
    /// mode over sample rates x block sizes, with and without --rt: paced lateness
    /// p50/p99/p99.9/max, deadline misses and drive latency per point, a plot per --rt setting;
    /// then free mode: sustained samples/s of the whole loop per model preset. The sweep runs
    /// the built-in thesis-4dof-nl (cubic half car) with --set dt=1/RATE, block=B,
    /// samples=DURATION*RATE (whole blocks) and iteration.max_iterations=1: 7 paced plays per
    /// point (target, settling, identification, one drive cycle).
    Pipeline {
        /// Sample rates in Hz (a k suffix means kHz).
        #[arg(long, default_value = "1k,2k,5k,10k")]
        rates: String,
        /// Block sizes in samples.
        #[arg(long, default_value = "1,2,4,8,16,32,64,128,256")]
        blocks: String,
        /// Run every point without --rt (off), with it (on) or both.
        #[arg(long, default_value = "both")]
        rt: String,
        /// Length of one play of a paced point, seconds.
        #[arg(long, default_value_t = 1.0)]
        duration_s: f64,
        /// Samples per cycle of each free-mode run; 0 skips the free-mode part.
        #[arg(long, default_value_t = 65536)]
        free_samples: u64,
        /// Directory for pipeline.json and the plots (default runs/bench-pipeline-<UTC time>-<pid>/).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Keep every point's run directory under DIR/points/.
        #[arg(long)]
        keep_runs: bool,
        /// No per-point progress on stderr.
        #[arg(long)]
        quiet: bool,
        /// Print one JSON object on stdout (the same as DIR/pipeline.json).
        #[arg(long, conflicts_with = "markdown")]
        json: bool,
        /// Print Markdown tables (the rows BENCHMARKS.md keeps).
        #[arg(long)]
        markdown: bool,
        /// Tests: the run id of the first point (16 hex digits), the next ones count up.
        #[arg(long, hide = true, value_name = "HEX")]
        run_id: Option<String>,
    },
}

fn main() -> ExitCode {
    // A closed stdout (`rigloop run --json | head -c 100`) ends the process quietly, as for
    // any Unix filter, instead of panicking in println!.
    // SAFETY: restoring the default disposition of SIGPIPE has no preconditions.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    // RUST_LOG-style logging to stderr (e.g. RUST_LOG=debug); quiet by default.
    let _ = tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn")),
        )
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .try_init();
    let matches = match Cli::command().try_get_matches() {
        Ok(m) => m,
        Err(e) => usage_error(e),
    };
    let mut cli = Cli::from_arg_matches(&matches).unwrap_or_else(|e| usage_error(e));
    // --set and --unset apply in command-line order, which only the matches know.
    let json = match (&mut cli.command, matches.subcommand()) {
        (Command::Run { scenario, .. } | Command::Solo { scenario, .. }, Some((_, sub))) => {
            scenario.order_overrides(sub);
            scenario.json
        }
        (Command::Offline { step: rigloop::offline::OfflineStep::Start { scenario, .. } }, Some((_, sub))) => {
            if let Some((_, start)) = sub.subcommand() {
                scenario.order_overrides(start);
            }
            scenario.json
        }
        (Command::Offline { step }, _) => step.json(),
        (Command::Play(args), _) => args.json,
        (Command::Thesis { json, .. }, _) => *json,
        (Command::Soak(args), _) => args.json,
        (Command::Assess(args), _) => args.json,
        (Command::Fmu { which }, _) => which.json(),
        (Command::Bench { which: BenchCommand::Latency { json, .. } }, _) => *json,
        (Command::Bench { which: BenchCommand::Pipeline { json, .. } }, _) => *json,
        _ => false,
    };
    match dispatch(cli.command) {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            eprintln!("rigloop: {e}");
            if json {
                // --json promises one object on stdout, failures included.
                println!("{}", e.to_json());
            }
            ExitCode::from(e.code)
        }
    }
}

/// A command line clap refuses: its message on stderr as clap prints it and exit 2; with
/// `--json` anywhere on the line, also the error object on stdout, as every other failure has.
/// `--help` and `--version` print as usual.
fn usage_error(e: clap::Error) -> ! {
    use clap::error::ErrorKind;
    let wants_json = std::env::args_os().skip(1).any(|a| a == "--json");
    let informational = matches!(
        e.kind(),
        ErrorKind::DisplayHelp | ErrorKind::DisplayVersion | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
    );
    if wants_json && !informational {
        let text = e.render().to_string();
        let first = text.lines().find(|l| !l.trim().is_empty()).unwrap_or("invalid command line");
        let message = first.trim().trim_start_matches("error: ").to_string();
        let _ = e.print();
        println!("{}", CliError::new(2, message).to_json());
        std::process::exit(2);
    }
    e.exit()
}

fn print_summary(summary: &rigloop_rundir::Summary, json: bool) {
    if json {
        println!("{}", serde_json::to_string(summary).unwrap_or_else(|_| "{}".into()));
    } else {
        print!("{}", rigloop::summary_text(summary));
    }
}

fn dispatch(command: Command) -> Result<u8, CliError> {
    match command {
        Command::Solo { scenario, from } => {
            let summary = rigloop::solo::solo(&scenario, &from)?;
            print_summary(&summary, scenario.json);
            Ok(rigloop::exit_code(&summary))
        }
        Command::Run { scenario, pipeline, from } => {
            let summary = rigloop::supervisor::run(&scenario, &pipeline, &from)?;
            print_summary(&summary, scenario.json);
            Ok(rigloop::exit_code(&summary))
        }
        Command::Scenarios { show } => {
            match show {
                Some(name) => {
                    let b = rigloop_scenario::builtin::builtin(&name).ok_or_else(|| {
                        CliError::input(format!("no built-in scenario named '{name}' (rigloop scenarios lists them)"))
                    })?;
                    print!("{}", b.toml);
                }
                None => {
                    for b in rigloop_scenario::builtin::builtins() {
                        println!("{:<32}  {}", b.name, b.description);
                    }
                }
            }
            Ok(0)
        }
        Command::Validate { file } => {
            let scenario = rigloop_scenario::scenario::Scenario::from_file(&file, &[]).map_err(CliError::input)?;
            let args = ScenarioArgs { config: Some(file.clone()), quiet: true, ..Default::default() };
            rigloop::prepare::prepare(rigloop::load::load(&args)?)?;
            eprintln!("{}: scenario '{}' is valid", file.display(), scenario.name);
            Ok(0)
        }
        Command::Thesis { json, markdown, out, quiet } => {
            let rows = rigloop::thesis::run_all(quiet, out.as_deref())?;
            if json {
                println!("{}", serde_json::json!({ "rows": rows }));
            } else if markdown {
                print!("{}", rigloop::thesis::markdown(&rows));
            } else {
                print!("{}", rigloop::thesis::table(&rows));
            }
            Ok(0)
        }
        Command::Compare { scenario, laws, keep_gains, markdown, header, durability } => {
            let laws = rigloop::compare::parse_laws(&laws)?;
            if let Some(dir) = scenario.out.as_deref().filter(|_| !scenario.force) {
                rigloop::outdir::require_empty("--out", dir)?;
            }
            let (name, tol, rows) = rigloop::compare::compare(&scenario, &laws, keep_gains)?;
            if let Some(dir) = &scenario.out {
                let p = rigloop::compare::plot(dir, &name, tol, &rows)?;
                eprintln!("convergence plot {}", p.display());
            }
            if let Some(case) = markdown {
                if durability {
                    print!("{}", rigloop::compare::durability_markdown(&case, &rows, header));
                } else {
                    print!("{}", rigloop::compare::markdown(&case, &rows, header));
                }
            } else if scenario.json {
                println!("{}", serde_json::json!({ "scenario": name, "tolerance_pct": tol, "rows": rows }));
            } else {
                print!("{}", rigloop::compare::table(&name, &rows));
            }
            Ok(0)
        }
        Command::Convert { input, output, dt } => {
            let s = rigloop_formats::convert::convert(&input, &output, dt).map_err(CliError::input)?;
            eprintln!(
                "{} -> {}: {} channels, {} samples, dt = {} s",
                input.display(),
                output.display(),
                s.channels,
                s.samples,
                s.dt
            );
            Ok(0)
        }
        Command::Assess(args) => rigloop::assess::assess(&args),
        Command::Offline { step } => rigloop::offline::offline(&step),
        Command::Play(args) => rigloop::play::play(&args),
        Command::Report { run_dir } => {
            let files = rigloop::report::render(&run_dir)?;
            for f in files {
                println!("{}", f.display());
            }
            Ok(0)
        }
        Command::Clean { dry_run, json } => rigloop::clean::clean(dry_run, json),
        Command::Soak(args) => rigloop::soak::soak(&args),
        Command::Bench { which: BenchCommand::Latency { sizes, iterations, touch, transport, json } } => {
            rigloop::bench::latency(&sizes, iterations, &touch, &transport, json)?;
            Ok(0)
        }
        Command::Bench {
            which:
                BenchCommand::Pipeline {
                    rates,
                    blocks,
                    rt,
                    duration_s,
                    free_samples,
                    out,
                    keep_runs,
                    quiet,
                    json,
                    markdown,
                    run_id,
                },
        } => {
            let run_id = match run_id {
                Some(h) => Some(
                    u64::from_str_radix(&h, 16)
                        .map_err(|_| CliError::input(format!("--run-id: '{h}' is not 16 hex digits")))?,
                ),
                None => None,
            };
            let opts = rigloop::bench::pipeline::SweepOptions {
                rates_hz: rigloop::bench::pipeline::parse_rates(&rates).map_err(CliError::input)?,
                blocks: rigloop::bench::pipeline::parse_blocks(&blocks).map_err(CliError::input)?,
                rt: rigloop::bench::pipeline::parse_rt(&rt).map_err(CliError::input)?,
                duration_s,
                free_samples,
                out: out.unwrap_or_else(|| rigloop::default_run_dir("bench-pipeline")),
                keep_runs,
                quiet,
                run_id,
            };
            rigloop::bench::pipeline(&opts, json, markdown)?;
            Ok(0)
        }
        Command::Fmu { which } => rigloop::fmu::fmu(&which),
        Command::RigHost { listen, auth, fmu_dir } => {
            rigloop::remote::rig_host(&listen, auth.as_deref(), fmu_dir.as_deref())
        }
        Command::BenchPong { args } => {
            rigloop::bench::pong(&args)?;
            Ok(0)
        }
    }
}
