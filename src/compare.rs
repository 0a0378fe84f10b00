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

fn max_of(v: &Option<Vec<f64>>) -> Option<f64> {
    v.as_ref().map(|v| v.iter().copied().fold(f64::NEG_INFINITY, f64::max))
}

fn row(law: LawKind, r: &CampaignResult, criterion: rigloop_scenario::scenario::Criterion, wall_s: f64) -> LawRow {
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
        let criterion = prepared.setup.scenario.iteration.criterion;
        name = prepared.setup.scenario.name.clone();
        tol = prepared.setup.scenario.iteration.tolerance_pct;
        let outcome = run_prepared(prepared, &mut NoObserver)?;
        let r = row(law, &outcome.result, criterion, t0.elapsed().as_secs_f64());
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
    out += &format!(
        "{:<10} {:<15} {:>6} {:>10} {:>10} {:>10} {:>10} {:>10}\n",
        "law", "status", "cycles", "error %", "force %", "peak x", "clean %", "floor %"
    );
    for r in rows {
        out += &format!(
            "{:<10} {:<15} {:>6} {:>10.4} {:>10} {:>10} {:>10} {:>10}\n",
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
