//! `rigloop compare`: one case under several correction laws, side by side (cycles, final errors,
//! force error, drive peak, noise floor), and a convergence plot with one line per law.
//!
//! Every law runs the same scenario with the user's overrides; `fixed-frf` keeps the scenario's
//! gains, the other laws run with their product default gain (the scenario's `gain` and
//! `first_gain` removed) unless `--keep-gains` is given.

use crate::error::CliError;
use crate::load::{load, ScenarioArgs};
use crate::prepare::prepare;
use crate::solo::run_prepared;
use rigloop_estimator::{CampaignResult, NoObserver};
use rigloop_scenario::scenario::LawKind;
use serde::Serialize;
use std::path::Path;
use std::time::Instant;

/// One law's outcome on the case.
#[derive(Debug, Clone, Serialize)]
pub struct LawRow {
    /// The law.
    pub law: String,
    /// How the campaign ended.
    pub status: String,
    /// Drive cycles played.
    pub iterations: u32,
    /// The criterion error of the final drive, percent.
    pub criterion_error_pct: f64,
    /// Final error per channel, percent.
    pub error_pct: Vec<f64>,
    /// Largest force error over the inputs, percent (simulated targets).
    pub force_error_pct: Option<f64>,
    /// Largest drive peak over the true force's peak (simulated targets).
    pub drive_peak_ratio: Option<f64>,
    /// Largest error against the clean target, percent (simulated targets).
    pub clean_error_pct: Option<f64>,
    /// RMS of the final drive.
    pub drive_rms: f64,
    /// The noise floor the law stopped at (largest channel), percent.
    pub noise_floor_pct: Option<f64>,
    /// Criterion error per cycle, percent.
    pub history: Vec<(u32, f64)>,
    /// The final drive's durability figures (none when no drive was played).
    pub durability: Option<DurabilityRow>,
    /// Wall time, seconds (machine dependent).
    pub wall_s: f64,
}

/// Parses a comma-separated law list.
pub fn parse_laws(list: &str) -> Result<Vec<LawKind>, CliError> {
    list.split(',')
        .map(|name| {
            let name = name.trim();
            LawKind::ALL.iter().copied().find(|l| l.as_str() == name).ok_or_else(|| {
                let known: Vec<&str> = LawKind::ALL.iter().map(|l| l.as_str()).collect();
                CliError::input(format!("--laws: unknown law '{name}' (known: {})", known.join(", ")))
            })
        })
        .collect()
}

/// The final drive's durability figures, each the worst over the output channels.
#[derive(Debug, Clone, Serialize)]
pub struct DurabilityRow {
    /// Basquin slopes.
    pub slopes: Vec<f64>,
    /// Per slope, the damage ratio farthest from 1 (in ratio terms: max(r, 1/r)) over the channels.
    pub damage_ratio: Vec<f64>,
    /// Largest |PSD error| over the channels, dB.
    pub psd_error_db: f64,
    /// The response peak ratio farthest from 1 over the channels.
    pub peak_ratio: f64,
    /// Every channel passed the scenario's acceptance criteria (or the default damage band).
    pub pass: bool,
}

/// The ratio of `v` farthest from 1 (a ratio of 0.5 is as far as one of 2).
fn farthest_from_one(v: impl Iterator<Item = f64>) -> f64 {
    let far = |r: f64| if r > 0.0 { r.max(1.0 / r) } else { f64::INFINITY };
    v.fold(f64::NAN, |best, r| if best.is_nan() || far(r) > far(best) { r } else { best })
}

fn durability_row(r: &CampaignResult, slopes: &[f64]) -> Option<DurabilityRow> {
    let a = r.acceptance.as_ref()?;
    Some(DurabilityRow {
        slopes: slopes.to_vec(),
        damage_ratio: (0..slopes.len())
            .map(|i| farthest_from_one(a.cycle.channels.iter().map(|c| c.figures.damage[i].ratio)))
            .collect(),
        psd_error_db: a.cycle.channels.iter().map(|c| c.figures.psd_max_abs_error_db).fold(f64::NEG_INFINITY, f64::max),
        peak_ratio: farthest_from_one(a.cycle.channels.iter().map(|c| c.figures.peak_ratio)),
        pass: a.pass,
    })
}

fn max_of(v: &Option<Vec<f64>>) -> Option<f64> {
    v.as_ref().map(|v| v.iter().copied().fold(f64::NEG_INFINITY, f64::max))
}

fn row(
    law: LawKind,
    r: &CampaignResult,
    criterion: rigloop_scenario::scenario::Criterion,
    slopes: &[f64],
    wall_s: f64,
) -> LawRow {
    let crit = rigloop_estimator::metrics::criterion_error(criterion, &r.error_pct, r.united_error_pct);
    LawRow {
        law: law.as_str().to_string(),
        status: r.status.as_str().to_string(),
        iterations: r.iterations,
        criterion_error_pct: crit,
        error_pct: r.error_pct.clone(),
        force_error_pct: max_of(&r.force_error_pct),
        drive_peak_ratio: max_of(&r.drive_peak_ratio),
        clean_error_pct: max_of(&r.clean_error_pct),
        drive_rms: (r.final_drive.iter().map(|x| x * x).sum::<f64>() / r.final_drive.len().max(1) as f64).sqrt(),
        noise_floor_pct: max_of(&r.noise_floor_pct),
        history: r
            .history
            .iter()
            .map(|h| {
                (h.iteration, rigloop_estimator::metrics::criterion_error(criterion, &h.error_pct, h.united_error_pct))
            })
            .collect(),
        durability: durability_row(r, slopes),
        wall_s,
    }
}

/// Runs the case of `args` under every law of `laws`; `keep_gains` keeps the scenario's gains
/// for the new laws too.
pub fn compare(
    args: &ScenarioArgs,
    laws: &[LawKind],
    keep_gains: bool,
) -> Result<(String, f64, Vec<LawRow>), CliError> {
    let mut rows = Vec::new();
    let mut name = String::new();
    let mut tol = f64::NAN;
    for &law in laws {
        let mut a = args.clone();
        a.set.push(format!("iteration.law=\"{}\"", law.as_str()));
        if law != LawKind::FixedFrf && !keep_gains {
            a.unset.push("iteration.gain".into());
            a.unset.push("iteration.first_gain".into());
        }
        let t0 = Instant::now();
        let prepared = prepare(load(&a)?)?;
        let criterion = prepared.setup.spec.iteration.criterion;
        let slopes = prepared.setup.acceptance.settings.slopes.clone();
        name = prepared.setup.spec.name.clone();
        tol = prepared.setup.spec.iteration.tolerance_pct;
        let outcome = run_prepared(prepared, &mut NoObserver)?;
        let r = row(law, &outcome.result, criterion, &slopes, t0.elapsed().as_secs_f64());
        if !args.quiet {
            eprintln!("{name}: {} {} after {} cycles ({:.2} s)", r.law, r.status, r.iterations, r.wall_s);
        }
        rows.push(r);
    }
    Ok((name, tol, rows))
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map(|x| format!("{x:.digits$}")).unwrap_or_else(|| "-".into())
}

/// The rows as a plain-text table.
pub fn table(scenario: &str, rows: &[LawRow]) -> String {
    let mut out = format!("{scenario}\n");
    let w = rows.iter().map(|r| r.law.len()).max().unwrap_or(0).max(10);
    out += &format!(
        "{:<w$} {:<15} {:>6} {:>10} {:>10} {:>10} {:>10} {:>10}\n",
        "law", "status", "cycles", "error %", "force %", "peak x", "clean %", "floor %"
    );
    for r in rows {
        out += &format!(
            "{:<w$} {:<15} {:>6} {:>10.4} {:>10} {:>10} {:>10} {:>10}\n",
            r.law,
            r.status,
            r.iterations,
            r.criterion_error_pct,
            opt(r.force_error_pct, 3),
            opt(r.drive_peak_ratio, 2),
            opt(r.clean_error_pct, 3),
            opt(r.noise_floor_pct, 2)
        );
    }
    out
}

/// Draws the convergence of every law into `dir/compare.svg`.
pub fn plot(dir: &Path, scenario: &str, tolerance_pct: f64, rows: &[LawRow]) -> Result<std::path::PathBuf, CliError> {
    std::fs::create_dir_all(dir).map_err(|e| CliError::runtime(format!("{}: cannot create: {e}", dir.display())))?;
    let p = dir.join("compare.svg");
    let series: Vec<(String, Vec<(u32, f64)>)> = rows.iter().map(|r| (r.law.clone(), r.history.clone())).collect();
    rigloop_plots::plot_law_comparison(&p, &format!("Laws compared — {scenario}"), &series, tolerance_pct)
        .map_err(CliError::runtime)?;
    Ok(p)
}

/// The rows' durability figures as Markdown table rows (`| case | law | status | cycles |
/// error % | damage ratio m=.. | PSD error dB | response peak ratio | acceptance |`, each figure
/// the worst channel's), headed when `header` is set.
pub fn durability_markdown(case: &str, rows: &[LawRow], header: bool) -> String {
    let mut out = String::new();
    let slopes = rows.iter().find_map(|r| r.durability.as_ref().map(|d| d.slopes.clone())).unwrap_or_default();
    if header {
        let m: Vec<String> = slopes.iter().map(|m| format!("damage ratio m={m}")).collect();
        out += &format!(
            "| case | law | status | cycles | error % | {} | PSD error dB | response peak ratio | acceptance |\n",
            m.join(" | ")
        );
        out += &format!("|{}\n", " --- |".repeat(8 + slopes.len()));
    }
    for r in rows {
        let (damage, psd, peak, pass) = match &r.durability {
            Some(d) => (
                d.damage_ratio.iter().map(|x| format!("{x:.3}")).collect::<Vec<_>>(),
                format!("{:.2}", d.psd_error_db),
                format!("{:.3}", d.peak_ratio),
                if d.pass { "pass" } else { "fail" }.to_string(),
            ),
            None => (vec!["-".to_string(); slopes.len()], "-".into(), "-".into(), "-".into()),
        };
        out += &format!(
            "| {case} | {} | {} | {} | {:.3} | {} | {psd} | {peak} | {pass} |\n",
            r.law,
            r.status,
            r.iterations,
            r.criterion_error_pct,
            damage.join(" | ")
        );
    }
    out
}

/// The rows as Markdown table rows (`| case | law | status | cycles | error % | force % | peak x |
/// drive RMS | floor % |`), headed when `header` is set; `case` labels the first column.
pub fn markdown(case: &str, rows: &[LawRow], header: bool) -> String {
    let mut out = String::new();
    if header {
        out += "| case | law | status | cycles | error % | force error % | drive peak / force peak | drive RMS | noise floor % |\n";
        out += "| --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
    }
    for r in rows {
        out += &format!(
            "| {case} | {} | {} | {} | {:.3} | {} | {} | {:.0} | {} |\n",
            r.law,
            r.status,
            r.iterations,
            r.criterion_error_pct,
            opt(r.force_error_pct, 2),
            opt(r.drive_peak_ratio, 2),
            r.drive_rms,
            opt(r.noise_floor_pct, 1)
        );
    }
    out
}
