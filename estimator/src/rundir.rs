//! The run directory of DESIGN section 6: resolved scenario, summary, convergence and FRF tables,
//! RPC-III target/drive/response files. The summary is written last, so a directory with a
//! `summary.json` is complete. Here, not in the orchestrator, so the estimator process can write
//! its results itself.

/// A run directory file could not be written: one sentence naming the path.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct RunDirError(pub String);

/// Shorthand for this module's results.
pub type Result<T> = std::result::Result<T, RunDirError>;

use crate::summary::Summary;
use crate::{CampaignResult, CampaignSetup};
use rigloop_shared::rpc3::{write_rpc3, DataType, Rpc3WriteOptions};
use rigloop_shared::{ChannelInfo, TimeHistory, TimeType};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The default run directory: `runs/<scenario>-<UTC timestamp>-<pid>/`.
pub fn default_run_dir(scenario: &str) -> PathBuf {
    let t = rigloop_shared::clock::UtcTime::now();
    let stamp = format!("{:04}{:02}{:02}T{:02}{:02}{:02}Z", t.year, t.month, t.day, t.hour, t.minute, t.second);
    PathBuf::from("runs").join(format!("{scenario}-{stamp}-{}", std::process::id()))
}

/// Creates the run directory (and `plots/`).
pub fn create(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir.join("plots"))
        .map_err(|e| RunDirError(format!("{}: cannot create the run directory: {e}", dir.display())))
}

fn write_file_inner(path: &Path, text: &str) -> Result<()> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, text)
        .and_then(|_| std::fs::rename(&tmp, path))
        .map_err(|e| RunDirError(format!("{}: cannot write: {e}", path.display())))
}

/// `convergence.csv`: `iteration,channel,error_pct`, channel by output name.
pub fn convergence_csv(setup: &CampaignSetup, result: &CampaignResult) -> String {
    let mut s = String::from("iteration,channel,error_pct\n");
    for h in &result.history {
        for (o, e) in setup.model.outputs.iter().zip(&h.error_pct) {
            let _ = writeln!(s, "{},{},{}", h.iteration, o.name, e);
        }
    }
    s
}

/// `frf.csv`: `frequency_hz,output,input,magnitude,phase_deg,coherence` on every identified line.
pub fn frf_csv(setup: &CampaignSetup, result: &CampaignResult) -> String {
    let frf = &result.frf;
    let mut s = String::from("frequency_hz,output,input,magnitude,phase_deg,coherence\n");
    for k in 0..frf.lines() {
        if !frf.active[k] {
            continue;
        }
        let h = frf.at(k);
        let c = frf.coherence_at(k);
        for (i, o) in setup.model.outputs.iter().enumerate() {
            for (j, inp) in setup.model.inputs.iter().enumerate() {
                let v = h[i * frf.n_in + j];
                let _ = writeln!(
                    s,
                    "{},{},{},{},{},{}",
                    frf.frequency(k),
                    o.name,
                    inp.name,
                    v.norm(),
                    v.arg().to_degrees(),
                    c[i * frf.n_in + j]
                );
            }
        }
    }
    s
}

fn write_history(path: &Path, dt: f64, channels: Vec<ChannelInfo>, values: &[f64], tt: TimeType) -> Result<()> {
    let th = TimeHistory::from_interleaved(dt, channels, values, tt);
    let opts = Rpc3WriteOptions { data_type: DataType::FloatingPoint, ..Rpc3WriteOptions::default() };
    write_rpc3(path, &th, &opts).map_err(|e| RunDirError(format!("{}: cannot write: {e}", path.display())))
}

/// Writes everything but the plots and the summary.
pub fn write_results(dir: &Path, setup: &CampaignSetup, result: &CampaignResult) -> Result<()> {
    write_file(&dir.join("convergence.csv"), &convergence_csv(setup, result))?;
    write_data(dir, setup, result)
}

/// Writes a text file atomically (temporary file, then rename).
pub fn write_file(path: &Path, text: &str) -> Result<()> {
    write_file_inner(path, text)
}

/// Writes everything but the plots, the summary and `convergence.csv` (which the recorder writes
/// in a pipeline run): scenario, FRF table and the RPC-III files.
pub fn write_data(dir: &Path, setup: &CampaignSetup, result: &CampaignResult) -> Result<()> {
    write_file(&dir.join("scenario.toml"), &setup.scenario.to_toml())?;
    write_file(&dir.join("frf.csv"), &frf_csv(setup, result))?;
    let outs: Vec<ChannelInfo> = setup.model.outputs.iter().map(|o| ChannelInfo::new(&o.name, &o.unit)).collect();
    let ins: Vec<ChannelInfo> = setup.model.inputs.iter().map(|i| ChannelInfo::new(&i.name, "N")).collect();
    let dt = setup.dt;
    write_history(&dir.join("target.rsp"), dt, outs.clone(), &setup.target.values, TimeType::Response)?;
    write_history(&dir.join("response.rsp"), dt, outs.clone(), &result.final_response, TimeType::Response)?;
    write_history(&dir.join("drive.drv"), dt, ins.clone(), &result.final_drive, TimeType::Drive)?;
    if let Some(f) = &setup.target.force {
        write_history(&dir.join("force.drv"), dt, ins, f, TimeType::Drive)?;
    }
    if let Some(c) = &setup.target.clean {
        write_history(&dir.join("clean_target.rsp"), dt, outs, c, TimeType::Response)?;
    }
    Ok(())
}

/// Writes `summary.json` (last: its presence marks a complete run directory).
pub fn write_summary(dir: &Path, summary: &Summary) -> Result<()> {
    write_file(&dir.join("summary.json"), &(summary.to_json() + "\n"))
}
