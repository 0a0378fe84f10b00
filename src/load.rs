//! The scenario options shared by `run` and `solo`: which scenario, overrides, a measured target
//! file and its matching to the model's outputs.

use crate::error::CliError;
use rigloop_formats::convert::read_time_history;
use rigloop_plant::Model;
use rigloop_rundir::TargetChannels;
use rigloop_scenario::builtin::{load_builtin, DEFAULT_SCENARIO};
use rigloop_scenario::scenario::{Override, Scenario, TargetSource};
use std::path::{Path, PathBuf};

/// The scenario options (`docs/cli.md`).
#[derive(Debug, Clone, Default, clap::Args)]
pub struct ScenarioArgs {
    /// Built-in scenario to run (see `rigloop scenarios`). Without it (and without --config):
    /// thesis-4dof-nl under the product default law (its law and gains unset); name it,
    /// --scenario thesis-4dof-nl, to run the thesis' own loop.
    #[arg(long, value_name = "NAME", conflicts_with = "config")]
    pub scenario: Option<String>,
    /// Scenario file (TOML) to run instead of a built-in one.
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    /// Measured target (RPC-III .rsp/.tim or .csv): sets target.source = "file"; dt and samples
    /// come from the file (a later --set samples=N takes the first N); channels match the
    /// model's outputs by name when every output is named, by order when none is.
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
    /// `--set` and `--unset` apply in command-line order.
    #[arg(long = "unset", value_name = "KEY")]
    pub unset: Vec<String>,
    /// Sample interval in seconds of a CSV target without a time column.
    #[arg(long, value_name = "SECONDS")]
    pub dt: Option<f64>,
    /// Clear a previous run's files from a non-empty --out directory before the run (without it,
    /// a non-empty --out is refused). Only a rigloop run directory is cleared (one holding the
    /// .rigloop-run marker, or only files of rigloop's names), only rigloop's own files, and
    /// never one that holds an input of this run.
    #[arg(long)]
    pub force: bool,
    /// The `--set`/`--unset` arguments in command-line order (filled from the parsed command
    /// line by [`ScenarioArgs::order_overrides`]; when empty, sets apply before unsets).
    #[arg(skip)]
    pub ordered: Vec<OverrideArg>,
}

/// One `--set` or `--unset` argument, as given.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum OverrideArg {
    /// `--set KEY=VALUE`.
    Set(String),
    /// `--unset KEY`.
    Unset(String),
}

impl ScenarioArgs {
    /// Records the command-line order of `--set` and `--unset` from the parsed `matches` of
    /// the subcommand, so that a later argument wins whichever kind it is.
    pub fn order_overrides(&mut self, matches: &clap::ArgMatches) {
        let indexed = |id: &str| -> Vec<usize> { matches.indices_of(id).map(|i| i.collect()).unwrap_or_default() };
        let mut all: Vec<(usize, OverrideArg)> = Vec::new();
        all.extend(indexed("set").into_iter().zip(&self.set).map(|(i, v)| (i, OverrideArg::Set(v.clone()))));
        all.extend(indexed("unset").into_iter().zip(&self.unset).map(|(i, v)| (i, OverrideArg::Unset(v.clone()))));
        all.sort_by_key(|(i, _)| *i);
        self.ordered = all.into_iter().map(|(_, o)| o).collect();
    }

    fn overrides(&self) -> Vec<OverrideArg> {
        if self.ordered.len() == self.set.len() + self.unset.len() {
            return self.ordered.clone();
        }
        let sets = self.set.iter().map(|s| OverrideArg::Set(s.clone()));
        sets.chain(self.unset.iter().map(|u| OverrideArg::Unset(u.clone()))).collect()
    }
}

/// A scenario ready to set up, with its measured target (model outputs' order, interleaved).
#[derive(Debug, Clone)]
pub struct Loaded {
    /// The resolved scenario (dt and samples filled in).
    pub scenario: Scenario,
    /// Measured target values for `target.source = "file"`.
    pub measured: Option<Vec<f64>>,
    /// How the measured target's columns were matched to the outputs.
    pub target_channels: Option<TargetChannels>,
    /// What was not applied as written (also printed on stderr).
    pub warnings: Vec<String>,
}

/// The keys removed so the product default law applies (`auto`, its own gains): what
/// `rigloop run` and `solo` do to the default scenario when none is named, and what the
/// product column of `rigloop thesis` does to every thesis case.
pub const PRODUCT_DEFAULT_UNSETS: [&str; 3] = ["iteration.law", "iteration.gain", "iteration.first_gain"];

/// Loads the scenario the options name and, for a file target, its data. Warnings are printed
/// on stderr as they are found (and kept in [`Loaded::warnings`]); the channel mapping is
/// printed unless `--quiet`.
pub fn load(args: &ScenarioArgs) -> Result<Loaded, CliError> {
    let mut overrides = Vec::new();
    let mut warnings = Vec::new();
    let mut target_th = None;
    if let Some(t) = &args.target {
        let th = read_time_history(t, args.dt).map_err(CliError::input)?;
        let abs = std::path::absolute(t).unwrap_or_else(|_| t.clone());
        // The file's facts come first, so that a later --set (samples) is applied over them.
        overrides.push(Override::Set("target.source".into(), toml::Value::String("file".into())));
        overrides.push(Override::Set("target.file".into(), toml::Value::String(abs.display().to_string())));
        overrides.push(Override::Set("dt".into(), toml::Value::Float(th.dt)));
        overrides.push(Override::Set("samples".into(), toml::Value::Integer(th.samples() as i64)));
        target_th = Some(th);
    }
    if args.scenario.is_none() && args.config.is_none() {
        // No scenario named: the default case under the product default law; the thesis' own
        // loop is `--scenario thesis-4dof-nl` (docs/cli.md). The user's own overrides follow.
        overrides.extend(PRODUCT_DEFAULT_UNSETS.iter().map(|k| Override::Unset(k.to_string())));
    }
    for o in args.overrides() {
        overrides.push(match o {
            OverrideArg::Set(s) => Override::parse_set(&s).map_err(CliError::input)?,
            OverrideArg::Unset(u) => Override::parse_unset(&u).map_err(CliError::input)?,
        });
    }
    let (mut scenario, base_dir) = match &args.config {
        Some(path) => {
            let s = Scenario::from_file(path, &overrides).map_err(|e| blame_override(e, args))?;
            (s, path.parent().map(Path::to_path_buf).unwrap_or_default())
        }
        None => {
            let name = args.scenario.as_deref().unwrap_or(DEFAULT_SCENARIO);
            (load_builtin(name, &overrides).map_err(|e| blame_override(e, args))?, PathBuf::new())
        }
    };
    // An FMU plant, like a measured target, is found beside the scenario file, and the run's
    // scenario.toml keeps it by absolute path so that every process finds it.
    if let Some(fmu) = scenario.model.fmu.clone() {
        let path = if fmu.is_absolute() { fmu } else { base_dir.join(&fmu) };
        scenario.model.fmu = Some(std::path::absolute(&path).unwrap_or(path));
    }
    let mut warn = |w: String| {
        eprintln!("warning: {w}");
        warnings.push(w);
    };
    let mut target_channels = None;
    let measured = if scenario.target.source == TargetSource::File {
        let file = scenario.target.file.clone().unwrap_or_default();
        let path = if file.is_absolute() { file.clone() } else { base_dir.join(&file) };
        let th = match target_th {
            Some(th) => th,
            None => read_time_history(&path, args.dt.or(scenario.dt)).map_err(CliError::input)?,
        };
        let name = path.display().to_string();
        if !(th.dt.is_finite() && th.dt > 0.0) {
            return Err(CliError::input(format!("{name}: sample interval {} s is not a positive number", th.dt)));
        }
        for (what, dt) in [("the scenario sets dt =", scenario.dt), ("--dt is", args.dt)] {
            if let Some(dt) = dt {
                if (dt - th.dt).abs() > 1e-9 * dt.abs() {
                    // RPC-III names it DELTA_T; a CSV has it from its time column (or --dt)
                    let csv = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("csv"));
                    let interval = if csv { "its sample interval" } else { "DELTA_T" };
                    return Err(CliError::input(format!("{name}: {interval} is {} s but {what} {dt} s", th.dt)));
                }
            }
        }
        scenario.dt = Some(th.dt);
        // The run's scenario.toml must find the file from anywhere: keep it by absolute path.
        scenario.target.file = Some(std::path::absolute(&path).unwrap_or(path.clone()));
        let samples = scenario.samples.unwrap_or(th.samples());
        if samples > th.samples() {
            return Err(CliError::input(format!(
                "samples: the scenario asks for {samples} samples but {name} holds {}",
                th.samples()
            )));
        }
        if samples < th.samples() {
            warn(format!(
                "samples = {samples}: only the first {samples} of the {} samples in {name} are the target",
                th.samples()
            ));
        }
        if scenario.target.noise.is_some() {
            warn(format!("target.noise is ignored: noise is added only to simulated targets, and {name} is measured"));
        }
        scenario.samples = Some(samples);
        scenario.validate("scenario").map_err(CliError::input)?;
        let model = Model::from_spec(&scenario.model).map_err(CliError::input)?;
        let (values, map) = match_channels(&model, &th, &name, samples)?;
        if !args.quiet {
            let outputs: Vec<&str> = model.outputs.iter().map(|o| o.name.as_str()).collect();
            eprintln!("{}", crate::channels::describe_mapping(&name, &outputs, &map));
        }
        target_channels = Some(map);
        Some(values)
    } else {
        if let Some(dt) = args.dt {
            return Err(CliError::input(format!(
                "--dt {dt}: applies only to a measured CSV target (--target or target.file); set the simulated sample interval with --set dt={dt}"
            )));
        }
        scenario.dt = Some(scenario.dt());
        scenario.samples = Some(scenario.samples());
        None
    };
    // The model and its step, checked here where the file is known, so the sentence names it.
    let label = match &args.config {
        Some(p) => p.display().to_string(),
        None => format!("scenario {}", args.scenario.as_deref().unwrap_or(DEFAULT_SCENARIO)),
    };
    let model = Model::from_spec(&scenario.model).map_err(|e| CliError::input(format!("{label}: {e}")))?;
    rigloop_stability::check_step(&model, scenario.dt()).map_err(|e| CliError::input(format!("{label}: {e}")))?;
    Ok(Loaded { scenario, measured, target_channels, warnings })
}

/// A scenario error about a key that a `--set` gave: the sentence says so, since the file does
/// not hold the value at fault.
fn blame_override(e: rigloop_scenario::scenario::ScenarioError, args: &ScenarioArgs) -> CliError {
    use rigloop_scenario::scenario::ScenarioError;
    if let ScenarioError::Invalid { key, .. } = &e {
        let from_set = args.set.iter().rev().find(|s| {
            let k = s.split('=').next().unwrap_or("").trim();
            !k.is_empty() && (k == key || key.starts_with(&format!("{k}.")) || k.starts_with(&format!("{key}.")))
        });
        if let Some(set) = from_set {
            return CliError::input(format!("{e} (set by --set {set})"));
        }
    }
    CliError::input(e)
}

/// The file's channels in the model's output order (`crate::channels` says how they are
/// matched), with the mapping used.
fn match_channels(
    model: &Model,
    th: &rigloop_formats::TimeHistory,
    file: &str,
    samples: usize,
) -> Result<(Vec<f64>, TargetChannels), CliError> {
    let names: Vec<&str> = model.outputs.iter().map(|o| o.name.as_str()).collect();
    let columns: Vec<&str> = th.channels.iter().map(|c| c.name.as_str()).collect();
    let (order, map) = crate::channels::map_channels(&names, &columns, file).map_err(CliError::input)?;
    for (o, &c) in order.iter().enumerate() {
        crate::channels::check_unit(file, &th.channels[c], &model.outputs[o].name, &model.outputs[o].unit)
            .map_err(CliError::input)?;
    }
    let out = crate::channels::interleave(th, &order, 0..samples, file).map_err(CliError::input)?;
    Ok((out, map))
}
