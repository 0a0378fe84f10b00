//! `rigloop-recorder`: the recorder process of `rigloop run` (started by the supervisor).

use rigloop_recorder::{run_recorder, RecorderError};
use rigloop_rundir::RunDir;

fn main() -> std::process::ExitCode {
    // Ctrl-C reaches the whole process group: keep serving until the estimator ends the stream.
    rigloop_runtime::stop::ignore();
    rigloop_runtime::process::process_main("recorder", run_recorder, RecorderError::exit_code, |args, message| {
        RunDir::new(&args.run_dir).write_process_error("recorder", message)
    })
}
