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
    /// Ours, under the thesis' law and gains (flattened into the row: contract keys).
    #[serde(flatten)]
    pub ours: CaseResult,
    /// Wall time of this row, seconds.
    pub wall_s: f64,
    /// The same case under the product default (no law or gain set; the 1-DOF rows with their
    /// model structure declared, as a user who knows the rig would).
    pub product: ProductResult,
}

/// One case under the product default (`product` of a [`ThesisRow`]).
#[derive(Debug, Clone, Serialize)]
pub struct ProductResult {
    /// The law asked for (the product default).
    pub law: String,
    /// The law that ran (e.g. `restoring-force` under `auto` with a declared structure).
    pub law_ran: Option<String>,
    /// The declared model structure, when one is.
    pub structure: Option<String>,
    /// How the case ended under it.
    #[serde(flatten)]
    pub result: CaseResult,
}

/// How one campaign of a thesis case ended (under the thesis' law or the product default).
#[derive(Debug, Clone, Serialize)]
pub struct CaseResult {
    /// Drive cycles played.
    pub iterations: u32,
    /// Final errors per channel.
    pub error_pct: Vec<f64>,
    /// United error.
    pub united_error_pct: f64,
    /// Against the clean target.
    pub clean_error_pct: Option<Vec<f64>>,
    /// Drive against the true force.
    pub force_error_pct: Option<Vec<f64>>,
    /// Drive peak against the true force's, per input.
    pub drive_peak_ratio: Option<Vec<f64>>,
    /// Status.
    pub status: String,
    /// Converged flag.
    pub converged: bool,
}

impl CaseResult {
    fn of(r: &rigloop_estimator::CampaignResult) -> CaseResult {
        CaseResult {
            iterations: r.iterations,
            error_pct: r.error_pct.clone(),
            united_error_pct: r.united_error_pct,
            clean_error_pct: r.clean_error_pct.clone(),
            force_error_pct: r.force_error_pct.clone(),
            drive_peak_ratio: r.drive_peak_ratio.clone(),
            status: r.status.as_str().to_string(),
            converged: r.status == rigloop_estimator::Status::Converged,
        }
    }
}

/// The model structure a user who knows the rig would declare for a thesis case: the 1-DOF
/// cases are one lumped mass on a (linear or cubic) spring and a damper, which the thesis
/// states; the quarter and half cars have more coordinates than a declared structure covers.
pub fn declared_structure(scenario: &str) -> Option<&'static str> {
    if scenario.starts_with("thesis-1dof-lin") {
        Some("sdof-linear")
    } else if scenario.starts_with("thesis-1dof-nl") {
        Some("sdof-cubic")
    } else {
        None
    }
}

/// The product default's overrides for a thesis case: its law and gains removed, its
/// structure declared where [`declared_structure`] knows it.
fn product_overrides(scenario: &str) -> (Vec<String>, Vec<String>) {
    let set = declared_structure(scenario).map(|s| format!("iteration.structure=\"{s}\"")).into_iter().collect();
    let unset = crate::load::PRODUCT_DEFAULT_UNSETS.map(String::from).to_vec();
    (set, unset)
}

/// One campaign of a thesis case: `set`/`unset` applied, its run directory written below
/// `out` as `dir_name` when `out` is given.
fn run_case(
    scenario: &str,
    set: Vec<String>,
    unset: Vec<String>,
    out: Option<&Path>,
    dir_name: &str,
) -> Result<(rigloop_estimator::CampaignResult, f64), CliError> {
    let t0 = std::time::Instant::now();
    let args = ScenarioArgs { scenario: Some(scenario.to_string()), quiet: true, set, unset, ..Default::default() };
    let prepared = prepare(load(&args)?)?;
    let mut progress = Progress::new(scenario, prepared.setup.spec.iteration.tolerance_pct, true);
    let outcome = run_prepared(prepared, &mut progress)?;
    let wall = t0.elapsed().as_secs_f64();
    if let Some(out) = out {
        let dir = RunDir::new(out.join(dir_name));
        write_run_dir(&dir, &outcome, || {
            record::summary(
                &outcome.prepared.setup,
                &outcome.result,
                &outcome.prepared.channels,
                wall,
                1,
                &dir.path().display().to_string(),
            )
        })?;
    }
    Ok((outcome.result, wall))
}

/// Runs every thesis case; with `out`, each gets a run directory below it.
pub fn run_all(quiet: bool, out: Option<&Path>) -> Result<Vec<ThesisRow>, CliError> {
    if let Some(out) = out {
        crate::outdir::require_empty("--out", out)?;
    }
    let mut rows = Vec::new();
    for fig in THESIS {
        let (r, wall) = run_case(fig.scenario, Vec::new(), Vec::new(), out, fig.scenario)?;
        let (set, unset) = product_overrides(fig.scenario);
        let (p, p_wall) = run_case(fig.scenario, set, unset, out, &format!("{}-product", fig.scenario))?;
        let row = ThesisRow {
            scenario: fig.scenario.to_string(),
            thesis_iterations: fig.iterations,
            thesis_error_pct: fig.error_pct.to_vec(),
            thesis_converged: fig.converged,
            ours: CaseResult::of(&r),
            wall_s: wall,
            product: ProductResult {
                law: p.law.as_str().to_string(),
                law_ran: p.law_ran.map(|l| l.as_str().to_string()),
                structure: declared_structure(fig.scenario).map(String::from),
                result: CaseResult::of(&p),
            },
        };
        let wall = wall + p_wall;
        if !quiet {
            eprintln!(
                "{}: thesis law {} after {}, product default {} after {} ({:.2} s)",
                row.scenario,
                row.ours.status,
                crate::plural(row.ours.iterations as u64, "iteration"),
                row.product.result.status,
                crate::plural(row.product.result.iterations as u64, "iteration"),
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

/// The thesis table as Markdown: the thesis' figures, ours under the thesis' law and gains,
/// ours under the product default. United rows give the united error, the 4-DOF rows one error
/// per channel; `peak x` is the drive's peak over the true force's.
pub fn table(rows: &[ThesisRow]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| scenario | thesis iter | ours iter | thesis error % | our error % | clean error % | force error % | peak x | thesis | ours | product law | product iter | product error % | product clean % | product force % | product peak x | product |"
    );
    let _ = writeln!(s, "|{}", " --- |".repeat(17));
    let opt = |v: &Option<Vec<f64>>| v.as_deref().map(fmt_list).unwrap_or_else(|| "-".into());
    let peak = |v: &Option<Vec<f64>>| {
        v.as_deref()
            .map(|v| v.iter().map(|x| format!("{x:.2}")).collect::<Vec<_>>().join(", "))
            .unwrap_or_else(|| "-".into())
    };
    for r in rows {
        let united = r.thesis_error_pct.len() == 1;
        let err = |c: &CaseResult| if united { format!("{:.4}", c.united_error_pct) } else { fmt_list(&c.error_pct) };
        let (o, p) = (&r.ours, &r.product);
        let law = match (&p.law_ran, &p.structure) {
            (Some(ran), Some(st)) if *ran != p.law => format!("{} ({ran}, {st})", p.law),
            (Some(ran), None) if *ran != p.law => format!("{} ({ran})", p.law),
            (_, Some(st)) => format!("{} ({st})", p.law),
            _ => p.law.clone(),
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            r.scenario,
            r.thesis_iterations,
            o.iterations,
            fmt_list(&r.thesis_error_pct),
            err(o),
            opt(&o.clean_error_pct),
            opt(&o.force_error_pct),
            peak(&o.drive_peak_ratio),
            if r.thesis_converged { "converged" } else { "not converged" },
            o.status,
            law,
            p.result.iterations,
            err(&p.result),
            opt(&p.result.clean_error_pct),
            opt(&p.result.force_error_pct),
            peak(&p.result.drive_peak_ratio),
            p.result.status,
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

/// One row of a Markdown thesis table as [`parse_markdown`] reads it: the scenario, then
/// iterations and status under the thesis' law and under the product default.
pub type TableRow = (String, u32, String, u32, String);

/// The [`TableRow`] of every row of a Markdown thesis table between the README markers in
/// `text`; `None` when the markers are missing.
pub fn parse_markdown(text: &str) -> Option<Vec<TableRow>> {
    let start = text.find(README_MARKERS.0)? + README_MARKERS.0.len();
    let end = start + text[start..].find(README_MARKERS.1)?;
    Some(
        text[start..end]
            .lines()
            .filter(|l| l.starts_with("| thesis-"))
            .filter_map(|l| {
                let cells: Vec<&str> = l.trim_matches('|').split('|').map(str::trim).collect();
                Some((
                    cells.first()?.to_string(),
                    cells.get(2)?.parse().ok()?,
                    cells.get(9)?.to_string(),
                    cells.get(11)?.parse().ok()?,
                    cells.get(16)?.to_string(),
                ))
            })
            .collect(),
    )
}
