//! `rigloop thesis`: every thesis case run in this process, beside the thesis' own figures
//! (`docs/thesis-cases.md`), as a table or as JSON.

use crate::error::CliError;
use crate::load::{load, ScenarioArgs};
use crate::prepare::prepare;
use crate::progress::Progress;
use crate::solo::{run_prepared, write_run_dir};
use rigloop_estimator::record;
use rigloop_rundir::RunDir;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;

/// The thesis' reported outcome of one case.
pub struct ThesisFigure {
    /// Scenario name.
    pub scenario: &'static str,
    /// Iterations the thesis needed.
    pub iterations: u32,
    /// Its final error (united rows: one value; 4-DOF rows: one per channel).
    pub error_pct: &'static [f64],
    /// Whether it converged.
    pub converged: bool,
}

/// The thesis' tables (Sica 2011, sections 6.1 to 6.3).
pub const THESIS: &[ThesisFigure] = &[
    ThesisFigure { scenario: "thesis-1dof-lin-random", iterations: 1, error_pct: &[0.1231], converged: true },
    ThesisFigure { scenario: "thesis-1dof-nl-random", iterations: 3, error_pct: &[6.6053], converged: true },
    ThesisFigure { scenario: "thesis-1dof-lin-chirp", iterations: 1, error_pct: &[0.3720], converged: true },
    ThesisFigure { scenario: "thesis-1dof-nl-chirp", iterations: 7, error_pct: &[6.6110], converged: true },
    ThesisFigure { scenario: "thesis-1dof-lin-cosine", iterations: 1, error_pct: &[0.1518], converged: true },
    ThesisFigure { scenario: "thesis-1dof-nl-cosine", iterations: 4, error_pct: &[7.3426], converged: true },
    ThesisFigure { scenario: "thesis-2dof-lin", iterations: 7, error_pct: &[0.8330], converged: true },
    ThesisFigure { scenario: "thesis-2dof-nl", iterations: 8, error_pct: &[0.9284], converged: true },
    ThesisFigure { scenario: "thesis-2dof-nl-snr12", iterations: 50, error_pct: &[5.4559], converged: false },
    ThesisFigure {
        scenario: "thesis-2dof-nl-snr12-smallgain",
        iterations: 500,
        error_pct: &[7.4345],
        converged: false,
    },
    ThesisFigure { scenario: "thesis-2dof-nl-6kn-snr12", iterations: 50, error_pct: &[3.9627], converged: false },
    ThesisFigure { scenario: "thesis-2dof-nl-snr30", iterations: 9, error_pct: &[0.9925], converged: true },
    ThesisFigure {
        scenario: "thesis-4dof-lin",
        iterations: 13,
        error_pct: &[1.1421, 0.0823, 1.4492, 0.3407],
        converged: true,
    },
    ThesisFigure {
        scenario: "thesis-4dof-nl",
        iterations: 29,
        error_pct: &[1.3640, 0.2441, 1.4585, 0.3088],
        converged: true,
    },
];

/// One row of `thesis --json` (contract keys).
#[derive(Debug, Clone, Serialize)]
pub struct ThesisRow {
    /// Scenario name.
    pub scenario: String,
    /// Thesis iterations.
    pub thesis_iterations: u32,
    /// Thesis error(s).
    pub thesis_error_pct: Vec<f64>,
    /// Thesis converged.
    pub thesis_converged: bool,
    /// Our iterations.
    pub iterations: u32,
    /// Our final errors per channel.
    pub error_pct: Vec<f64>,
    /// Our united error.
    pub united_error_pct: f64,
    /// Against the clean target.
    pub clean_error_pct: Option<Vec<f64>>,
    /// Drive against the true force.
    pub force_error_pct: Option<Vec<f64>>,
    /// Our status.
    pub status: String,
    /// Our converged flag.
    pub converged: bool,
    /// Wall time of this row, seconds.
    pub wall_s: f64,
}

/// Runs every thesis case; with `out`, each gets a run directory below it.
pub fn run_all(quiet: bool, out: Option<&Path>) -> Result<Vec<ThesisRow>, CliError> {
    if let Some(out) = out {
        crate::outdir::require_empty("--out", out)?;
    }
    let mut rows = Vec::new();
    for fig in THESIS {
        let t0 = std::time::Instant::now();
        let args = ScenarioArgs { scenario: Some(fig.scenario.to_string()), quiet: true, ..Default::default() };
        let prepared = prepare(load(&args)?)?;
        let mut progress = Progress::new(fig.scenario, prepared.setup.spec.iteration.tolerance_pct, true);
        let outcome = run_prepared(prepared, &mut progress)?;
        let wall = t0.elapsed().as_secs_f64();
        let r = &outcome.result;
        if let Some(out) = out {
            let dir = RunDir::new(out.join(fig.scenario));
            write_run_dir(&dir, &outcome, || {
                record::summary(
                    &outcome.prepared.setup,
                    r,
                    &outcome.prepared.channels,
                    wall,
                    1,
                    &dir.path().display().to_string(),
                )
            })?;
        }
        let row = ThesisRow {
            scenario: fig.scenario.to_string(),
            thesis_iterations: fig.iterations,
            thesis_error_pct: fig.error_pct.to_vec(),
            thesis_converged: fig.converged,
            iterations: r.iterations,
            error_pct: r.error_pct.clone(),
            united_error_pct: r.united_error_pct,
            clean_error_pct: r.clean_error_pct.clone(),
            force_error_pct: r.force_error_pct.clone(),
            status: r.status.as_str().to_string(),
            converged: r.status == rigloop_estimator::Status::Converged,
            wall_s: wall,
        };
        if !quiet {
            eprintln!(
                "{}: {} after {} ({:.2} s)",
                row.scenario,
                row.status,
                crate::plural(row.iterations as u64, "iteration"),
                wall
            );
        }
        rows.push(row);
    }
    Ok(rows)
}

fn fmt_list(v: &[f64]) -> String {
    v.iter().map(|x| format!("{x:.4}")).collect::<Vec<_>>().join(", ")
}

/// The marker lines around the generated table in README.md.
pub const README_MARKERS: (&str, &str) =
    ("<!-- thesis-table: generated by `rigloop thesis --markdown` -->", "<!-- thesis-table end -->");

/// The thesis table as Markdown: thesis beside ours. United rows give the united error, the
/// 4-DOF rows one error per channel.
pub fn table(rows: &[ThesisRow]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| scenario | thesis iter | ours iter | thesis error % | our error % | clean error % | force error % | thesis | ours |"
    );
    let _ = writeln!(s, "| --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    for r in rows {
        let ours =
            if r.thesis_error_pct.len() == 1 { format!("{:.4}", r.united_error_pct) } else { fmt_list(&r.error_pct) };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            r.scenario,
            r.thesis_iterations,
            r.iterations,
            fmt_list(&r.thesis_error_pct),
            ours,
            r.clean_error_pct.as_deref().map(fmt_list).unwrap_or_else(|| "-".into()),
            r.force_error_pct.as_deref().map(fmt_list).unwrap_or_else(|| "-".into()),
            if r.thesis_converged { "converged" } else { "not converged" },
            r.status
        );
    }
    s
}

/// [`table`] between the README markers.
pub fn markdown(rows: &[ThesisRow]) -> String {
    format!(
        "{}
{}{}
",
        README_MARKERS.0,
        table(rows),
        README_MARKERS.1
    )
}

/// The `(scenario, iterations, status)` of every row of a Markdown thesis table between the
/// README markers in `text`; `None` when the markers are missing.
pub fn parse_markdown(text: &str) -> Option<Vec<(String, u32, String)>> {
    let start = text.find(README_MARKERS.0)? + README_MARKERS.0.len();
    let end = start + text[start..].find(README_MARKERS.1)?;
    Some(
        text[start..end]
            .lines()
            .filter(|l| l.starts_with("| thesis-"))
            .filter_map(|l| {
                let cells: Vec<&str> = l.trim_matches('|').split('|').map(str::trim).collect();
                Some((cells.first()?.to_string(), cells.get(2)?.parse().ok()?, cells.last()?.to_string()))
            })
            .collect(),
    )
}
