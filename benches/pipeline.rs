//! Pipeline benchmark (plain `harness = false` main): wall time of `rigloop run` against
//! `rigloop solo`, including process start, and the run's median drive latency.
//!
//! `cargo build --release --workspace --bins && cargo bench --bench pipeline`
//! (`PIPELINE_BENCH_REPS=N` sets the repetitions per case, default 5). Figures go to
//! BENCHMARKS.md under "## Pipeline".

use std::process::Command;
use std::time::Instant;

struct Sample {
    wall_s: f64,
    json: serde_json::Value,
}

fn once(args: &[&str]) -> Sample {
    let out = tempfile::tempdir().expect("temp dir");
    let t0 = Instant::now();
    let o = Command::new(env!("CARGO_BIN_EXE_rigloop"))
        .args(args)
        .args(["--json", "--quiet", "--out"])
        .arg(out.path())
        .output()
        .expect("rigloop starts");
    let wall_s = t0.elapsed().as_secs_f64();
    assert!(
        matches!(o.status.code(), Some(0) | Some(1)),
        "rigloop {args:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    Sample { wall_s, json: serde_json::from_slice(&o.stdout).expect("one JSON object") }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

fn case(name: &str, args: &[&str], reps: usize) -> (f64, Vec<Sample>) {
    let samples: Vec<Sample> = (0..reps).map(|_| once(args)).collect();
    let walls: Vec<f64> = samples.iter().map(|s| s.wall_s).collect();
    let min = walls.iter().cloned().fold(f64::INFINITY, f64::min);
    let med = median(walls);
    println!("{name:<44} median {med:7.3} s  min {min:7.3} s  ({reps} runs)");
    (med, samples)
}

fn main() {
    if std::env::args().any(|a| a == "--list") {
        return;
    }
    let reps: usize = std::env::var("PIPELINE_BENCH_REPS").ok().and_then(|v| v.parse().ok()).unwrap_or(5);
    println!("wall time including process start (2 shared cores: expect noise from other load)");
    case("solo thesis-4dof-nl", &["solo"], reps);
    case("run thesis-4dof-nl (free, spin)", &["run"], reps);
    case("run thesis-4dof-nl (free, event)", &["run", "--wait", "event"], reps);
    let long = ["--set", "samples=65536", "--set", "iteration.max_iterations=10", "--set", "iteration.tolerance_pct=0"];
    let solo_args: Vec<&str> = ["solo", "--scenario", "thesis-4dof-nl"].iter().copied().chain(long).collect();
    let run_args: Vec<&str> = ["run", "--scenario", "thesis-4dof-nl"].iter().copied().chain(long).collect();
    let (solo, s_samples) = case("solo long (half car, 65536 x 10)", &solo_args, reps);
    let (run, r_samples) = case("run long (free, spin)", &run_args, reps);
    assert_eq!(s_samples[0].json["drive_digest"], r_samples[0].json["drive_digest"], "digests differ");
    println!("long case run/solo ratio {:.2}", run / solo);
    let lat: Vec<f64> =
        r_samples.iter().map(|s| s.json["timing"]["drive_latency"]["p50_ns"].as_f64().unwrap_or(f64::NAN)).collect();
    let p99: Vec<f64> =
        r_samples.iter().map(|s| s.json["timing"]["drive_latency"]["p99_ns"].as_f64().unwrap_or(f64::NAN)).collect();
    let resp: Vec<f64> =
        r_samples.iter().map(|s| s.json["timing"]["response_latency"]["p50_ns"].as_f64().unwrap_or(f64::NAN)).collect();
    println!(
        "long case drive_latency p50 {:.0} ns (median over runs), p99 {:.0} ns; response_latency p50 {:.0} ns",
        median(lat),
        median(p99),
        median(resp)
    );
}
