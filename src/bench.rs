//! `rigloop bench latency`: two-process ping-pong of rigloop's block type over iceoryx2 beside
//! a Unix-socket baseline (this binary re-executes itself as the pong side) and, with
//! `--transport zenoh`, over Zenoh on loopback TCP (run by `rigloop-bridge`).

pub mod pipeline;

use crate::error::CliError;
use rigloop_latency::{self as bench, BenchOptions, PongArgs};
use std::process::Command;

/// Runs the benchmark and prints a table or the JSON object of `docs/cli.md`.
///
/// `transports` is the `--transport` list (`iceoryx2,uds`): the transports run alternately in
/// rounds within one invocation, one result row each per size; `zenoh` rows come after them.
pub fn latency(sizes: &str, iterations: u64, touch: &str, transports: &str, json: bool) -> Result<(), CliError> {
    let sizes = bench::parse_sizes(sizes).map_err(CliError::input)?;
    if iterations == 0 {
        return Err(CliError::input("--iterations: must be at least 1"));
    }
    let touch: bench::Touch = touch.parse().map_err(CliError::input)?;
    // zenoh runs in rigloop-bridge (the only binary linking Zenoh); the others here
    let names: Vec<&str> = transports.split(',').map(str::trim).collect();
    let zenoh = names.contains(&"zenoh");
    let local: Vec<&str> = names.iter().copied().filter(|n| *n != "zenoh").collect();
    let mut rows: Vec<serde_json::Value> = Vec::new();
    if !local.is_empty() || !zenoh {
        let opts = BenchOptions {
            sizes: sizes.clone(),
            transports: bench::parse_transports(&local.join(",")).map_err(CliError::input)?,
            iterations: iterations as usize,
            touch,
            ..BenchOptions::default()
        };
        rows.extend(local_rows(&opts)?);
    }
    if zenoh {
        rows.extend(zenoh_rows(&sizes, iterations, touch)?);
    }
    if json {
        println!("{}", serde_json::json!({ "results": rows }));
    } else {
        print!("{}", table(&rows));
    }
    Ok(())
}

/// The iceoryx2 and socket rows: ping here, pong in this executable re-run as `bench-pong`.
fn local_rows(opts: &BenchOptions) -> Result<Vec<serde_json::Value>, CliError> {
    let exe = std::env::current_exe().map_err(|e| CliError::runtime(format!("cannot find this executable: {e}")))?;
    install_stop_handlers();
    let results = bench::latency(opts, &|| {
        let mut c = Command::new(&exe);
        c.arg("bench-pong");
        c
    })
    .map_err(CliError::runtime)?;
    results.iter().map(|r| serde_json::to_value(r).map_err(CliError::runtime)).collect()
}

/// The plain-text table of the result rows.
fn table(rows: &[serde_json::Value]) -> String {
    let mut out = "transport touch     size_bytes     p50_ns     p99_ns    p999_ns     max_ns    count\n".to_string();
    for r in rows {
        let n = |k: &str| r[k].as_u64().unwrap_or(0);
        out += &format!(
            "{:<9} {:<5} {:>12} {:>10} {:>10} {:>10} {:>10} {:>8}\n",
            r["transport"].as_str().unwrap_or(""),
            r["touch"].as_str().unwrap_or(""),
            n("size_bytes"),
            n("p50_ns"),
            n("p99_ns"),
            n("p999_ns"),
            n("max_ns"),
            n("count")
        );
    }
    out
}

/// The zenoh rows: `rigloop-bridge bench-latency` (ping here, pong in a second process, over
/// loopback TCP), its JSON rows.
fn zenoh_rows(sizes: &[usize], iterations: u64, touch: bench::Touch) -> Result<Vec<serde_json::Value>, CliError> {
    let bin = crate::supervisor::binary_dir()?.join(crate::remote::BRIDGE);
    let sizes: Vec<String> = sizes.iter().map(|s| s.to_string()).collect();
    let o = Command::new(&bin)
        .args(["bench-latency", "--sizes", &sizes.join(","), "--iterations", &iterations.to_string()])
        .args(["--touch", touch.as_str()])
        .stdin(std::process::Stdio::null())
        .output()
        .map_err(|e| CliError::runtime(format!("cannot start {}: {e}", bin.display())))?;
    if !o.status.success() {
        return Err(CliError::runtime(format!(
            "the zenoh benchmark failed: {}",
            String::from_utf8_lossy(&o.stderr).trim()
        )));
    }
    let v: serde_json::Value = serde_json::from_slice(&o.stdout)
        .map_err(|e| CliError::runtime(format!("the zenoh benchmark printed no JSON: {e}")))?;
    Ok(v["results"].as_array().cloned().unwrap_or_default())
}

extern "C" fn on_stop(_sig: libc::c_int) {
    bench::request_stop();
}

/// SIGINT/SIGTERM stop the benchmark at its next round trip, so that it kills its pong child
/// and removes its shared memory instead of leaving both behind.
fn install_stop_handlers() {
    rigloop_runtime::stop::on_stop_signals(on_stop);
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
