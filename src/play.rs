//! `rigloop play`: a drive file played on the scenario's simulated rig, its response written to
//! a file: the rig of an offline campaign (`docs/offline.md`) when there is no real one, so the
//! whole file loop runs, and is tested, on one machine.

use crate::error::CliError;
use crate::load::{load, ScenarioArgs};
use rigloop_formats::convert::{read_time_history, write_time_history};
use rigloop_formats::{ChannelInfo, TimeHistory, TimeType};
use rigloop_plant::{Model, SimulatedRig, Simulator};
use rigloop_rig::{Phase, PlayRequest};
use std::path::PathBuf;

/// `rigloop play` arguments.
#[derive(Debug, Clone, clap::Args)]
pub struct PlayArgs {
    /// Built-in scenario whose model is the rig (see `rigloop scenarios`); default thesis-4dof-nl.
    #[arg(long, value_name = "NAME", conflicts_with = "config")]
    pub scenario: Option<String>,
    /// Scenario file (TOML) whose model is the rig.
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    /// Override a dotted scenario key, e.g. --set model.params.ks=20000.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// The drive to play (RPC-III or CSV): one channel per model input, matched by name (or by
    /// order when unnamed), at the scenario's sample interval.
    pub drive: PathBuf,
    /// The response file to write (RPC-III .rsp or .csv, by extension).
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Overwrite --out when it exists.
    #[arg(long)]
    pub force: bool,
    /// Print exactly one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Plays the drive from rest to its end and writes the outputs; returns the exit code (0 played,
/// 1 the simulated specimen diverged and no response was written).
pub fn play(args: &PlayArgs) -> Result<u8, CliError> {
    if args.out.exists() && !args.force {
        return Err(CliError::input(format!(
            "--out {}: exists; choose another file or pass --force to overwrite it",
            args.out.display()
        )));
    }
    if args.out.canonicalize().ok().is_some_and(|o| args.drive.canonicalize().ok() == Some(o)) {
        return Err(CliError::input(format!("--out {}: is the drive being played", args.out.display())));
    }
    let sargs = ScenarioArgs {
        scenario: args.scenario.clone(),
        config: args.config.clone(),
        set: args.set.clone(),
        quiet: true,
        ..Default::default()
    };
    let loaded = load(&sargs)?;
    let scenario = &loaded.scenario;
    let model = Model::from_spec(&scenario.model).map_err(|e| CliError::input(format!("model: {e}")))?;
    let dt = scenario.dt();
    let th = read_time_history(&args.drive, Some(dt)).map_err(CliError::input)?;
    let shown = args.drive.display().to_string();
    if (th.dt - dt).abs() > 1e-6 * dt {
        return Err(CliError::input(format!(
            "{shown}: sampled every {} s, but the scenario's rig runs every {dt} s",
            th.dt
        )));
    }
    let inputs: Vec<&str> = model.inputs.iter().map(|i| i.name.as_str()).collect();
    let columns: Vec<&str> = th.channels.iter().map(|c| c.name.as_str()).collect();
    let (order, _) = crate::channels::map_channels(&inputs, &columns, &shown)
        .map_err(|e| CliError::input(format!("{e} (as the drive of the model's inputs)")))?;
    for (i, &c) in order.iter().enumerate() {
        crate::channels::check_unit(&shown, &th.channels[c], &model.inputs[i].name, "N").map_err(CliError::input)?;
    }
    let samples = th.samples();
    let drive = crate::channels::interleave(&th, &order, 0..samples, &shown).map_err(CliError::input)?;
    let mut rig = SimulatedRig::new(Simulator::try_new(&model, dt).map_err(CliError::runtime)?, None);
    rig.begin(&PlayRequest { phase: Phase::Iteration, cycle: 0, lead_in: 0, measured: 1 });
    let mut response = vec![0.0; samples * model.n_outputs()];
    if let Err(e) = rig.process_block(&drive, &mut response, false) {
        let d = match e {
            rigloop_plant::SimError::Diverged(d) => d,
            rigloop_plant::SimError::Fmu(e) => return Err(CliError::runtime(format!("{shown}: {e}"))),
        };
        let message = format!(
            "{shown}: the simulated specimen diverged at sample {} ({:.3} s); no response written",
            d.sample,
            d.sample as f64 * dt
        );
        if args.json {
            println!("{}", serde_json::json!({"played": false, "diverged_at_sample": d.sample, "message": message}));
        } else {
            eprintln!("rigloop: {message}");
        }
        return Ok(1);
    }
    let outputs: Vec<ChannelInfo> = model.outputs.iter().map(|o| ChannelInfo::new(&o.name, &o.unit)).collect();
    let out = TimeHistory::from_interleaved(dt, outputs, &response, TimeType::Response);
    write_time_history(&args.out, &out).map_err(CliError::input)?;
    let seconds = samples as f64 * dt;
    if args.json {
        println!(
            "{}",
            serde_json::json!({"played": true, "drive": shown, "response": args.out.display().to_string(),
                "samples": samples, "seconds": seconds, "scenario": scenario.name})
        );
    } else {
        eprintln!("{shown} -> {}: {samples} samples, {seconds:.2} s played on '{}'", args.out.display(), scenario.name);
    }
    Ok(0)
}
