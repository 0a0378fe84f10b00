//! The running soak: its clock (started after the references), the campaigns it keeps running,
//! and the steps of one turn of its loop: react to a stop signal, start campaigns while the
//! budget allows, reap the ended ones, stop the overdue ones, sample the processes, say how far
//! it got. [`Soak::report`] turns what it gathered into `soak.json`.

use super::campaign::{self, CampaignEnd, CampaignOutput, Running};
use super::files::{CsvFile, CAMPAIGNS_HEADER, SAMPLES_HEADER};
use super::reference::Reference;
use super::report::{self, ProcessFigures, Totals};
use super::{plan, procfs, stats, SoakArgs, PROCESS_NAMES, SAMPLE_PERIOD};
use crate::error::CliError;
use hdrhistogram::Histogram;
use rigloop_rundir::TimingStats;
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// How often a progress line is printed on stderr.
const PROGRESS_PERIOD: Duration = Duration::from_secs(10);
/// How long a campaign asked to stop (a signal, its timeout) may take before its process group
/// is killed.
const STOP_GRACE: Duration = Duration::from_secs(30);
/// How long the loop sleeps between turns.
const TURN: Duration = Duration::from_millis(10);

/// How many campaigns a soak may start: until its duration is over, and at most `campaigns`.
#[derive(Debug, Clone, Copy)]
pub struct Budget {
    /// How long to start campaigns for, from the end of the references.
    pub duration: Duration,
    /// At most this many campaigns (`--campaigns`).
    pub campaigns: Option<u64>,
}

/// A soak in progress.
pub struct Soak<'a> {
    args: &'a SoakArgs,
    exe: PathBuf,
    dir: PathBuf,
    campaigns_dir: PathBuf,
    /// The scenario of each slot of the campaign cycle (`--scenario` order, repeats kept).
    names: Vec<String>,
    refs: Vec<Reference>,
    /// Per slot, the index of its reference.
    scenario_of: Vec<usize>,
    budget: Budget,
    /// The soak's clock: started once the references are done.
    t0: Instant,
    started_utc: String,
    samples: CsvFile,
    rows: CsvFile,
    figures: BTreeMap<&'static str, ProcessFigures>,
    totals: Totals,
    /// Drive latency of every finished campaign.
    latency: Histogram<u64>,
    /// Scratch for one campaign's drive latency.
    campaign_latency: Histogram<u64>,
    running: Vec<Running>,
    next_index: u64,
    stop_signal: Option<i32>,
    next_sample: Instant,
    next_progress: Instant,
}

impl<'a> Soak<'a> {
    /// A soak of `names` with references `refs`, writing into `dir`; its clock starts now.
    pub fn start(
        args: &'a SoakArgs,
        exe: PathBuf,
        dir: PathBuf,
        names: Vec<String>,
        refs: Vec<Reference>,
        budget: Budget,
    ) -> Result<Soak<'a>, CliError> {
        let campaigns_dir = dir.join("campaigns");
        let scenario_of = names.iter().map(|n| refs.iter().position(|r| &r.name == n).unwrap_or(0)).collect();
        let samples = CsvFile::create(dir.join("soak.csv"), SAMPLES_HEADER)?;
        let rows = CsvFile::create(dir.join("campaigns.csv"), CAMPAIGNS_HEADER)?;
        let now = Instant::now();
        Ok(Soak {
            args,
            exe,
            dir,
            campaigns_dir,
            names,
            refs,
            scenario_of,
            budget,
            t0: now,
            started_utc: super::files::utc_stamp(true),
            samples,
            rows,
            figures: BTreeMap::new(),
            totals: Totals::default(),
            latency: stats::latency_histogram(),
            campaign_latency: stats::latency_histogram(),
            running: Vec::new(),
            next_index: 0,
            stop_signal: None,
            next_sample: now,
            next_progress: now + PROGRESS_PERIOD,
        })
    }

    fn say(&self, msg: &str) {
        if !self.args.quiet {
            eprintln!("soak: {msg}");
        }
    }

    /// Runs campaigns until the budget is spent (or a stop signal came) and every started one
    /// has ended.
    pub fn run(&mut self) -> Result<(), CliError> {
        self.say(&format!(
            "running campaigns for {} ({}), report in {}",
            self.args.duration.trim(),
            self.names.join(", "),
            self.dir.display()
        ));
        loop {
            self.watch_stop_signal();
            self.start_due()?;
            if self.running.is_empty() {
                return Ok(());
            }
            self.reap()?;
            self.stop_overdue();
            self.sample_if_due()?;
            self.progress_if_due();
            std::thread::sleep(TURN);
        }
    }

    /// On the first SIGINT/SIGTERM: no new campaigns, the signal forwarded to the running ones.
    fn watch_stop_signal(&mut self) {
        if self.stop_signal.is_some() {
            return;
        }
        let Some(sig) = rigloop_runtime::stop::requested() else { return };
        self.stop_signal = Some(sig);
        self.say(&format!(
            "{} received: no new campaigns, stopping the {} running",
            rigloop_runtime::stop::signal_name(sig),
            self.running.len()
        ));
        for r in &mut self.running {
            campaign::signal(r.child.id() as i32, sig);
            r.stop_sent.get_or_insert((Instant::now(), false));
        }
    }

    /// Whether another campaign may start now.
    fn may_start(&self) -> bool {
        self.stop_signal.is_none()
            && self.t0.elapsed() < self.budget.duration
            && self.budget.campaigns.is_none_or(|n| self.next_index < n)
            && self.running.len() < self.args.parallel as usize
    }

    /// Starts campaigns, cycling through the scenarios, while [`Soak::may_start`].
    fn start_due(&mut self) -> Result<(), CliError> {
        while self.may_start() {
            let slot = (self.next_index % self.names.len() as u64) as usize;
            let scenario = self.scenario_of[slot];
            let r = &self.refs[scenario];
            let faults = match self.args.inject_random {
                Some(seed) => plan::fault_schedule(seed, self.next_index, r.iterations, r.blocks_per_cycle),
                None => Vec::new(),
            };
            let start_s = self.t0.elapsed().as_secs_f64();
            let c = campaign::start(
                &self.exe,
                self.args,
                &self.campaigns_dir,
                self.next_index,
                scenario,
                r,
                faults,
                start_s,
            )?;
            self.running.push(c);
            self.next_index += 1;
        }
        Ok(())
    }

    /// Finishes the campaigns that ended.
    fn reap(&mut self) -> Result<(), CliError> {
        let mut i = 0;
        while i < self.running.len() {
            match self.running[i].child.try_wait() {
                Ok(Some(status)) => {
                    let r = self.running.swap_remove(i);
                    let code = status
                        .code()
                        .unwrap_or_else(|| 128 + std::os::unix::process::ExitStatusExt::signal(&status).unwrap_or(0));
                    self.finish(r, code)?;
                }
                Ok(None) => i += 1,
                Err(e) => return Err(CliError::runtime(format!("cannot wait for a campaign: {e}"))),
            }
        }
        Ok(())
    }

    /// Campaigns past their time: asks them to stop, then kills their process group.
    fn stop_overdue(&mut self) {
        let timeout = Duration::from_secs(self.args.campaign_timeout);
        for r in &mut self.running {
            match r.stop_sent {
                None if r.started.elapsed() > timeout => {
                    campaign::signal(r.child.id() as i32, libc::SIGTERM);
                    r.stop_sent = Some((Instant::now(), true));
                }
                Some((at, _)) if !r.killed && at.elapsed() > STOP_GRACE => {
                    campaign::kill_group(r.child.id() as i32);
                    r.killed = true;
                }
                _ => {}
            }
        }
    }

    /// Every [`SAMPLE_PERIOD`]: samples the soak itself and every running campaign's processes.
    fn sample_if_due(&mut self) -> Result<(), CliError> {
        if Instant::now() < self.next_sample {
            return Ok(());
        }
        self.next_sample += SAMPLE_PERIOD;
        if self.next_sample < Instant::now() {
            self.next_sample = Instant::now() + SAMPLE_PERIOD;
        }
        let t = self.t0.elapsed().as_secs_f64();
        if let Some(s) = procfs::sample(std::process::id() as i32) {
            self.samples.sample(t, None, "soak", &s)?;
            self.figures.entry("soak").or_default().add(t / 3600.0, s.rss_kib, s.open_files);
        }
        for r in &mut self.running {
            let sup = r.child.id() as i32;
            let mut found = vec![("supervisor", sup)];
            for pid in procfs::children(sup) {
                if let Some(name) = procfs::program_name(pid).and_then(|n| known_name(&n)) {
                    found.push((name, pid));
                }
            }
            for (name, pid) in found {
                if let Some(s) = procfs::sample(pid) {
                    self.samples.sample(t, Some(r.index), name, &s)?;
                    let p = r.peaks.entry(name).or_default();
                    p.hwm_kib = p.hwm_kib.max(s.hwm_kib);
                    p.open_files = p.open_files.max(s.open_files);
                }
            }
        }
        self.samples.flush()
    }

    /// Every [`PROGRESS_PERIOD`] (unless `--quiet`): one line of how far the soak got.
    fn progress_if_due(&mut self) {
        if self.args.quiet || Instant::now() < self.next_progress {
            return;
        }
        self.next_progress += PROGRESS_PERIOD;
        let left = self.budget.duration.saturating_sub(self.t0.elapsed());
        eprintln!(
            "soak: {} campaign(s) done ({} failed), faults {}/{} recovered, {} left",
            self.totals.campaigns,
            self.totals.failed,
            self.totals.faults_recovered,
            self.totals.faults_injected,
            report::fmt_duration(left)
        );
    }

    /// Takes the figures of campaign `r` that ended with exit `code`: judges it, adds it to the
    /// totals, writes its row and, when it is clean, deletes its run directory (unless
    /// `--keep-runs`).
    fn finish(&mut self, r: Running, code: i32) -> Result<(), CliError> {
        let end_s = self.t0.elapsed().as_secs_f64();
        let reference = self.refs[r.scenario].clone();
        let out = CampaignOutput::read(&r.stdout);
        let timed_out = matches!(r.stop_sent, Some((_, true)));
        let stderr = std::fs::read(&r.stderr).unwrap_or_default();
        let mut end = CampaignEnd::judge(&out, code, timed_out, self.stop_signal.is_some(), &stderr, &reference);
        let drive = if end.outcome == campaign::Outcome::Ok { self.drive_latency(&r.run_dir, &out)? } else { None };
        let leaked = super::leftovers::leftovers(r.run_id);
        if !leaked.is_empty() && end.error.is_empty() {
            let paths: Vec<String> = leaked.iter().map(|p| p.display().to_string()).collect();
            end.error = format!("left behind: {}", paths.join(" "));
        }
        self.totals.add(&r, &reference.name, code, &end, leaked.len());
        if end.outcome != campaign::Outcome::Interrupted {
            for (name, p) in &r.peaks {
                self.figures.entry(name).or_default().add(end_s / 3600.0, p.hwm_kib, p.open_files);
            }
        }
        if report::is_clean(&end, leaked.len()) && !self.args.keep_runs {
            let _ = std::fs::remove_dir_all(&r.run_dir);
            let _ = std::fs::remove_file(&r.stdout);
            let _ = std::fs::remove_file(&r.stderr);
        }
        let row = campaign_row(&r, &reference.name, end_s, code, &end, drive.as_ref(), leaked.len());
        self.rows.row(&row)
    }

    /// The drive latency of a finished campaign: from its interval log (also added into the
    /// soak's histogram), else from its summary's `timing`.
    fn drive_latency(&mut self, run_dir: &Path, out: &CampaignOutput) -> Result<Option<TimingStats>, CliError> {
        let hlog = run_dir.join("histograms").join("timing.hlog");
        self.campaign_latency.reset();
        let mut drive = None;
        match stats::add_hlog(&hlog, "drive_latency", &mut self.campaign_latency) {
            Ok(_) => {
                drive = TimingStats::of_recorded(&self.campaign_latency);
                self.latency
                    .add(&self.campaign_latency)
                    .map_err(|e| CliError::runtime(format!("{}: {e:?}", hlog.display())))?;
            }
            Err(e) => eprintln!("warning: {e}"),
        }
        Ok(drive.or_else(|| out.timing.get("drive_latency").copied()))
    }

    /// The report (`soak.json`'s object) and the soak's exit code, the CSV files closed.
    pub fn report(self) -> (Value, u8) {
        let (status, code, message) = report::verdict(&self.totals, self.stop_signal);
        let figures = &self.figures;
        let per = |f: &dyn Fn(&ProcessFigures) -> Value| report::per_process(figures, f);
        let t = &self.totals;
        let a = self.args;
        let report = json!({
            "status": status,
            "exit_code": code,
            "message": message,
            "soak_dir": self.dir.display().to_string(),
            "started_utc": self.started_utc,
            "duration_s": self.budget.duration.as_secs(),
            "campaign_limit": self.budget.campaigns,
            "elapsed_s": self.t0.elapsed().as_secs_f64(),
            "scenarios": self.names,
            "parallel": a.parallel,
            "mode": a.mode,
            "wait": a.wait,
            "inject_random": a.inject_random,
            "reference_digests": self.refs.iter().map(|r| (r.name.clone(), Value::String(r.digest.clone()))).collect::<serde_json::Map<_, _>>(),
            "campaigns": t.campaigns,
            "campaigns_failed": t.failed,
            "campaigns_interrupted": t.interrupted,
            "faults_scheduled": t.faults_scheduled,
            "faults_injected": t.faults_injected,
            "faults_recovered": t.faults_recovered,
            "fault_detected_after_ms_max": t.detect_ms_max,
            "lost_blocks": t.lost_blocks,
            "deadline_misses": t.deadline_misses,
            "leaked_files": t.leaked_files,
            "digest_mismatches": t.digest_mismatches,
            "drive_latency": TimingStats::of_recorded(&self.latency),
            "rss_growth_kib_per_hour": per(&|p| json!(p.rss.slope())),
            "peak_rss_kib": per(&|p| json!(p.peak_rss_kib)),
            "open_files_growth_per_hour": per(&|p| json!(p.open_files.slope())),
            "max_open_files": per(&|p| json!(p.max_open_files)),
            "rss_samples": per(&|p| json!(p.rss.count())),
            "failures": t.failures,
            "files": {
                "report": self.dir.join("soak.json").display().to_string(),
                "samples": self.samples.path().display().to_string(),
                "campaigns": self.rows.path().display().to_string(),
                "plot": self.dir.join("soak.svg").display().to_string(),
            },
        });
        (report, code)
    }
}

/// The report name of a pipeline program, or `None` for any other program.
fn known_name(program: &str) -> Option<&'static str> {
    PROCESS_NAMES[2..].iter().copied().find(|n| *n == program)
}

/// The `campaigns.csv` row of campaign `r` (of scenario `scenario`), in [`CAMPAIGNS_HEADER`] order.
fn campaign_row(
    r: &Running,
    scenario: &str,
    end_s: f64,
    code: i32,
    end: &CampaignEnd,
    drive: Option<&TimingStats>,
    leaked: usize,
) -> Vec<String> {
    let peak = |n: &str, files: bool| -> String {
        r.peaks.get(n).map(|p| if files { p.open_files } else { p.hwm_kib }.to_string()).unwrap_or_default()
    };
    let lat = |f: fn(&TimingStats) -> u64| drive.map(|d| f(d).to_string()).unwrap_or_default();
    let specs: Vec<String> = r.faults.iter().map(ToString::to_string).collect();
    vec![
        r.index.to_string(),
        scenario.to_string(),
        format!("{:016x}", r.run_id),
        format!("{:.3}", r.start_s),
        format!("{end_s:.3}"),
        code.to_string(),
        end.outcome.as_str().to_string(),
        end.status.clone(),
        end.iterations.map(|v| v.to_string()).unwrap_or_default(),
        end.digest_ok.map(|b| b.to_string()).unwrap_or_default(),
        end.faults.injected.to_string(),
        end.faults.recovered.to_string(),
        end.lost_blocks.to_string(),
        end.deadline_misses.to_string(),
        leaked.to_string(),
        lat(|d| d.p50_ns),
        lat(|d| d.p99_ns),
        lat(|d| d.p999_ns),
        lat(|d| d.max_ns),
        peak("supervisor", false),
        peak("rigloop-plant", false),
        peak("rigloop-estimator", false),
        peak("rigloop-recorder", false),
        peak("supervisor", true),
        peak("rigloop-plant", true),
        peak("rigloop-estimator", true),
        peak("rigloop-recorder", true),
        specs.join(" "),
        end.error.clone(),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_pipeline_programs_have_report_names() {
        assert_eq!(known_name("rigloop-plant"), Some("rigloop-plant"));
        assert_eq!(known_name("rigloop"), None);
    }
}
