//! `rigloop-bridge`: the Zenoh side of rigloop, in its own binary so that nothing else links
//! Zenoh. `rigloop rig-host` runs `rigloop-bridge host`; `rigloop run --rig` starts
//! `rigloop-bridge relay` in the plant's place; `rigloop bench latency --transport zenoh` runs
//! `rigloop-bridge bench-latency`.

use rigloop_bridge::auth::AuthFile;
use rigloop_bridge::RemoteError;
use rigloop_launch::ProcessArgs;
use rigloop_rundir::{ProcessError, RunDir};
use std::path::PathBuf;
use std::process::ExitCode;

const USAGE: &str = "usage: rigloop-bridge host --listen LOCATOR [--auth FILE] [--fmu-dir DIR] | relay --rig LOCATOR [--auth FILE] PROCESS-ARGS.. | bench-latency --sizes N,.. --iterations N --warmup N --touch full|none";

/// Takes `--name VALUE` out of `args`.
fn take(args: &mut Vec<String>, name: &str) -> Result<Option<String>, RemoteError> {
    match args.iter().position(|a| a == name) {
        None => Ok(None),
        Some(i) if i + 1 < args.len() => {
            let v = args.remove(i + 1);
            args.remove(i);
            Ok(Some(v))
        }
        Some(_) => Err(RemoteError::Usage(format!("{name} needs a value"))),
    }
}

fn auth(args: &mut Vec<String>) -> Result<Option<AuthFile>, RemoteError> {
    Ok(match take(args, "--auth")? {
        Some(p) => Some(AuthFile::load(&PathBuf::from(p))?),
        None => None,
    })
}

fn bin_dir() -> PathBuf {
    rigloop_launch::binary_dir().unwrap_or_default()
}

fn host(mut args: Vec<String>) -> Result<(), RemoteError> {
    let listen = take(&mut args, "--listen")?.ok_or_else(|| RemoteError::Usage("--listen is missing".into()))?;
    let auth = auth(&mut args)?;
    let fmu_dir = take(&mut args, "--fmu-dir")?.map(std::path::PathBuf::from);
    if let Some(a) = args.first() {
        return Err(RemoteError::Usage(format!("unknown option {a}")));
    }
    rigloop_bridge::host::serve(&listen, auth.as_ref(), &bin_dir(), fmu_dir.as_deref())
}

fn bench(mut args: Vec<String>) -> Result<(), RemoteError> {
    let usage = |e: rigloop_latency::BenchError| RemoteError::Usage(e.to_string());
    let count = |v: Option<String>, name: &str, default: usize| -> Result<usize, RemoteError> {
        v.map(|s| s.parse().map_err(|_| RemoteError::Usage(format!("{name} {s} is not a count"))))
            .transpose()
            .map(|v| v.unwrap_or(default))
    };
    let opts = rigloop_latency::BenchOptions {
        sizes: rigloop_latency::parse_sizes(&take(&mut args, "--sizes")?.unwrap_or_else(|| "1024".into()))
            .map_err(usage)?,
        iterations: count(take(&mut args, "--iterations")?, "--iterations", 10_000)?,
        warmup: count(take(&mut args, "--warmup")?, "--warmup", 200)?,
        touch: take(&mut args, "--touch")?.unwrap_or_else(|| "full".into()).parse().map_err(usage)?,
        ..rigloop_latency::BenchOptions::default()
    };
    let results = rigloop_bridge::bench::ping(&opts)?;
    println!("{}", serde_json::json!({ "results": results }));
    Ok(())
}

fn main() -> ExitCode {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    if args.is_empty() {
        eprintln!("{USAGE}");
        return ExitCode::from(2);
    }
    let command = args.remove(0);
    let result = match command.as_str() {
        "host" => host(args),
        "bench-latency" => bench(args),
        "bench-pong" => match args.first() {
            Some(l) => rigloop_bridge::bench::pong(l),
            None => Err(RemoteError::Usage("bench-pong needs a locator".into())),
        },
        "relay" => {
            return relay(args);
        }
        other => Err(RemoteError::Usage(format!("unknown command {other:?}; {USAGE}"))),
    };
    // `rigloop rig-host` replaces itself with `rigloop-bridge host`: its user typed `rigloop`
    let name = if command == "host" { "rigloop" } else { "rigloop-bridge" };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{name}: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}

/// The plant's place in `rigloop run --rig`: the supervisor's process arguments after
/// `--rig LOCATOR [--auth FILE]`; failures are left for the supervisor like a plant's.
fn relay(mut args: Vec<String>) -> ExitCode {
    let rig = take(&mut args, "--rig");
    let auth_path = take(&mut args, "--auth");
    let process_args = match ProcessArgs::parse(&args) {
        Ok(a) => a,
        Err(e) => {
            eprintln!("rigloop-bridge: {e}");
            return ExitCode::from(2);
        }
    };
    rigloop_runtime::process::die_with_parent();
    rigloop_runtime::stop::ignore();
    let result = (|| {
        let rig = rig?.ok_or_else(|| RemoteError::Usage("--rig is missing".into()))?;
        let auth = match auth_path? {
            Some(p) => Some(AuthFile::load(&PathBuf::from(p))?),
            None => None,
        };
        rigloop_bridge::bridge::relay(&rig, auth.as_ref(), &process_args)
    })();
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let message = e.to_string();
            eprintln!("rigloop-bridge: {message}");
            let error = ProcessError { message, lost_blocks: rigloop_runtime::lost_blocks(&e) };
            RunDir::new(&process_args.run_dir).write_process_error("bridge", &error);
            ExitCode::from(e.exit_code())
        }
    }
}
