//! `rigloop bench pipeline` on two points (a few seconds): the JSON shape, that every paced
//! block is accounted for, that a point whose block period (1 µs) is far too short for any
//! machine still finishes and shows its lateness and deadline misses, and that nothing is left
//! in /dev/shm or the iceoryx2 root. Needs the pipeline binaries
//! (`cargo build --release --workspace --bins`). No assertion depends on wall-clock time.

use std::process::Command;

mod support;
use support::leftovers;

#[test]
fn two_point_sweep_reports_lateness_and_misses_and_cleans_up() {
    let dir = tempfile::tempdir().unwrap();
    let ipc_root = dir.path().join("ipc");
    let out = dir.path().join("bench");
    let base: u64 = (0x7e58u64 << 48) | ((std::process::id() as u64 & 0xffff_ffff) << 12);
    let o = Command::new(env!("CARGO_BIN_EXE_rigloop"))
        .args(["bench", "pipeline", "--rates", "1000k,2k", "--blocks", "1,64", "--rt", "off"])
        .args(["--duration-s", "0.025", "--free-samples", "0", "--json", "--run-id", &format!("{base:016x}")])
        .arg("--out")
        .arg(&out)
        .env("RIGLOOP_IPC_ROOT", &ipc_root)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{stderr}");
    let j: serde_json::Value = serde_json::from_slice(&o.stdout)
        .unwrap_or_else(|e| panic!("stdout is not one JSON object ({e}); stderr: {stderr}"));
    assert_eq!(j["scenario"], "thesis-4dof-nl");
    let points = j["points"].as_array().expect("points");
    assert_eq!(points.len(), 4, "{j}");
    for p in points {
        for key in ["rate_hz", "block", "period_us", "rt", "samples", "deadline_misses", "miss_ratio", "status"] {
            assert!(p.get(key).is_some_and(|v| !v.is_null()), "point lacks {key}: {p}");
        }
        assert_eq!(p["rt"], false);
        let late = &p["lateness"];
        for key in ["count", "p50_ns", "p99_ns", "p999_ns", "max_ns"] {
            assert!(late[key].is_u64(), "lateness lacks {key}: {p}");
        }
        assert!(p["drive_latency"]["p50_ns"].is_u64(), "{p}");
        // Every paced block is measured: 7 plays (target, settling, 2 x 2 identification
        // periods, one drive cycle) of samples / block blocks each.
        let blocks_per_play = p["samples"].as_u64().unwrap() / p["block"].as_u64().unwrap();
        assert_eq!(late["count"].as_u64().unwrap(), 7 * blocks_per_play, "{p}");
        assert!(p["deadline_misses"].as_u64().unwrap() <= late["count"].as_u64().unwrap(), "{p}");
    }
    // 1 MHz, block 1: a 1 µs block period the pipeline cannot hold for every block; the point
    // ends anyway, with blocks late by more than a period and misses counted. (How late depends
    // on the machine's speed: since the faster kernels the worst block was 0.19 ms late once, so
    // the bound is the period, not a wall-clock figure.)
    let fast = &points[0];
    assert_eq!((fast["rate_hz"].as_f64(), fast["block"].as_u64()), (Some(1e6), Some(1)), "{fast}");
    assert!(fast["lateness"]["max_ns"].as_u64().unwrap() > 1_000, "{fast}");
    assert!(fast["deadline_misses"].as_u64().unwrap() > 0, "no misses counted at 1 µs: {fast}");
    assert_eq!(j["free"].as_array().map(Vec::len), Some(0));
    let plots = j["plots"].as_array().unwrap();
    assert_eq!(plots.len(), 1, "{j}");
    let svg = std::fs::read_to_string(plots[0].as_str().unwrap()).unwrap();
    assert!(svg.contains("1000 kHz p99.9") && svg.contains("2 kHz p50"), "legend missing");
    assert!(out.join("pipeline.json").is_file());
    assert!(!out.join("points").exists(), "point run directories left behind");
    for i in 0..4 {
        assert_eq!(leftovers(base + i, &ipc_root), Vec::<String>::new(), "point {i} left shared memory");
    }
}

#[test]
fn bad_sweep_input_is_refused_with_the_flag() {
    for (args, flag) in [
        (vec!["--rates", "0"], "--rates"),
        (vec!["--blocks", "2,x"], "--blocks"),
        (vec!["--rt", "maybe"], "--rt"),
        (vec!["--duration-s=-1"], "--duration-s"),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let o = Command::new(env!("CARGO_BIN_EXE_rigloop"))
            .args(["bench", "pipeline", "--free-samples", "0"])
            .args(&args)
            .arg("--out")
            .arg(dir.path())
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(String::from_utf8_lossy(&o.stderr).contains(flag), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
    }
}
