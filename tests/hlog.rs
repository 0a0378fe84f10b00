//! The recorder's HdrHistogram interval log (`histograms/timing.hlog`): written periodically
//! during `rigloop run`, it parses back with the hdrhistogram crate's own log reader, and the
//! counts summed over its intervals equal the whole-run counts in the summary's `timing`.
//! Builds on the real binaries (`cargo build --release --workspace --bins` first).

use base64::Engine as _;
use hdrhistogram::serialization::interval_log::{IntervalLogIterator, LogEntry};
use hdrhistogram::serialization::Deserializer;
use std::collections::BTreeMap;
use std::process::Command;

mod support;
use support::{assert_finished, json, rigloop};

/// Per tag: (number of intervals, summed count); plus the interval start times in log order.
fn read_log(bytes: &[u8]) -> (BTreeMap<String, (usize, u64)>, Vec<f64>) {
    let mut per_tag = BTreeMap::new();
    let mut starts = Vec::new();
    let mut saw_start_time = false;
    let mut de = Deserializer::new();
    for entry in IntervalLogIterator::new(bytes) {
        match entry.expect("every line of the log parses") {
            LogEntry::StartTime(_) => saw_start_time = true,
            LogEntry::BaseTime(_) => {}
            LogEntry::Interval(iv) => {
                let tag = iv.tag().expect("every interval is tagged").as_str().to_string();
                let raw = base64::engine::general_purpose::STANDARD
                    .decode(iv.encoded_histogram())
                    .expect("interval histogram is base64");
                let h: hdrhistogram::Histogram<u64> =
                    de.deserialize(&mut raw.as_slice()).expect("interval histogram deserializes");
                let e = per_tag.entry(tag).or_insert((0usize, 0u64));
                e.0 += 1;
                e.1 += h.len();
                starts.push(iv.start_timestamp().as_secs_f64());
            }
        }
    }
    assert!(saw_start_time, "the log has no StartTime header");
    (per_tag, starts)
}

fn check_run(mode: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let o = Command::new(rigloop())
        .args(["run", "--scenario", "thesis-2dof-nl"])
        .args(mode)
        .args(["--json", "--quiet", "--out"])
        .arg(&out)
        .env("RIGLOOP_HLOG_INTERVAL_MS", "20")
        .output()
        .unwrap();
    assert_finished(&o, "run");
    let summary = json(&o);
    let bytes = std::fs::read(out.join("histograms/timing.hlog")).expect("timing.hlog");
    let (per_tag, starts) = read_log(&bytes);
    assert!(!starts.is_empty(), "the log holds no interval");
    assert!(starts.windows(2).all(|w| w[0] <= w[1]), "interval start times go backwards: {starts:?}");
    let timing = summary["timing"].as_object().expect("summary timing");
    assert_eq!(
        per_tag.keys().collect::<Vec<_>>(),
        timing.keys().collect::<Vec<_>>(),
        "the log's tags differ from the summary's histograms"
    );
    for (name, stats) in timing {
        let (intervals, count) = per_tag[name];
        assert!(intervals >= 1, "{name}: no interval");
        assert_eq!(count, stats["count"].as_u64().unwrap(), "{name}: summed interval counts differ from the summary");
        assert!(count > 0, "{name}: nothing recorded");
    }
}

#[test]
fn free_run_interval_log_sums_to_the_summary() {
    check_run(&["--mode", "free"]);
}

#[test]
fn paced_run_interval_log_sums_to_the_summary() {
    check_run(&["--mode", "paced", "--pace", "1000", "--wait", "event"]);
}
