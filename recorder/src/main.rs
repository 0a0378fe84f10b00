//! `rigloop-recorder`: the recorder process of `rigloop run` (started by the supervisor).

use rigloop_shared::pipeline::{die_with_parent, ProcessArgs};
use std::process::ExitCode;

fn main() -> ExitCode {
    let argv: Vec<String> = std::env::args().skip(1).collect();
    let args = match ProcessArgs::parse(&argv) {
        Ok(a) => a,
        Err(e) => {
            eprintln!("rigloop-recorder: {e}");
            return ExitCode::from(2);
        }
    };
    die_with_parent();
    match rigloop_recorder::run_recorder(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("rigloop-recorder: {e}");
            let _ = std::fs::write(args.pipeline_dir().join("recorder.error"), e.to_string());
            ExitCode::from(e.exit_code())
        }
    }
}
