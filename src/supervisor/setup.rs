//! Before the processes start: the run directory of the campaign, fresh (the scenario loaded
//! and prepared exactly as `solo` does, then written with its hand-over files) or that of a
//! campaign to resume (`--resume`, its scenario read back).

use crate::error::CliError;
use crate::load::{load, ScenarioArgs};
use crate::prepare::prepare;
use rigloop_rundir::{RunDir, TargetChannels};
use rigloop_scenario::realtime::RealtimeSpec;
use std::path::Path;

/// A run directory ready for the processes, with what the supervisor needs of its scenario.
pub struct CampaignDir {
    /// The run directory (its `pipeline/` holds the hand-over files).
    pub dir: RunDir,
    /// How a measured target's columns were matched (fresh campaigns only).
    pub target_channels: Option<TargetChannels>,
    /// What the loader did not apply as written (fresh campaigns only).
    pub warnings: Vec<String>,
    /// The scenario's `[realtime]`.
    pub realtime: RealtimeSpec,
    /// Samples per block.
    pub block: usize,
    /// Sample period, s.
    pub dt: f64,
}

/// The run directory of the campaign to resume in `run_dir`, or of a fresh one from `scenario`.
pub fn campaign_dir(
    scenario: &ScenarioArgs,
    from: &crate::from::FromArgs,
    resume: Option<&Path>,
) -> Result<CampaignDir, CliError> {
    match resume {
        Some(run_dir) => resumed(run_dir),
        None => fresh(scenario, from),
    }
}

fn resumed(run_dir: &Path) -> Result<CampaignDir, CliError> {
    let dir = crate::resume::check(run_dir)?;
    let path = dir.scenario_toml();
    let text =
        std::fs::read_to_string(&path).map_err(|e| CliError::input(format!("{}: cannot read: {e}", path.display())))?;
    let resumed = rigloop_scenario::Scenario::from_toml_str(&text, &path.display().to_string(), &[])
        .map_err(|e| CliError::input(e.to_string()))?;
    let (block, dt) = (resumed.block, resumed.dt());
    Ok(CampaignDir { dir, target_channels: None, warnings: Vec::new(), realtime: resumed.realtime, block, dt })
}

fn fresh(scenario: &ScenarioArgs, from: &crate::from::FromArgs) -> Result<CampaignDir, CliError> {
    let mut prepared = prepare(load(scenario)?)?;
    // checked here, before anything is written; the estimator reads it from pipeline/
    prepared.start_from(from)?;
    let sc = &prepared.scenario;
    let inputs = crate::outdir::inputs_of(scenario, sc);
    let dir = crate::outdir::choose(scenario.out.as_deref(), scenario.force, &sc.name, &inputs)?;
    dir.create().map_err(CliError::runtime)?;
    let pdir = dir.pipeline_dir();
    let _ = std::fs::remove_dir_all(&pdir);
    std::fs::create_dir_all(&pdir).map_err(|e| CliError::runtime(format!("{}: cannot create: {e}", pdir.display())))?;
    dir.write_scenario(sc).map_err(CliError::runtime)?;
    dir.write_handover(&prepared.handover()).map_err(CliError::runtime)?;
    if let Some(src) = from.from.as_deref() {
        // the FRF file itself, so the estimator reads exactly what `solo` reads
        let frf_bin = prepared.start.frf.as_ref().map(|_| RunDir::new(src).frf_bin());
        dir.write_start(frf_bin.as_deref(), prepared.start.drive.as_deref()).map_err(CliError::runtime)?;
    }
    Ok(CampaignDir {
        realtime: sc.realtime.clone(),
        block: sc.block,
        dt: sc.dt(),
        dir,
        target_channels: prepared.target_channels.clone(),
        warnings: prepared.warnings.clone(),
    })
}
