//! A finished campaign into its run directory: the resolved scenario, the FRF table, the
//! target, final response and final drive as RPC-III files (32-bit float) and, for simulated
//! targets, the true force and the clean target; `convergence.csv` too unless the recorder
//! writes it (a pipeline run). The summary is written separately, last.

use crate::convergence::ConvergenceTable;
use crate::frf::IdentifiedFrf;
use crate::handover::Channels;
use crate::{Result, RunDir};
use rigloop_formats::rpc3::{write_rpc3, DataType, Rpc3WriteOptions};
use rigloop_formats::{ChannelInfo, TimeHistory, TimeType};
use rigloop_scenario::Scenario;
use std::path::Path;

/// A finished campaign as plain data: what [`RunDir::write_results`] writes. The estimator's
/// result becomes one at its edge (`rigloop_estimator::record::results`).
#[derive(Debug, Clone)]
pub struct CampaignResults<'a> {
    /// The resolved scenario.
    pub scenario: &'a Scenario,
    /// Sample interval, s.
    pub dt: f64,
    /// The identified FRF, borrowed from the campaign's result.
    pub frf: IdentifiedFrf<'a>,
    /// Errors per output and cycle.
    pub convergence: ConvergenceTable,
    /// Durability figures per output and cycle (`acceptance.csv`).
    pub acceptance: crate::AcceptanceTable,
    /// The target as the campaign saw it: outputs interleaved.
    pub target: &'a [f64],
    /// The noise-free target (simulated targets).
    pub clean_target: Option<&'a [f64]>,
    /// The true road force (simulated targets): inputs interleaved.
    pub force: Option<&'a [f64]>,
    /// The final drive's measured response.
    pub final_response: &'a [f64],
    /// The final drive.
    pub final_drive: &'a [f64],
    /// The campaign's status when it did not converge (`diverged`, `max-iterations`,
    /// `aborted`, `interrupted`): written into `drive.drv`'s header as
    /// [`DRIVE_STATUS_KEY`], so the file says it is not a converged drive. `None` for a
    /// converged campaign (its header has no such record).
    pub unconverged_status: Option<String>,
}

/// The RPC-III header key of `drive.drv` that holds the status of a campaign that did not
/// converge (`docs/run-directory.md`).
pub const DRIVE_STATUS_KEY: &str = "RIGLOOP_STATUS";

/// Whether `convergence.csv` is written here or streamed by the recorder.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Convergence {
    /// Written here, whole.
    Write,
    /// The recorder streams it.
    Recorded,
}

fn write_history(path: &Path, dt: f64, channels: Vec<ChannelInfo>, values: &[f64], tt: TimeType) -> Result<()> {
    write_history_with(path, dt, channels, values, tt, Vec::new())
}

fn write_history_with(
    path: &Path,
    dt: f64,
    channels: Vec<ChannelInfo>,
    values: &[f64],
    tt: TimeType,
    extra_headers: Vec<(String, String)>,
) -> Result<()> {
    let th = TimeHistory::from_interleaved(dt, channels, values, tt);
    let opts = Rpc3WriteOptions { data_type: DataType::FloatingPoint, extra_headers, ..Rpc3WriteOptions::default() };
    Ok(write_rpc3(path, &th, &opts)?)
}

impl RunDir {
    /// Writes everything of a finished campaign but the plots and the summary.
    pub fn write_results(&self, r: &CampaignResults, channels: &Channels, convergence: Convergence) -> Result<()> {
        if convergence == Convergence::Write {
            self.write_convergence(&r.convergence)?;
        }
        self.write_scenario(r.scenario)?;
        self.write_acceptance(&r.acceptance)?;
        // Full resolution in frf.bin; frf.csv decimated for people (frf_bin.rs).
        self.write_frf_bin(&r.frf)?;
        self.write_frf(&crate::frf_bin::decimated_table(&r.frf))?;
        let info = |v: &[crate::ChannelLabel]| v.iter().map(|c| ChannelInfo::new(&c.name, &c.unit)).collect::<Vec<_>>();
        let (outs, ins) = (info(&channels.outputs), info(&channels.inputs));
        let dt = r.dt;
        write_history(&self.target_rsp(), dt, outs.clone(), r.target, TimeType::Response)?;
        write_history(&self.response_rsp(), dt, outs.clone(), r.final_response, TimeType::Response)?;
        let status = r.unconverged_status.iter().map(|s| (DRIVE_STATUS_KEY.to_string(), s.clone())).collect();
        write_history_with(&self.drive_drv(), dt, ins.clone(), r.final_drive, TimeType::Drive, status)?;
        if let Some(f) = r.force {
            write_history(&self.force_drv(), dt, ins, f, TimeType::Drive)?;
        }
        // Only when noise was added: a noise-free target would be written twice.
        if let Some(c) = r.clean_target.filter(|c| !same_bits(c, r.target)) {
            write_history(&self.clean_target_rsp(), dt, outs, c, TimeType::Response)?;
        }
        Ok(())
    }
}

/// Whether two sample sets hold exactly the same numbers (bit patterns).
fn same_bits(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(p, q)| p.to_bits() == q.to_bits())
}
