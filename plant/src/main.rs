//! `rigloop-plant`: the plant process of `rigloop run` (started by the supervisor).

fn main() -> std::process::ExitCode {
    rigloop_shared::pipeline::process_main("plant", rigloop_plant::pipeline::run_plant, |e| e.exit_code())
}
