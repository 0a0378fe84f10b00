//! `rigloop-plant`: the plant (rig) process of `rigloop run` (started by the supervisor).

use rigloop_shared::pipeline::{die_with_parent, ProcessArgs};
use std::process::ExitCode;

fn main() -> ExitCode {
    let argv: Vec<String> = std::env::args().skip(1).collect();
    let args = match ProcessArgs::parse(&argv) {
        Ok(a) => a,
        Err(e) => {
            eprintln!("rigloop-plant: {e}");
            return ExitCode::from(2);
        }
    };
    die_with_parent();
    match rigloop_plant::pipeline::run_plant(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("rigloop-plant: {e}");
            let _ = std::fs::write(args.pipeline_dir().join("plant.error"), e.to_string());
            ExitCode::from(e.exit_code())
        }
    }
}
