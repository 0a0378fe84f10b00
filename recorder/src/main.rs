//! `rigloop-recorder`: the recorder process of `rigloop run` (started by the supervisor).

fn main() -> std::process::ExitCode {
    rigloop_shared::pipeline::process_main("recorder", rigloop_recorder::run_recorder, |e| e.exit_code())
}
