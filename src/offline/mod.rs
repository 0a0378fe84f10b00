//! `rigloop offline`: the campaign run through files, for a rig whose own controller plays drive
//! files and records responses (MTS, Instron, Servotest, Moog: every such controller can). Each
//! step is one command: `start` writes the identification drives, `identify` takes their
//! recorded responses and writes the first drive, `next` takes the response to the last drive
//! and writes the next one or ends the campaign (`docs/offline.md`).
//!
//! The campaign between steps is the estimator's checkpoint (`Campaign::checkpoint`, the law's
//! state included) plus `offline/state.json`, which says what was written and what was taken.
//! A step computes everything, writes its new files, and commits by replacing `state.json`
//! atomically: a step that fails or is killed leaves the campaign where it was, and running it
//! again does it again. A step repeated with the same response files after it committed reports
//! what it reported the first time.

use crate::error::CliError;
use crate::load::{load, ScenarioArgs};
use crate::prepare::prepare;
use rigloop_estimator::{record, Campaign, CampaignSetup, Event, LawPlanner, Truths};
use rigloop_formats::convert::read_time_history;
use rigloop_formats::csv::write_csv;
use rigloop_formats::rpc3::{write_rpc3, DataType, Rpc3WriteOptions};
use rigloop_formats::{ChannelInfo, TimeHistory, TimeType};
use rigloop_rig::{Phase, PlayRequest};
use rigloop_rundir::{drive_digest, Channels, Convergence, RunDir, Summary};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The folder of a run directory that holds an offline campaign's state.
pub const OFFLINE_DIR: &str = "offline";

mod words;
use words::{text, write_play_md};

/// How the drive files of an offline campaign are written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum FileFormat {
    /// RPC-III `.drv` files, 32-bit float samples (what rig controllers play).
    Rpc3,
    /// CSV files with every digit of every sample (the loop is then bit-identical to `solo`).
    Csv,
}

impl FileFormat {
    fn extension(self) -> &'static str {
        match self {
            FileFormat::Rpc3 => "drv",
            FileFormat::Csv => "csv",
        }
    }
}

/// Where the campaign stands between steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
enum Stage {
    /// The identification drives are written; their responses are awaited.
    Identify,
    /// A drive cycle is written; its response is awaited.
    Iterate,
    /// The campaign has ended; the run directory holds its results.
    Done,
}

/// One drive file to play.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlayFile {
    /// File name inside the campaign directory.
    pub file: String,
    /// `identification` or `iteration`.
    pub phase: String,
    /// Identification play index or drive cycle number.
    pub cycle: u32,
    /// Leading repetitions of the cycle the rig settles in (not evaluated).
    pub lead_in: u32,
    /// Repetitions evaluated after the lead-in.
    pub measured: u32,
    /// Samples per channel in the file.
    pub samples: usize,
    /// Playing time, s.
    pub seconds: f64,
    /// Drive digest (`docs/cli.md`) of the file's first cycle as the campaign computed it.
    pub digest: String,
}

/// Response files taken by a step, with their contents' hashes (a repeated step is recognised
/// by them).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Taken {
    step: String,
    files: Vec<String>,
    sha256: Vec<String>,
}

/// `offline/state.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct State {
    scenario: String,
    format: FileFormat,
    stage: Stage,
    /// The identification drives.
    identification: Vec<PlayFile>,
    /// The drive whose response is awaited (`Iterate`).
    pending: Option<PlayFile>,
    /// The checkpoint file (in `offline/`) the next step resumes from.
    checkpoint: Option<String>,
    /// Every step's responses so far.
    taken: Vec<Taken>,
    /// Rig time the taken responses cost, s (the campaign's count, kept for `status`).
    rig_time_s: f64,
    /// The last step's report (what a repeated step prints again).
    last_report: Option<serde_json::Value>,
}

/// The `offline` steps' arguments (`docs/offline.md`).
#[derive(Debug, Clone, clap::Subcommand)]
pub enum OfflineStep {
    /// Write the identification drives to play (one file per play) and PLAY.md saying how.
    Start {
        #[command(flatten)]
        scenario: ScenarioArgs,
        /// Drive file format: rpc3 (.drv, 32-bit floats, what controllers play) or csv (every
        /// digit kept: the loop is bit-identical to `solo`).
        #[arg(long, value_enum, default_value = "rpc3")]
        format: FileFormat,
        #[command(flatten)]
        from: crate::from::FromArgs,
    },
    /// Take the identification responses (in the order of the drives), identify the FRF and
    /// write drive-001.
    Identify {
        /// The campaign directory `offline start` wrote.
        dir: PathBuf,
        /// One recorded response per identification drive, in order (RPC-III or CSV).
        #[arg(required = true)]
        responses: Vec<PathBuf>,
        /// Print exactly one JSON object on stdout.
        #[arg(long)]
        json: bool,
    },
    /// Take the response recorded for the last drive: judge it, then write the next drive or
    /// end the campaign (exit 0 converged or a next drive written, 1 ended without converging).
    Next {
        /// The campaign directory.
        dir: PathBuf,
        /// The response recorded for the last drive written (RPC-III or CSV).
        response: PathBuf,
        /// Print exactly one JSON object on stdout.
        #[arg(long)]
        json: bool,
    },
    /// Say where the campaign stands and what to play next.
    Status {
        /// The campaign directory.
        dir: PathBuf,
        /// Print exactly one JSON object on stdout.
        #[arg(long)]
        json: bool,
    },
}

impl OfflineStep {
    /// Whether the step promised one JSON object on stdout.
    pub fn json(&self) -> bool {
        match self {
            OfflineStep::Start { scenario, .. } => scenario.json,
            OfflineStep::Identify { json, .. } | OfflineStep::Next { json, .. } | OfflineStep::Status { json, .. } => {
                *json
            }
        }
    }
}

/// Runs one offline step; returns the exit code.
pub fn offline(step: &OfflineStep) -> Result<u8, CliError> {
    let (report, code) = match step {
        OfflineStep::Start { scenario, format, from } => (start(scenario, *format, from)?, 0),
        OfflineStep::Identify { dir, responses, .. } => (identify(dir, responses)?, 0),
        OfflineStep::Next { dir, response, .. } => next(dir, response)?,
        OfflineStep::Status { dir, .. } => (status(dir)?, 0),
    };
    if step.json() {
        println!("{report}");
    } else {
        print!("{}", text(&report));
    }
    Ok(code)
}

fn state_path(dir: &RunDir) -> PathBuf {
    dir.path().join(OFFLINE_DIR).join("state.json")
}

fn read_state(dir: &Path) -> Result<(RunDir, State), CliError> {
    let abs = std::path::absolute(dir).unwrap_or_else(|_| dir.to_path_buf());
    let run = RunDir::new(abs);
    let path = state_path(&run);
    if !path.is_file() {
        return Err(CliError::input(format!(
            "{}: not an offline campaign (no {}); `rigloop offline start --out DIR` makes one",
            dir.display(),
            Path::new(OFFLINE_DIR).join("state.json").display()
        )));
    }
    let state: State = rigloop_rundir::read_json(&path).map_err(CliError::input)?;
    Ok((run, state))
}

fn write_state(dir: &RunDir, state: &State) -> Result<(), CliError> {
    rigloop_rundir::write_json(&state_path(dir), state).map_err(CliError::runtime)
}

/// The campaign as `start` left it: scenario, hand-over files, setup.
struct Loaded {
    scenario: rigloop_scenario::scenario::Scenario,
    setup: CampaignSetup,
    truths: Truths,
    channels: Channels,
}

fn load_campaign(dir: &RunDir) -> Result<Loaded, CliError> {
    let scenario = dir.read_scenario().map_err(CliError::input)?;
    let handover = dir.read_handover().map_err(CliError::input)?;
    let channels = handover.channels.clone();
    let (target, truths) = record::target(handover);
    let setup = CampaignSetup::new(&scenario, channels.input_names(), channels.output_names(), target)
        .map_err(CliError::input)?;
    Ok(Loaded { scenario, setup, truths, channels })
}

fn start(args: &ScenarioArgs, format: FileFormat, from: &crate::from::FromArgs) -> Result<serde_json::Value, CliError> {
    let prepared = prepare(load(args)?)?;
    let sc = &prepared.scenario;
    let inputs = crate::outdir::inputs_of(args, sc);
    let begin = crate::from::load_start(from, &prepared.setup, &prepared.channels)?;
    let dir = crate::outdir::choose(args.out.as_deref(), args.force, &sc.name, &inputs)?;
    std::fs::create_dir_all(dir.pipeline_dir()).map_err(CliError::runtime)?;
    std::fs::create_dir_all(dir.path().join(OFFLINE_DIR)).map_err(CliError::runtime)?;
    dir.write_scenario(sc).map_err(CliError::runtime)?;
    dir.write_handover(&prepared.handover()).map_err(CliError::runtime)?;
    let loaded = load_campaign(&dir)?;
    // the target as the campaign sees it, in the rig's units, for the lab's records
    let outs = labels(&loaded.channels.outputs);
    write_history(&dir.target_rsp(), FileFormat::Rpc3, loaded.setup.dt, outs, &loaded.setup.target.values)?;
    let setup = &loaded.setup;
    let mut state = State {
        scenario: setup.spec.name.clone(),
        format,
        stage: Stage::Identify,
        identification: Vec::new(),
        pending: None,
        checkpoint: None,
        taken: Vec::new(),
        rig_time_s: 0.0,
        last_report: None,
    };
    let mut report = serde_json::json!({
        "step": "start",
        "dir": dir.path().display().to_string(),
        "scenario": state.scenario,
    });
    if let Some(d) = &from.from {
        report["from"] = serde_json::json!({
            "dir": d.display().to_string(), "frf": begin.frf.is_some(), "drive": begin.drive.is_some(),
        });
    }
    if begin.frf.is_some() {
        // identified before: straight to the first drive cycle
        let campaign = Campaign::starting_from(setup, planner(setup), begin).map_err(CliError::input)?;
        advance(&dir, &mut state, campaign, &loaded, None, &mut report)?;
        report["play"] = serde_json::json!([state.pending]);
        return Ok(report);
    }
    if let Some(d) = &begin.drive {
        // kept until identification is over, then played as the first cycle
        rigloop_formats::raw::write_f64_file(&start_drive_path(&dir), d).map_err(CliError::runtime)?;
    }
    let mut campaign = Campaign::new(setup, planner(setup));
    let ins = labels(&loaded.channels.inputs);
    let mut plays = Vec::new();
    campaign.visit_identification(|request, drive| -> Result<(), CliError> {
        let name = format!("ident-{:02}.{}", request.cycle + 1, format.extension());
        plays.push(write_play(&dir, &name, format, setup, &ins, request, drive)?);
        Ok(())
    })?;
    if plays.is_empty() {
        return Err(CliError::input("identification: the plan has no plays"));
    }
    state.identification = plays;
    write_play_md(&dir, &state, &loaded.channels)?;
    report["play"] = serde_json::to_value(&state.identification).unwrap_or_default();
    report["next"] = serde_json::json!(format!(
        "rigloop offline identify {} {}",
        dir.path().display(),
        state.identification.iter().map(|p| format!("RESPONSE-{}", p.cycle + 1)).collect::<Vec<_>>().join(" ")
    ));
    state.last_report = Some(report.clone());
    write_state(&dir, &state)?;
    Ok(report)
}

fn start_drive_path(dir: &RunDir) -> PathBuf {
    dir.path().join(OFFLINE_DIR).join("start_drive.f64")
}

fn planner(setup: &CampaignSetup) -> LawPlanner {
    LawPlanner::from_spec(&setup.spec.iteration)
}

fn labels(v: &[rigloop_rundir::ChannelLabel]) -> Vec<ChannelInfo> {
    v.iter().map(|c| ChannelInfo::new(&c.name, &c.unit)).collect()
}

fn write_history(
    path: &Path,
    format: FileFormat,
    dt: f64,
    ch: Vec<ChannelInfo>,
    values: &[f64],
) -> Result<(), CliError> {
    let tt = if ch.first().is_some_and(|c| c.unit == "N") { TimeType::Drive } else { TimeType::Response };
    let th = TimeHistory::from_interleaved(dt, ch, values, tt);
    match format {
        FileFormat::Rpc3 => {
            let opts = Rpc3WriteOptions { data_type: DataType::FloatingPoint, ..Rpc3WriteOptions::default() };
            write_rpc3(path, &th, &opts).map_err(CliError::runtime)
        }
        FileFormat::Csv => write_csv(path, &th).map_err(CliError::runtime),
    }
}

/// Writes play `request` of `drive` (one cycle) as file `name`: the cycle repeated for the
/// lead-in and the measured repetitions, so the controller plays the file once, from rest.
fn write_play(
    dir: &RunDir,
    name: &str,
    format: FileFormat,
    setup: &CampaignSetup,
    inputs: &[ChannelInfo],
    request: &PlayRequest,
    drive: &[f64],
) -> Result<PlayFile, CliError> {
    let reps = request.repetitions() as usize;
    let mut all = Vec::with_capacity(drive.len() * reps);
    for _ in 0..reps {
        all.extend_from_slice(drive);
    }
    let th = TimeHistory::from_interleaved(setup.dt, inputs.to_vec(), &all, TimeType::Drive);
    let path = dir.path().join(name);
    match format {
        FileFormat::Rpc3 => {
            let opts = Rpc3WriteOptions { data_type: DataType::FloatingPoint, ..Rpc3WriteOptions::default() };
            write_rpc3(&path, &th, &opts).map_err(|e| CliError::input(format!("{}: {e}", path.display())))?;
        }
        FileFormat::Csv => write_csv(&path, &th).map_err(|e| CliError::input(format!("{}: {e}", path.display())))?,
    }
    let samples = drive.len() / inputs.len().max(1) * reps;
    Ok(PlayFile {
        file: name.to_string(),
        phase: match request.phase {
            Phase::Identification => "identification",
            Phase::Iteration => "iteration",
            Phase::Target => "target",
        }
        .to_string(),
        cycle: request.cycle,
        lead_in: request.lead_in,
        measured: request.measured,
        samples,
        seconds: samples as f64 * setup.dt,
        digest: drive_digest(drive),
    })
}

/// A recorded response's measured repetitions in the rig's output order, checked against the
/// play it answers: its sample interval, its channels (by name, or by order when unnamed),
/// their units, its length (the whole play, or only its measured repetitions) and finite samples.
fn read_response(
    path: &Path,
    play: &PlayFile,
    setup: &CampaignSetup,
    channels: &Channels,
) -> Result<Vec<f64>, CliError> {
    let shown = path.display().to_string();
    let th = read_time_history(path, Some(setup.dt)).map_err(CliError::input)?;
    if (th.dt - setup.dt).abs() > 1e-6 * setup.dt {
        return Err(CliError::input(format!(
            "{shown}: recorded every {} s, but {} is played every {} s",
            th.dt, play.file, setup.dt
        )));
    }
    let outputs: Vec<&str> = channels.outputs.iter().map(|c| c.name.as_str()).collect();
    let columns: Vec<&str> = th.channels.iter().map(|c| c.name.as_str()).collect();
    let (order, _) = crate::channels::map_channels(&outputs, &columns, &shown).map_err(CliError::input)?;
    for (o, &c) in order.iter().enumerate() {
        let out = &channels.outputs[o];
        crate::channels::check_unit(&shown, &th.channels[c], &out.name, &out.unit).map_err(CliError::input)?;
    }
    // an identification play is one identification period long, a drive cycle the cycle
    let n = if play.phase == "identification" { setup.id_n } else { setup.n };
    let measured = play.measured as usize * n;
    let skip = match th.samples() {
        s if s == play.samples => play.samples - measured,
        s if s == measured => 0,
        s => {
            return Err(CliError::input(format!(
                "{shown}: holds {s} samples per channel; the response to {} must hold {} (the whole play) or {measured} (its measured repetitions)",
                play.file, play.samples
            )))
        }
    };
    let out = crate::channels::interleave(&th, &order, skip..skip + measured, &shown).map_err(CliError::input)?;
    Ok(out)
}

fn sha256_of(path: &Path) -> Result<String, CliError> {
    let bytes = std::fs::read(path).map_err(|e| CliError::input(format!("{}: cannot read: {e}", path.display())))?;
    Ok(Sha256::digest(&bytes).iter().map(|b| format!("{b:02x}")).collect())
}

fn taken_of(step: &str, files: &[PathBuf]) -> Result<Taken, CliError> {
    let mut t = Taken { step: step.to_string(), files: Vec::new(), sha256: Vec::new() };
    for f in files {
        t.files.push(std::path::absolute(f).unwrap_or_else(|_| f.clone()).display().to_string());
        t.sha256.push(sha256_of(f)?);
    }
    Ok(t)
}

/// When the step was taken already with these very files: its report again.
fn repeated(state: &State, taken: &Taken) -> Option<serde_json::Value> {
    let last = state.taken.last()?;
    (last.step == taken.step && last.sha256 == taken.sha256).then(|| state.last_report.clone()).flatten()
}

fn identify(dir: &Path, responses: &[PathBuf]) -> Result<serde_json::Value, CliError> {
    let (run, mut state) = read_state(dir)?;
    let taken = taken_of("identify", responses)?;
    if state.stage != Stage::Identify {
        if let Some(report) = repeated(&state, &taken) {
            return Ok(report);
        }
        return Err(CliError::input(format!(
            "{}: identification is done already; {}",
            dir.display(),
            what_next(&run, &state)
        )));
    }
    if responses.len() != state.identification.len() {
        return Err(CliError::input(format!(
            "{} identification responses given, but {} drives were written ({}): one response per drive, in their order",
            responses.len(),
            state.identification.len(),
            state.identification.iter().map(|p| p.file.as_str()).collect::<Vec<_>>().join(", ")
        )));
    }
    let loaded = load_campaign(&run)?;
    let setup = &loaded.setup;
    let begin = match std::fs::read(start_drive_path(&run)) {
        Ok(_) => {
            let path = start_drive_path(&run);
            let d = rigloop_formats::raw::read_f64_file(&path)
                .map_err(|e| CliError::input(format!("{}: {e}", path.display())))?;
            rigloop_estimator::Start { frf: None, drive: Some(d) }
        }
        Err(_) => rigloop_estimator::Start::default(),
    };
    let mut campaign = Campaign::starting_from(setup, planner(setup), begin).map_err(CliError::input)?;
    for (file, expected) in responses.iter().zip(&state.identification) {
        take_play(&mut campaign, setup, file, expected, dir, &loaded.channels)?;
    }
    let frf = campaign.frf().ok_or_else(|| CliError::runtime("identification did not end"))?;
    // the FRF and its coherence, for the lab's records
    let (outs, ins) = (loaded.channels.output_names(), loaded.channels.input_names());
    let view = record::identified_frf(frf, &outs, &ins);
    run.write_frf_bin(&view).map_err(CliError::runtime)?;
    run.write_frf(&rigloop_rundir::frf_bin::decimated_table(&view)).map_err(CliError::runtime)?;
    let active: Vec<usize> = (0..frf.active.len()).filter(|&k| frf.active[k]).collect();
    let coherence: Vec<f64> = active.iter().flat_map(|&k| frf.coherence_at(k).iter().copied()).collect();
    let coherence_min = coherence.iter().copied().fold(f64::INFINITY, f64::min);
    let coherence_mean = coherence.iter().sum::<f64>() / coherence.len().max(1) as f64;
    let identified = serde_json::json!({
        "lines": active.len(),
        "band_hz": [active.first().map(|&k| frf.frequency(k)),
                    active.last().map(|&k| frf.frequency(k))],
        "coherence_min": finite_or_null(coherence_min),
        "coherence_mean": finite_or_null(coherence_mean),
    });
    let mut report = serde_json::json!({
        "step": "identify",
        "dir": run.path().display().to_string(),
        "frf": identified,
    });
    advance(&run, &mut state, campaign, &loaded, Some(taken), &mut report)?;
    Ok(report)
}

/// Gives the campaign the recording `file` of the play `expected` names: the recording checked,
/// the campaign's own next drive checked to be the file's (by digest), then the play completed.
fn take_play(
    campaign: &mut Campaign<'_>,
    setup: &CampaignSetup,
    file: &Path,
    expected: &PlayFile,
    dir: &Path,
    channels: &Channels,
) -> Result<Option<Event>, CliError> {
    let measured = read_response(file, expected, setup, channels)?;
    let play = campaign.next_play().ok_or_else(|| CliError::runtime("the campaign has no drive to play"))?;
    if drive_digest(play.drive) != expected.digest {
        return Err(CliError::input(format!(
            "{}: {} is not the drive this campaign computes (was the directory's checkpoint or scenario changed?)",
            dir.display(),
            expected.file
        )));
    }
    play.response.copy_from_slice(&measured);
    campaign.complete(Ok(())).map_err(CliError::runtime)
}

fn finite_or_null(x: f64) -> serde_json::Value {
    if x.is_finite() {
        serde_json::json!(x)
    } else {
        serde_json::Value::Null
    }
}

fn next(dir: &Path, response: &Path) -> Result<(serde_json::Value, u8), CliError> {
    let (run, mut state) = read_state(dir)?;
    let taken = taken_of("next", &[response.to_path_buf()])?;
    let code_of = |r: &serde_json::Value| match r.get("status").and_then(|s| s.as_str()) {
        None | Some("converged") => 0,
        Some(_) => 1,
    };
    if state.stage != Stage::Iterate {
        if let Some(report) = repeated(&state, &taken) {
            let code = code_of(&report);
            return Ok((report, code));
        }
        return Err(CliError::input(format!("{}: {}", dir.display(), what_next(&run, &state))));
    }
    let pending = state.pending.clone().ok_or_else(|| CliError::input("offline/state.json: no drive is pending"))?;
    if let Some(report) = repeated(&state, &taken) {
        // the response of the drive before, given again: the step was taken already
        let code = code_of(&report);
        return Ok((report, code));
    }
    let loaded = load_campaign(&run)?;
    let setup = &loaded.setup;
    let ckpt_name = state.checkpoint.clone().ok_or_else(|| CliError::input("offline/state.json: no checkpoint"))?;
    let ckpt = run.path().join(OFFLINE_DIR).join(&ckpt_name);
    let bytes = std::fs::read(&ckpt).map_err(|e| CliError::input(format!("{}: cannot read: {e}", ckpt.display())))?;
    let mut campaign = Campaign::resume(setup, planner(setup), &bytes)
        .map_err(|e| CliError::input(format!("{}: {e}", ckpt.display())))?;
    let record = match take_play(&mut campaign, setup, response, &pending, dir, &loaded.channels)? {
        Some(Event::Iteration(r)) => r,
        _ => return Err(CliError::runtime("the response did not complete a drive cycle")),
    };
    let names = loaded.channels.output_names();
    let mut report = serde_json::json!({
        "step": "next",
        "dir": run.path().display().to_string(),
        "cycle": record.iteration,
        "error_pct": names.iter().zip(&record.error_pct)
            .map(|(n, e)| serde_json::json!({"channel": n, "error_pct": finite_or_null(*e)})).collect::<Vec<_>>(),
        "united_error_pct": finite_or_null(record.united_error_pct),
        "acceptance_pass": record.acceptance.as_ref().map(|a| a.pass),
    });
    advance(&run, &mut state, campaign, &loaded, Some(taken), &mut report)?;
    let code = code_of(&report);
    Ok((report, code))
}

/// After a response was taken: either the campaign goes on (checkpoint, next drive, PLAY.md) or
/// it has ended (results and summary into the directory); then the state is committed.
fn advance<'s>(
    run: &RunDir,
    state: &mut State,
    mut campaign: Campaign<'s>,
    loaded: &'s Loaded,
    taken: Option<Taken>,
    report: &mut serde_json::Value,
) -> Result<(), CliError> {
    let t0 = Instant::now();
    let setup = &loaded.setup;
    let old_ckpt = state.checkpoint.clone();
    state.taken.extend(taken);
    state.rig_time_s = campaign.rig_time().total_s();
    if campaign.status().is_none() {
        let k = campaign.history().len();
        let name = format!("cycle-{k:03}.ckpt");
        let path = run.path().join(OFFLINE_DIR).join(&name);
        rigloop_rundir::write_atomic_with(&path, |w| campaign.write_checkpoint(w).map(|_| ()))
            .map_err(CliError::runtime)?;
        state.checkpoint = Some(name);
    }
    match campaign.next_play() {
        Some(play) => {
            let file = format!("drive-{:03}.{}", play.request.cycle, state.format.extension());
            let ins = labels(&loaded.channels.inputs);
            let (request, drive) = (play.request, play.drive.to_vec());
            let pf = write_play(run, &file, state.format, setup, &ins, &request, &drive)?;
            let peaks: Vec<serde_json::Value> = loaded
                .channels
                .inputs
                .iter()
                .enumerate()
                .map(|(c, ch)| {
                    let (peak, sq) = drive.iter().skip(c).step_by(setup.n_in).fold((0.0_f64, 0.0), |(p, s), x| {
                        (p.max(x.abs()), s + x * x)
                    });
                    serde_json::json!({"channel": ch.name, "unit": ch.unit, "peak": peak, "rms": (sq / setup.n as f64).sqrt()})
                })
                .collect();
            report["drive"] =
                serde_json::json!({"file": pf.file, "samples": pf.samples, "seconds": pf.seconds, "channels": peaks});
            report["status"] = serde_json::Value::Null;
            report["next"] = serde_json::json!(format!("rigloop offline next {} RESPONSE", run.path().display()));
            state.stage = Stage::Iterate;
            state.pending = Some(pf);
            write_play_md(run, state, &loaded.channels)?;
        }
        None => {
            let mut result = campaign.finish();
            result.judge(setup, &loaded.truths);
            let results = record::results(&loaded.scenario, setup, &result, &loaded.channels, &loaded.truths);
            run.write_results(&results, &loaded.channels, Convergence::Write).map_err(CliError::runtime)?;
            let shown = run.path().display().to_string();
            let summary: Summary =
                record::summary(setup, &result, &loaded.channels, t0.elapsed().as_secs_f64(), 1, &shown);
            run.write_summary(&summary).map_err(CliError::runtime)?;
            crate::report::render_or_warn(run.path());
            report["status"] = serde_json::json!(summary.status);
            report["drive"] = serde_json::json!({"file": "drive.drv", "digest": summary.drive_digest});
            report["summary"] = serde_json::to_value(&summary).unwrap_or_default();
            state.stage = Stage::Done;
            state.pending = None;
            write_play_md(run, state, &loaded.channels)?;
        }
    }
    report["rig_time_s"] = serde_json::json!(state.rig_time_s);
    state.last_report = Some(report.clone());
    write_state(run, state)?;
    // committed: the checkpoint before is no longer needed
    if let Some(old) = old_ckpt.filter(|o| Some(o) != state.checkpoint.as_ref()) {
        let _ = std::fs::remove_file(run.path().join(OFFLINE_DIR).join(old));
    }
    Ok(())
}

fn what_next(run: &RunDir, state: &State) -> String {
    let d = run.path().display();
    match state.stage {
        Stage::Identify => format!(
            "play {} and run `rigloop offline identify {d} RESPONSE...` with their responses",
            state.identification.iter().map(|p| p.file.as_str()).collect::<Vec<_>>().join(", ")
        ),
        Stage::Iterate => format!(
            "play {} and run `rigloop offline next {d} RESPONSE` with its response",
            state.pending.as_ref().map(|p| p.file.as_str()).unwrap_or("the pending drive")
        ),
        Stage::Done => "the campaign has ended; its final drive is drive.drv and summary.json says how it ended".into(),
    }
}

fn status(dir: &Path) -> Result<serde_json::Value, CliError> {
    let (run, state) = read_state(dir)?;
    let stage = match state.stage {
        Stage::Identify => "identify",
        Stage::Iterate => "iterate",
        Stage::Done => "done",
    };
    let play: Vec<&PlayFile> = match state.stage {
        Stage::Identify => state.identification.iter().collect(),
        Stage::Iterate => state.pending.iter().collect(),
        Stage::Done => Vec::new(),
    };
    Ok(serde_json::json!({
        "step": "status",
        "dir": run.path().display().to_string(),
        "scenario": state.scenario,
        "stage": stage,
        "play": play,
        "responses_taken": state.taken.iter().map(|t| t.files.len()).sum::<usize>(),
        "rig_time_s": state.rig_time_s,
        "next": what_next(&run, &state),
    }))
}
