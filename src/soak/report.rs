//! What a soak found: the running [`Totals`] and per-process [`ProcessFigures`], the checks
//! that decide `passed` or `failed` ([`verdict`]), the `soak.json` object, its readable form and
//! the `soak.svg` figure drawn from the CSV files.

use super::campaign::{CampaignEnd, Outcome, Running};
use super::stats::Regression;
use super::PROCESS_NAMES;
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::path::Path;
use std::time::Duration;

/// At most this many failed campaigns are described in `soak.json` `failures` (all are counted
/// and listed in `campaigns.csv`), so the report stays small whatever goes wrong.
const MAX_FAILURES_LISTED: usize = 100;

/// Per process name: the slopes and extremes over the soak.
#[derive(Debug, Clone, Default)]
pub struct ProcessFigures {
    /// Resident memory (KiB) against time (hours).
    pub rss: Regression,
    /// Open files against time (hours).
    pub open_files: Regression,
    /// Largest resident memory seen, KiB.
    pub peak_rss_kib: u64,
    /// Most open files seen.
    pub max_open_files: u64,
}

impl ProcessFigures {
    /// Adds one observation at `hours` into the soak.
    pub fn add(&mut self, hours: f64, rss_kib: u64, open_files: u64) {
        self.rss.add(hours, rss_kib as f64);
        self.open_files.add(hours, open_files as f64);
        self.peak_rss_kib = self.peak_rss_kib.max(rss_kib);
        self.max_open_files = self.max_open_files.max(open_files);
    }
}

/// The soak's running totals (what `soak.json` reports).
#[derive(Debug, Default)]
pub struct Totals {
    /// Campaigns that finished (interrupted ones excluded).
    pub campaigns: u64,
    /// Of those, the failed ones.
    pub failed: u64,
    /// Campaigns ended by the soak's stop signal.
    pub interrupted: u64,
    /// `--inject` faults passed to finished campaigns.
    pub faults_scheduled: u64,
    /// Faults that fired.
    pub faults_injected: u64,
    /// Of those, the recovered ones.
    pub faults_recovered: u64,
    /// Blocks lost.
    pub lost_blocks: u64,
    /// Deadline misses.
    pub deadline_misses: u64,
    /// Files of finished campaigns left behind.
    pub leaked_files: u64,
    /// Finished campaigns with another digest than the fault-free one.
    pub digest_mismatches: u64,
    /// The slowest fault detection.
    pub detect_ms_max: Option<f64>,
    /// The first [`MAX_FAILURES_LISTED`] unclean campaigns.
    pub failures: Vec<Value>,
}

impl Totals {
    /// Counts campaign `r` (of scenario `scenario`) that ended as `end` with exit `code`,
    /// leaving `leaked` files.
    pub fn add(&mut self, r: &Running, scenario: &str, code: i32, end: &CampaignEnd, leaked: usize) {
        if end.digest_ok == Some(false) {
            self.digest_mismatches += 1;
        }
        if let Some(ms) = end.faults.detected_after_ms_max {
            self.detect_ms_max = Some(self.detect_ms_max.map_or(ms, |m| m.max(ms)));
        }
        if end.outcome == Outcome::Interrupted {
            self.interrupted += 1;
        } else {
            self.campaigns += 1;
            self.failed += u64::from(end.outcome == Outcome::Failed);
            self.faults_scheduled += r.faults.len() as u64;
            self.faults_injected += end.faults.injected;
            self.faults_recovered += end.faults.recovered;
            self.lost_blocks += end.lost_blocks;
            self.deadline_misses += end.deadline_misses;
        }
        self.leaked_files += leaked as u64;
        if !is_clean(end, leaked) && end.outcome != Outcome::Interrupted && self.failures.len() < MAX_FAILURES_LISTED {
            self.failures.push(json!({
                "campaign": r.index,
                "scenario": scenario,
                "exit_code": code,
                "outcome": end.outcome.as_str(),
                "faults": r.faults.iter().map(ToString::to_string).collect::<Vec<_>>(),
                "leaked_files": leaked,
                "run_dir": r.run_dir.display().to_string(),
                "error": end.error,
            }));
        }
    }
}

/// A finished campaign with the fault-free digest that left nothing behind (its run directory
/// may go; any other is kept and listed with the failures).
pub fn is_clean(end: &CampaignEnd, leaked: usize) -> bool {
    end.outcome == Outcome::Ok && end.digest_ok == Some(true) && leaked == 0
}

/// The soak's status, exit code and sentence: `interrupted` after `stop_signal`, `failed` when
/// a check failed (no campaign finished, one failed, a digest differed, files were left, a
/// fault was not recovered), else `passed`.
pub fn verdict(t: &Totals, stop_signal: Option<i32>) -> (&'static str, u8, String) {
    if let Some(sig) = stop_signal {
        return (
            "interrupted",
            rigloop_runtime::stop::exit_code(sig),
            format!(
                "the soak was interrupted by {} after {} campaign(s); the report covers what was done",
                rigloop_runtime::stop::signal_name(sig),
                t.campaigns
            ),
        );
    }
    let mut checks = Vec::new();
    if t.campaigns == 0 {
        checks.push("no campaign finished, so nothing was checked".to_string());
    }
    if t.failed > 0 {
        checks.push(format!("{} campaign(s) failed", t.failed));
    }
    if t.digest_mismatches > 0 {
        checks.push(format!("{} campaign(s) ended with another drive digest than without faults", t.digest_mismatches));
    }
    if t.leaked_files > 0 {
        checks.push(format!(
            "{} file(s) of finished runs were left in /dev/shm or the iceoryx2 base directory",
            t.leaked_files
        ));
    }
    if t.faults_recovered < t.faults_injected {
        checks.push(format!(
            "{} of {} injected fault(s) were not recovered",
            t.faults_injected - t.faults_recovered,
            t.faults_injected
        ));
    }
    if checks.is_empty() {
        ("passed", 0, format!("the soak passed: {} campaign(s), every check held", t.campaigns))
    } else {
        ("failed", 1, format!("the soak failed: {}", checks.join(", ")))
    }
}

/// Per process name in report order, `f` of its figures (names never seen are left out).
pub fn per_process(figures: &BTreeMap<&'static str, ProcessFigures>, f: &dyn Fn(&ProcessFigures) -> Value) -> Value {
    let mut m = serde_json::Map::new();
    for name in PROCESS_NAMES {
        if let Some(p) = figures.get(name) {
            m.insert(name.to_string(), f(p));
        }
    }
    Value::Object(m)
}

/// `1h02m03s`-style remaining time.
pub fn fmt_duration(d: Duration) -> String {
    let s = d.as_secs();
    match (s / 3600, s / 60 % 60, s % 60) {
        (0, 0, s) => format!("{s}s"),
        (0, m, s) => format!("{m}m{s:02}s"),
        (h, m, s) => format!("{h}h{m:02}m{s:02}s"),
    }
}

/// Draws `soak.svg` from the two CSV files (read back, so the soak keeps nothing in memory).
pub fn draw(dir: &Path, samples: &Path, campaigns: &Path, names: &[String]) -> Result<(), String> {
    let read = |p: &Path| std::fs::read_to_string(p).map_err(|e| format!("{}: cannot read: {e}", p.display()));
    let mut memory: BTreeMap<&str, Vec<(f64, f64)>> = BTreeMap::new();
    for line in read(samples)?.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        if f.len() < 5 {
            continue;
        }
        if let (Ok(t), Some(name), Ok(rss)) =
            (f[0].parse::<f64>(), PROCESS_NAMES.iter().find(|n| **n == f[2]), f[4].parse::<f64>())
        {
            memory.entry(name).or_default().push((t / 60.0, rss / 1024.0));
        }
    }
    let mut lat: [Vec<(f64, f64)>; 4] = Default::default();
    let text = read(campaigns)?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n);
    let cols = [col("drive_p50_ns"), col("drive_p99_ns"), col("drive_p999_ns"), col("drive_max_ns")];
    let end = col("end_s");
    for line in lines {
        // the numeric columns come before the only ones that may be quoted (faults, error)
        let f: Vec<&str> = line.split(',').collect();
        let Some(t) = end.and_then(|i| f.get(i)).and_then(|v| v.parse::<f64>().ok()) else { continue };
        for (k, c) in cols.iter().enumerate() {
            if let Some(v) = c.and_then(|i| f.get(i)).and_then(|v| v.parse::<f64>().ok()) {
                lat[k].push((t / 60.0, v));
            }
        }
    }
    let memory: Vec<(String, Vec<(f64, f64)>)> =
        PROCESS_NAMES.iter().filter_map(|n| memory.remove(n).map(|v| (n.to_string(), v))).collect();
    let latency: Vec<(String, Vec<(f64, f64)>)> =
        ["p50", "p99", "p99.9", "max"].iter().zip(lat).map(|(n, v)| (n.to_string(), v)).collect();
    let path = dir.join("soak.svg");
    rigloop_plots::plot_soak(&path, &format!("rigloop soak — {}", names.join(", ")), &memory, &latency)
        .map_err(|e| e.to_string())
}

/// The readable form of the report (what `soak` prints without `--json`).
pub fn report_text(r: &Value) -> String {
    let n = |k: &str| r[k].as_u64().unwrap_or(0);
    let mut s = format!(
        "soak {}: {} campaign(s) in {:.0} s ({} failed, {} interrupted), scenarios {}\n",
        r["status"].as_str().unwrap_or(""),
        n("campaigns"),
        r["elapsed_s"].as_f64().unwrap_or(0.0),
        n("campaigns_failed"),
        n("campaigns_interrupted"),
        r["scenarios"]
            .as_array()
            .map(|a| a.iter().filter_map(Value::as_str).collect::<Vec<_>>().join(", "))
            .unwrap_or_default()
    );
    s += &format!(
        "  faults: {} scheduled, {} injected, {} recovered\n  digest mismatches {}, lost blocks {}, deadline misses {}, leaked files {}\n",
        n("faults_scheduled"),
        n("faults_injected"),
        n("faults_recovered"),
        n("digest_mismatches"),
        n("lost_blocks"),
        n("deadline_misses"),
        n("leaked_files")
    );
    if let Some(d) = r["drive_latency"].as_object() {
        let us = |k: &str| d.get(k).and_then(Value::as_u64).unwrap_or(0) as f64 / 1000.0;
        s += &format!(
            "  drive latency over all campaigns: p50 {:.1} µs, p99 {:.1} µs, p99.9 {:.1} µs, max {:.1} µs ({} blocks)\n",
            us("p50_ns"),
            us("p99_ns"),
            us("p999_ns"),
            us("max_ns"),
            d.get("count").and_then(Value::as_u64).unwrap_or(0)
        );
    }
    for name in PROCESS_NAMES {
        let g = &r["rss_growth_kib_per_hour"][name];
        if r["peak_rss_kib"][name].is_null() {
            continue;
        }
        let growth = g.as_f64().map(|v| format!("{v:+.1} KiB/h")).unwrap_or_else(|| "n/a".into());
        let files = r["open_files_growth_per_hour"][name]
            .as_f64()
            .map(|v| format!("{v:+.2}/h"))
            .unwrap_or_else(|| "n/a".into());
        s += &format!(
            "  {name:<18} peak RSS {} KiB, RSS growth {growth}, open files max {} (growth {files})\n",
            r["peak_rss_kib"][name].as_u64().unwrap_or(0),
            r["max_open_files"][name].as_u64().unwrap_or(0)
        );
    }
    s += &format!(
        "  {}\n  report {}\n",
        r["message"].as_str().unwrap_or(""),
        r["files"]["report"].as_str().unwrap_or("")
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations() {
        assert_eq!(fmt_duration(Duration::from_secs(59)), "59s");
        assert_eq!(fmt_duration(Duration::from_secs(61)), "1m01s");
        assert_eq!(fmt_duration(Duration::from_secs(3723)), "1h02m03s");
    }

    #[test]
    fn a_soak_without_a_finished_campaign_fails() {
        let (status, code, message) = verdict(&Totals::default(), None);
        assert_eq!((status, code), ("failed", 1));
        assert!(message.contains("no campaign finished"), "{message}");
        let one = Totals { campaigns: 1, ..Totals::default() };
        assert_eq!(verdict(&one, None).0, "passed");
        let lost = Totals { campaigns: 2, failed: 1, ..Totals::default() };
        assert_eq!(verdict(&lost, None).2, "the soak failed: 1 campaign(s) failed");
        assert_eq!(verdict(&Totals::default(), Some(libc::SIGTERM)).0, "interrupted");
    }
}
