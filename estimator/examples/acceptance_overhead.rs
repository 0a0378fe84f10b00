//! What the per-cycle durability figures cost a campaign: runs a built-in scenario (default
//! thesis-4dof-nl) on the simulated rig several times and compares the time spent computing the
//! acceptance figures (every cycle's, plus the target's side once) with the in-process
//! campaign's wall time (identification, every cycle, the rig simulation: no files). A benchmark, not a test: the figures are printed, nothing is asserted.
//!
//! `cargo run --release -p rigloop-estimator --example acceptance_overhead -- [SCENARIO] [RUNS]`

#[path = "../tests/common/mod.rs"]
mod common;

use rigloop_estimator::{run_campaign, LawPlanner, NoObserver};
use rigloop_scenario::builtin::load_builtin;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let name = args.first().map(String::as_str).unwrap_or("thesis-4dof-nl");
    let runs: usize = args.get(1).and_then(|r| r.parse().ok()).unwrap_or(10);
    let s = load_builtin(name, &[]).expect("a built-in scenario");
    let mut ratios = Vec::new();
    for _ in 0..runs {
        let (setup, mut rig) = common::prepare(&s).expect("scenario prepares");
        let t0 = Instant::now();
        let r = run_campaign(&setup, LawPlanner::from_spec(&s.iteration), &mut rig, &mut NoObserver).unwrap();
        let wall = t0.elapsed().as_secs_f64();
        // the final drive's figures are its cycle's; the target's side is computed once, in
        // Campaign::new: time that too
        let t1 = Instant::now();
        let _ = rigloop_estimator::acceptance::CycleJudge::new(&setup.acceptance, &setup.target.values, setup.n_out);
        let once = t1.elapsed().as_secs_f64();
        let cycles: u64 = r.history.iter().map(|h| h.acceptance_ns).sum();
        let spent = cycles as f64 * 1e-9 + once;
        let steps: u64 = r.history.iter().map(|h| h.correction_ns).sum();
        ratios.push((spent / wall, spent, wall, r.iterations, steps as f64 * 1e-9));
    }
    ratios.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (lo, mid, hi) = (ratios[0], ratios[ratios.len() / 2], ratios[ratios.len() - 1]);
    println!(
        "{name}: {} cycles, {} samples x {} outputs; acceptance figures {:.2} ms (the law's steps {:.2} ms) of {:.1} ms campaign wall \
         (median of {runs}): {:.1} % [min {:.1} %, max {:.1} %]",
        mid.3,
        s.samples(),
        common::prepare(&s).unwrap().0.n_out,
        mid.1 * 1e3,
        mid.4 * 1e3,
        mid.2 * 1e3,
        mid.0 * 100.0,
        lo.0 * 100.0,
        hi.0 * 100.0
    );
}
