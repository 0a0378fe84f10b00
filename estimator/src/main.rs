//! `rigloop-estimator`: the estimator process of `rigloop run` (started by the supervisor).

fn main() -> std::process::ExitCode {
    rigloop_shared::pipeline::process_main("estimator", rigloop_estimator::pipeline::run_estimator, |e| e.exit_code())
}
