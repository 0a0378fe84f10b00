//! Two-process `bench latency` driver until the `rigloop` CLI wires up the subcommand:
//! `cargo run --release -p rigloop-shared --example bench_latency -- [--sizes 1KiB,64KiB,1MiB]
//! [--iterations N] [--touch full|none] [--json]`. It re-executes itself with the hidden `__pong`
//! subcommand for the pong side, exactly as the real command is meant to.

use std::process::{Command, ExitCode};

use rigloop_shared::ipc::bench::{self, BenchOptions, PongArgs};

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("__pong") {
        return match PongArgs::from_args(&args[1..]).and_then(|a| bench::run_pong(&a)) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("{e}");
                ExitCode::from(3)
            }
        };
    }
    let mut opts = BenchOptions::default();
    let mut json = false;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let r = match a.as_str() {
            "--sizes" => it
                .next()
                .map(|v| bench::parse_sizes(v).map(|s| opts.sizes = s)),
            "--iterations" => it.next().map(|v| {
                v.parse().map(|n| opts.iterations = n).map_err(|_| {
                    rigloop_shared::ipc::IpcError::Bench(format!("bad --iterations {v:?}"))
                })
            }),
            "--touch" => it.next().map(|v| v.parse().map(|t| opts.touch = t)),
            "--json" => {
                json = true;
                Some(Ok(()))
            }
            _ => None,
        };
        match r {
            Some(Ok(())) => {}
            Some(Err(e)) => {
                eprintln!("{e}");
                return ExitCode::from(2);
            }
            None => {
                eprintln!("unknown or incomplete option {a:?}");
                return ExitCode::from(2);
            }
        }
    }
    let exe = match std::env::current_exe() {
        Ok(p) => p,
        Err(e) => {
            eprintln!("cannot find this executable: {e}");
            return ExitCode::from(3);
        }
    };
    let results = match bench::latency(&opts, &|| {
        let mut c = Command::new(&exe);
        c.arg("__pong");
        c
    }) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(3);
        }
    };
    if json {
        println!("{}", serde_json::json!({ "results": results }));
    } else {
        println!(
            "transport touch     size_bytes     p50_ns     p99_ns    p999_ns     max_ns  count"
        );
        for r in results {
            println!(
                "{:<9} {:<5} {:>12} {:>10} {:>10} {:>10} {:>10} {:>6}",
                r.transport,
                format!("{:?}", r.touch).to_lowercase(),
                r.size_bytes,
                r.p50_ns,
                r.p99_ns,
                r.p999_ns,
                r.max_ns,
                r.count
            );
        }
    }
    ExitCode::SUCCESS
}
