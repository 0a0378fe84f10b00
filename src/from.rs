//! `--from RUN_DIR`: start a campaign from what an earlier one on the same rig left, its FRF
//! (no identification plays: rig time saved) and/or its final drive (the first cycle plays it),
//! instead of from nothing. Everything taken is checked against the new campaign (channels by
//! name, cycle length, sample interval, finite values) before anything plays.

use crate::error::CliError;
use rigloop_estimator::{record, CampaignSetup, Start};
use rigloop_formats::rpc3::read_rpc3;
use rigloop_rundir::{Channels, RunDir};
use std::path::PathBuf;

/// The `--from` options of `solo`, `run` and `offline start`.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct FromArgs {
    /// Start from an earlier run directory of the same rig and cycle: its FRF (frf.bin; no
    /// identification plays) and its final drive (drive.drv; the first cycle plays it as it is).
    #[arg(long, value_name = "RUN_DIR")]
    pub from: Option<PathBuf>,
    /// What --from takes: `frf`, `drive` or `frf,drive`.
    #[arg(long, value_name = "PARTS", default_value = "frf,drive", requires = "from")]
    pub from_parts: String,
}

/// The start `args` ask for, checked against the campaign on `setup` whose rig has `channels`
/// (the default start, from nothing, without `--from`).
pub fn load_start(args: &FromArgs, setup: &CampaignSetup, channels: &Channels) -> Result<Start, CliError> {
    let Some(dir) = &args.from else { return Ok(Start::default()) };
    let (mut frf, mut drive) = (false, false);
    for part in args.from_parts.split(',').map(str::trim) {
        match part {
            "frf" => frf = true,
            "drive" => drive = true,
            other => {
                return Err(CliError::input(format!(
                    "--from-parts: '{other}' is not one of frf, drive (e.g. --from-parts frf,drive)"
                )))
            }
        }
    }
    let run = RunDir::new(dir);
    let shown = dir.display();
    if !run.scenario_toml().is_file() {
        return Err(CliError::input(format!("--from {shown}: not a rigloop run directory (no scenario.toml)")));
    }
    let mut start = Start::default();
    if frf {
        let path = run.frf_bin();
        if !path.is_file() {
            return Err(CliError::input(format!("--from {shown}: holds no frf.bin (the FRF at full resolution)")));
        }
        let bytes =
            std::fs::read(&path).map_err(|e| CliError::input(format!("{}: cannot read: {e}", path.display())))?;
        let table = rigloop_rundir::frf_bin::parse_frf_bin(&bytes, &path).map_err(CliError::input)?;
        let m = record::frf_from_table(&table, &setup.outputs, &setup.inputs, setup.id_n, setup.dt)
            .map_err(|e| CliError::input(format!("{}: {e}", path.display())))?;
        start.frf = Some(m);
    }
    if drive {
        let path = run.drive_drv();
        let th = read_rpc3(&path).map_err(CliError::input)?;
        let name = path.display().to_string();
        if (th.dt - setup.dt).abs() > 1e-6 * setup.dt {
            return Err(CliError::input(format!(
                "{name}: sampled every {} s, this campaign every {} s",
                th.dt, setup.dt
            )));
        }
        if th.samples() != setup.n {
            return Err(CliError::input(format!(
                "{name}: holds {} samples per channel, this campaign's cycle {}",
                th.samples(),
                setup.n
            )));
        }
        let inputs: Vec<&str> = channels.inputs.iter().map(|c| c.name.as_str()).collect();
        let columns: Vec<&str> = th.channels.iter().map(|c| c.name.as_str()).collect();
        let (order, _) = crate::channels::map_channels(&inputs, &columns, &name).map_err(CliError::input)?;
        let values = crate::channels::interleave(&th, &order, 0..setup.n, &name).map_err(CliError::input)?;
        start.drive = Some(values);
    }
    Ok(start)
}
