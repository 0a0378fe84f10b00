//! The rigloop orchestrator library: the command implementations behind the `rigloop` binary
//! (scenario loading, solo campaigns, the thesis table, run directories, reports, benchmarks,
//! and the supervisor of the process pipeline).

pub mod assess;
pub mod bench;
pub mod binaries;
pub mod channels;
pub mod clean;
pub mod compare;
pub mod error;
pub mod fmu;
pub mod from;
pub mod load;
pub mod offline;
pub mod outdir;
pub mod play;
pub mod prepare;
pub mod progress;
pub mod remote;
pub mod report;
pub mod report_html;
pub mod resume;
pub mod soak;
pub mod solo;
pub mod supervisor;
pub mod thesis;

use rigloop_rundir::Summary;
use std::path::PathBuf;

/// The default run directory: `runs/<scenario>-<UTC timestamp>-<pid>/`.
pub fn default_run_dir(scenario: &str) -> PathBuf {
    let t = rigloop_formats::clock::UtcTime::now();
    let stamp = format!("{:04}{:02}{:02}T{:02}{:02}{:02}Z", t.year, t.month, t.day, t.hour, t.minute, t.second);
    PathBuf::from("runs").join(format!("{scenario}-{stamp}-{}", std::process::id()))
}

/// `1 iteration`, `2 iterations`.
pub fn plural(n: u64, word: &str) -> String {
    if n == 1 {
        format!("1 {word}")
    } else {
        format!("{n} {word}s")
    }
}

/// The exit code of a finished `run` or `solo` (`docs/cli.md`): 130/143 when SIGINT/SIGTERM
/// stopped it (its results so far are written), else the summary's 0 or 1.
pub fn exit_code(summary: &Summary) -> u8 {
    match rigloop_runtime::stop::requested() {
        Some(sig) if summary.status == "interrupted" => rigloop_runtime::stop::exit_code(sig),
        _ => summary.exit_code(),
    }
}

/// The acceptance lines of the text summary: the verdict and, per channel, the damage ratios
/// and the criteria that failed.
fn acceptance_text(a: &rigloop_rundir::AcceptanceSummary) -> String {
    let passed = a.channels.iter().filter(|c| c.pass).count();
    let which = if a.configured { "[acceptance]" } else { "default damage band [0.8, 1.25]" };
    let mut out =
        format!("  acceptance ({which}): {passed} of {} channel(s) pass at cycle {}\n", a.channels.len(), a.cycle);
    for c in &a.channels {
        let damage: Vec<String> = a.slopes.iter().zip(&c.damage_ratio).map(|(m, d)| format!("m={m} {d:.3}")).collect();
        let failed: Vec<String> = c
            .criteria
            .iter()
            .filter(|k| !k.pass)
            .map(|k| match k.min {
                Some(lo) => format!("{} {:.4} outside [{lo}, {}]", k.criterion, k.value, k.max),
                None => format!("{} {:.4} over {}", k.criterion, k.value, k.max),
            })
            .collect();
        out += &format!(
            "    {}: {}; damage ratio {}; PSD error {:.2} dB at {:.2} Hz; peak ratio {:.3}{}\n",
            c.channel,
            if c.pass { "pass" } else { "FAIL" },
            damage.join(", "),
            c.psd_max_error_db,
            c.psd_worst_hz,
            c.peak_ratio,
            if failed.is_empty() { String::new() } else { format!(" (fails: {})", failed.join("; ")) }
        );
    }
    out
}

/// A short human-readable summary (what `run`/`solo` print without `--json`).
pub fn summary_text(s: &Summary) -> String {
    // per-channel figures by name where the summary knows the outputs' names
    let names: Vec<&str> =
        s.acceptance.as_ref().map(|a| a.channels.iter().map(|c| c.channel.as_str()).collect()).unwrap_or_default();
    let named = |v: &[f64]| -> Vec<String> {
        v.iter()
            .enumerate()
            .map(|(i, e)| match names.get(i).filter(|_| names.len() == v.len()) {
                Some(n) => format!("{n} {e:.4}"),
                None => format!("{e:.4}"),
            })
            .collect()
    };
    let errs = named(&s.error_pct);
    let law = match &s.law_ran {
        Some(ran) if *ran != s.law => format!("{} running {ran}", s.law),
        _ => s.law.clone(),
    };
    let tolerance = match &s.channel_tolerance_pct {
        Some(t) => {
            let t: Vec<String> = t.iter().map(|x| x.to_string()).collect();
            format!("channel tolerances [{}] %", t.join(", "))
        }
        None => format!("tolerance {} %", s.tolerance_pct),
    };
    let mut out = format!(
        "{}: {} after {} (best {}, law {}), error % [{}], united {:.4} % ({tolerance}, {})\n",
        s.scenario,
        s.status,
        plural(s.iterations as u64, "iteration"),
        s.best_iteration,
        law,
        errs.join(", "),
        s.united_error_pct,
        s.criterion
    );
    if let Some(a) = &s.abort {
        out += &format!(
            "  aborted by the drive limit: input '{}' would reach {} at sample {} (limit {}) even at gain {}\n",
            a.input,
            rigloop_rundir::summary::significant(a.peak),
            a.sample,
            a.limit,
            rigloop_rundir::summary::significant(a.gain)
        );
    }
    if let Some(c) = &s.clean_error_pct {
        out += &format!("  against the clean target: [{}] %\n", named(c).join(", "));
    }
    if let Some(f) = &s.force_error_pct {
        let v: Vec<String> = f.iter().map(|e| format!("{e:.4}")).collect();
        let peak = match &s.drive_peak_ratio {
            Some(p) => {
                let p: Vec<String> = p.iter().map(|x| format!("{x:.2}")).collect();
                format!(", peak [{}] x the true force's", p.join(", "))
            }
            None => String::new(),
        };
        out += &format!("  drive against the true force: [{}] %{peak}\n", v.join(", "));
    }
    for f in s.force_error_bands.iter().flatten() {
        let bands: Vec<String> = f
            .bands
            .iter()
            .filter(|b| b.force_energy_pct >= 0.05 || b.error_pct >= 0.05)
            .map(|b| {
                format!(
                    "{}-{} Hz {:.2} % (force energy {:.1} %)",
                    b.band_hz[0], b.band_hz[1], b.error_pct, b.force_energy_pct
                )
            })
            .collect();
        out += &format!("  drive error by band, '{}': {}\n", f.input, bands.join(", "));
    }
    if let Some(t) = &s.rig_time {
        let phases = if t.identification_s > 0.0 {
            format!("identification {:.0} s, drive cycles {:.0} s", t.identification_s, t.cycles_s)
        } else {
            format!("no identification played, drive cycles {:.0} s", t.cycles_s)
        };
        out += &format!("  rig time: {:.0} s played ({phases})\n", t.total_s);
    }
    if let Some(floor) = s.noise_floor_pct.as_ref().filter(|_| s.converged && s.reason.is_none()) {
        let worst = s.error_pct.iter().copied().fold(0.0_f64, f64::max);
        if worst > s.tolerance_pct || s.united_error_pct > s.tolerance_pct {
            out += &format!(
                "  stopped at the target's noise floor: the error cannot fall much below [{}] % with this target's noise, so it was accepted above the tolerance\n",
                named(floor).join(", ")
            );
        }
    }
    if let Some(a) = &s.acceptance {
        out += &acceptance_text(a);
    }
    if let Some(r) = &s.reason {
        // "stopped by acceptance: ..."; other reasons are sentences of their own
        if r.starts_with("acceptance") {
            out += &format!("  stopped by {r}\n");
        } else {
            out += &format!("  stopped: {r}\n");
        }
    }
    for d in &s.drive {
        let clipped = d.clipped.map(|c| format!(", {c} samples clipped")).unwrap_or_default();
        let limit = d.limit.map(|l| format!(" (limit {l} {}{clipped})", d.unit)).unwrap_or_default();
        let (peak, rms) = (rigloop_rundir::summary::significant(d.peak), rigloop_rundir::summary::significant(d.rms));
        out += &format!("  drive '{}': peak {peak} {}, rms {rms} {}{limit}\n", d.name, d.unit, d.unit);
    }
    for w in &s.warnings {
        out += &format!("  warning: {w}\n");
    }
    out += &format!(
        "  drive digest {}\n  run directory {}\n  wall {:.3} s, {} process(es)\n",
        s.drive_digest, s.run_dir, s.wall_s, s.processes
    );
    for f in &s.faults {
        let block = f.block.map(|b| format!(", block {b}")).unwrap_or_default();
        out += &format!(
            "  fault: {} {} at cycle {}{block} ({}), detected after {:.0} ms, {}\n",
            f.process,
            f.kind,
            f.cycle,
            if f.injected { "injected" } else { "not injected" },
            f.detected_after_ms,
            if f.recovered { "recovered" } else { "not recovered" }
        );
    }
    if let Some(n) = s.lost_timing_samples.filter(|&n| n > 0) {
        out += &format!("  {n} timing record(s) lost to restarts (not in the histograms)\n");
    }
    if let Some(rt) = &s.rt {
        out += &format!(
            "  rt: {}, {} (priority {} asked)\n",
            if rt.mlockall { "memory locked" } else { "memory not locked" },
            match rt.priority {
                Some(p) if rt.sched_fifo => format!("SCHED_FIFO {p}"),
                _ if rt.sched_fifo => "SCHED_FIFO".to_string(),
                _ => "no SCHED_FIFO".to_string(),
            },
            rt.requested_priority
        );
        if let Some(sched) = &rt.scheduling {
            for line in sched.text().lines() {
                out += &format!("  {line}\n");
            }
        }
    }
    out
}
