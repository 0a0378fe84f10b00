//! `rigloop bench latency`: two-process ping-pong of rigloop's block type over iceoryx2 beside
//! a Unix-socket baseline; this binary re-executes itself as the pong side.

pub mod pipeline;

use crate::error::CliError;
use rigloop_latency::{self as bench, BenchOptions, PongArgs};
use std::process::Command;

/// Runs the benchmark and prints a table or the JSON object of `docs/cli.md`.
///
/// `transports` is the `--transport` list (`iceoryx2,uds`): the transports run alternately in
/// rounds within one invocation, one result row each per size.
pub fn latency(sizes: &str, iterations: u64, touch: &str, transports: &str, json: bool) -> Result<(), CliError> {
    let mut opts = BenchOptions {
        sizes: bench::parse_sizes(sizes).map_err(CliError::input)?,
        transports: bench::parse_transports(transports).map_err(CliError::input)?,
        ..BenchOptions::default()
    };
    if iterations == 0 {
        return Err(CliError::input("--iterations: must be at least 1"));
    }
    opts.iterations = iterations as _;
    opts.touch = touch.parse().map_err(CliError::input)?;
    let exe = std::env::current_exe().map_err(|e| CliError::runtime(format!("cannot find this executable: {e}")))?;
    install_stop_handlers();
    let results = bench::latency(&opts, &|| {
        let mut c = Command::new(&exe);
        c.arg("bench-pong");
        c
    })
    .map_err(CliError::runtime)?;
    if json {
        println!("{}", serde_json::json!({ "results": results }));
    } else {
        println!("transport touch     size_bytes     p50_ns     p99_ns    p999_ns     max_ns    count");
        for r in results {
            println!(
                "{:<9} {:<5} {:>12} {:>10} {:>10} {:>10} {:>10} {:>8}",
                r.transport,
                r.touch.as_str(),
                r.size_bytes,
                r.p50_ns,
                r.p99_ns,
                r.p999_ns,
                r.max_ns,
                r.count
            );
        }
    }
    Ok(())
}

extern "C" fn on_stop(_sig: libc::c_int) {
    bench::request_stop();
}

/// SIGINT/SIGTERM stop the benchmark at its next round trip, so that it kills its pong child
/// and removes its shared memory instead of leaving both behind.
fn install_stop_handlers() {
    for sig in [libc::SIGINT, libc::SIGTERM] {
        // SAFETY: a zeroed sigaction is valid; the handler only stores to an atomic, which is
        // async-signal-safe.
        unsafe {
            let mut sa: libc::sigaction = std::mem::zeroed();
            sa.sa_sigaction = on_stop as *const () as libc::sighandler_t;
            libc::sigemptyset(&mut sa.sa_mask);
            sa.sa_flags = 0;
            libc::sigaction(sig, &sa, std::ptr::null_mut());
        }
    }
}

/// The pong side.
pub fn pong(args: &[String]) -> Result<(), CliError> {
    let a = PongArgs::from_args(args).map_err(CliError::input)?;
    bench::run_pong(&a).map_err(CliError::runtime)
}

/// `rigloop bench pipeline`: runs the sweep and prints the table, the JSON object or the
/// Markdown rows (the plots' paths go to stderr).
pub fn pipeline(opts: &pipeline::SweepOptions, json: bool, markdown: bool) -> Result<(), CliError> {
    let report = pipeline::run(opts)?;
    if json {
        println!("{}", serde_json::to_string(&report).map_err(CliError::runtime)?);
    } else if markdown {
        print!("{}", pipeline::markdown(&report));
    } else {
        print!("{}", pipeline::table(&report));
    }
    for p in &report.plots {
        eprintln!("plot {p}");
    }
    Ok(())
}
