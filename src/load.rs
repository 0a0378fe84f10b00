//! The scenario options shared by `run` and `solo`: which scenario, overrides, a measured target
//! file and its matching to the model's outputs.

use crate::error::CliError;
use rigloop_formats::convert::read_time_history;
use rigloop_plant::Model;
use rigloop_scenario::builtin::{load_builtin, DEFAULT_SCENARIO};
use rigloop_scenario::scenario::{Override, Scenario, TargetSource};
use std::path::{Path, PathBuf};

/// The scenario options (`docs/cli.md`).
#[derive(Debug, Clone, Default, clap::Args)]
pub struct ScenarioArgs {
    /// Built-in scenario to run (see `rigloop scenarios`); default thesis-4dof-nl.
    #[arg(long, value_name = "NAME", conflicts_with = "config")]
    pub scenario: Option<String>,
    /// Scenario file (TOML) to run instead of a built-in one.
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    /// Measured target (RPC-III .rsp/.tim or .csv): sets target.source = "file"; dt and samples
    /// come from the file; channels match the model's outputs by name, else by order.
    #[arg(long, value_name = "FILE")]
    pub target: Option<PathBuf>,
    /// Run directory (default runs/<scenario>-<UTC time>-<pid>/).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print exactly one JSON object on stdout (progress and logs go to stderr).
    #[arg(long)]
    pub json: bool,
    /// No progress output.
    #[arg(long)]
    pub quiet: bool,
    /// Override a dotted scenario key with a TOML value, e.g. --set iteration.gain=0.8.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Remove a scenario key so the product default applies, e.g. --unset iteration.first_gain.
    #[arg(long = "unset", value_name = "KEY")]
    pub unset: Vec<String>,
}

/// A scenario ready to set up, with its measured target (model outputs' order, interleaved).
#[derive(Debug, Clone)]
pub struct Loaded {
    /// The resolved scenario (dt and samples filled in).
    pub scenario: Scenario,
    /// Measured target values for `target.source = "file"`.
    pub measured: Option<Vec<f64>>,
}

/// Loads the scenario the options name and, for a file target, its data.
pub fn load(args: &ScenarioArgs) -> Result<Loaded, CliError> {
    let mut overrides = Vec::new();
    for s in &args.set {
        overrides.push(Override::parse_set(s).map_err(CliError::input)?);
    }
    for u in &args.unset {
        overrides.push(Override::parse_unset(u).map_err(CliError::input)?);
    }
    let mut target_th = None;
    if let Some(t) = &args.target {
        let th = read_time_history(t, None).map_err(CliError::input)?;
        overrides.push(Override::Set("target.source".into(), toml::Value::String("file".into())));
        overrides.push(Override::Set("target.file".into(), toml::Value::String(t.display().to_string())));
        overrides.push(Override::Set("dt".into(), toml::Value::Float(th.dt)));
        overrides.push(Override::Set("samples".into(), toml::Value::Integer(th.samples() as i64)));
        target_th = Some(th);
    }
    let (mut scenario, base_dir) = match &args.config {
        Some(path) => {
            let s = Scenario::from_file(path, &overrides).map_err(CliError::input)?;
            (s, path.parent().map(Path::to_path_buf).unwrap_or_default())
        }
        None => {
            let name = args.scenario.as_deref().unwrap_or(DEFAULT_SCENARIO);
            (load_builtin(name, &overrides).map_err(CliError::input)?, PathBuf::new())
        }
    };
    let measured = if scenario.target.source == TargetSource::File {
        let file = scenario.target.file.clone().unwrap_or_default();
        let th = match target_th {
            Some(th) => th,
            None => {
                let path = if file.is_absolute() { file.clone() } else { base_dir.join(&file) };
                let th = read_time_history(&path, scenario.dt).map_err(CliError::input)?;
                if let Some(dt) = scenario.dt {
                    if (dt - th.dt).abs() > 1e-9 * dt.abs() {
                        return Err(CliError::input(format!(
                            "{}: DELTA_T is {} s but the scenario sets dt = {dt} s",
                            path.display(),
                            th.dt
                        )));
                    }
                }
                th
            }
        };
        let name = file.display().to_string();
        if !(th.dt.is_finite() && th.dt > 0.0) {
            return Err(CliError::input(format!("{name}: sample interval {} s is not a positive number", th.dt)));
        }
        scenario.dt = Some(th.dt);
        let samples = scenario.samples.unwrap_or(th.samples());
        if samples > th.samples() {
            return Err(CliError::input(format!(
                "samples: the scenario asks for {samples} samples but {name} holds {}",
                th.samples()
            )));
        }
        scenario.samples = Some(samples);
        scenario.validate("scenario").map_err(CliError::input)?;
        let model = Model::from_spec(&scenario.model).map_err(CliError::input)?;
        Some(match_channels(&model, &th, &name, samples)?)
    } else {
        scenario.dt = Some(scenario.dt());
        scenario.samples = Some(scenario.samples());
        None
    };
    Ok(Loaded { scenario, measured })
}

/// The file's channels in the model's output order: by name when the file names every output,
/// else by order when the counts agree.
fn match_channels(
    model: &Model,
    th: &rigloop_formats::TimeHistory,
    file: &str,
    samples: usize,
) -> Result<Vec<f64>, CliError> {
    let names: Vec<&str> = model.outputs.iter().map(|o| o.name.as_str()).collect();
    let by_name: Option<Vec<usize>> =
        names.iter().map(|n| th.channels.iter().position(|c| c.name.trim().eq_ignore_ascii_case(n))).collect();
    let order: Vec<usize> = match by_name {
        Some(idx) => idx,
        None if th.n_channels() == names.len() => (0..names.len()).collect(),
        None => {
            return Err(CliError::input(format!(
            "{file}: holds {} channels but the model has {} outputs ({}), and its channel names do not name them all",
            th.n_channels(),
            names.len(),
            names.join(", ")
        )))
        }
    };
    let mut out = Vec::with_capacity(samples * names.len());
    for i in 0..samples {
        for &c in &order {
            let v = th.data[c][i];
            if !v.is_finite() {
                return Err(CliError::input(format!(
                    "{file}: channel '{}' sample {i} is not a finite number",
                    th.channels[c].name
                )));
            }
            out.push(v);
        }
    }
    Ok(out)
}
