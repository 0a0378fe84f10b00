//! `rigloop assess TARGET RESPONSE`: judges a replicated response against its target as a
//! durability lab does (`docs/durability.md`): per channel the rms error, rainflow damage ratios
//! for several Basquin slopes, the worst PSD error, peaks, crest factors and correlation, held to
//! acceptance criteria. Exit 0 when every channel passes, 1 when some fail, 2 on bad input.
//!
//! Channels are matched as `--target` matches a file to the model's outputs (`src/channels.rs`):
//! by name when the response names every target channel (case-insensitive, blanks ignored), by
//! order only when it names none of them and the counts agree; anything else is bad input naming
//! both files' channels.

use crate::error::CliError;
use rigloop_durability::{
    channel_figures, default_segment, evaluate, AcceptanceCriteria, ChannelFigures, ChannelVerdict, DurabilityError,
    FigureSettings,
};
use rigloop_formats::convert::read_time_history;
use rigloop_formats::TimeHistory;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// `rigloop assess` options.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct AssessArgs {
    /// The target (reference) time history: RPC-III (.rsp, .drv, .tim) or CSV (.csv).
    pub target: PathBuf,
    /// The response to judge, same format rules.
    pub response: PathBuf,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
    /// Welch segment length of the PSDs, samples (default 1024, or the largest power of two
    /// that fits a shorter signal).
    #[arg(long, value_name = "N")]
    pub segment: Option<usize>,
    /// Basquin slopes of the damage ratios, comma-separated.
    #[arg(long, value_name = "M,M,..", default_value = "3,5,8")]
    pub slopes: String,
    /// Damage ratio band every slope must lie in.
    #[arg(long, value_name = "LO,HI", default_value = "0.8,1.25")]
    pub damage_band: String,
    /// Also require an rms error of at most PCT %.
    #[arg(long, value_name = "PCT")]
    pub max_rms_error: Option<f64>,
    /// Also require a worst line-by-line |PSD error| of at most DB dB over --psd-range.
    #[arg(long, value_name = "DB")]
    pub max_psd_error_db: Option<f64>,
    /// Frequency range of the PSD error, Hz (default: the target's band, the lines within 30 dB
    /// of its PSD's peak).
    #[arg(long, value_name = "F0,F1")]
    pub psd_range: Option<String>,
    /// Also require the peak ratio (max |response| / max |target|) within LO,HI.
    #[arg(long, value_name = "LO,HI")]
    pub peak_band: Option<String>,
    /// Sample interval, s, for CSV files without a time column.
    #[arg(long, value_name = "SECONDS")]
    pub dt: Option<f64>,
}

/// One matched channel pair's figures and verdict.
#[derive(Debug, Clone, Serialize)]
pub struct ChannelAssessment {
    /// The target channel's name.
    pub name: String,
    /// The response channel it was matched to.
    pub response_name: String,
    /// The target channel's unit (may be empty).
    pub unit: String,
    /// Every durability figure.
    pub figures: ChannelFigures,
    /// The figures held to the criteria.
    pub verdict: ChannelVerdict,
}

/// A whole assessment: what `--json` prints.
#[derive(Debug, Clone, Serialize)]
pub struct Assessment {
    /// The target file.
    pub target: String,
    /// The response file.
    pub response: String,
    /// Sample interval, s.
    pub dt: f64,
    /// Samples per channel.
    pub samples: usize,
    /// How channels were matched: "name" or "order".
    pub mapped_by: String,
    /// The criteria applied.
    pub criteria: AcceptanceCriteria,
    /// The figure settings used (slopes, Welch segment, PSD range).
    pub settings: FigureSettings,
    /// One entry per target channel.
    pub channels: Vec<ChannelAssessment>,
    /// Every channel passed.
    pub pass: bool,
}

fn parse_list(what: &str, text: &str) -> Result<Vec<f64>, CliError> {
    text.split(',')
        .map(|s| {
            let v: f64 = s.trim().parse().map_err(|_| {
                CliError::input(format!("{what}: '{}' is not a number (expected a comma-separated list)", s.trim()))
            })?;
            if v.is_finite() {
                Ok(v)
            } else {
                Err(CliError::input(format!("{what}: '{}' is not a finite number", s.trim())))
            }
        })
        .collect()
}

fn parse_pair(what: &str, text: &str) -> Result<[f64; 2], CliError> {
    match parse_list(what, text)?.as_slice() {
        [lo, hi] if lo <= hi => Ok([*lo, *hi]),
        [lo, hi] => Err(CliError::input(format!("{what}: {lo},{hi} is not LO,HI with LO <= HI"))),
        v => Err(CliError::input(format!("{what}: expected two numbers LO,HI, got {}", v.len()))),
    }
}

/// The acceptance criteria, the Basquin slopes and the PSD range of the options.
pub type Criteria = (AcceptanceCriteria, Vec<f64>, Option<[f64; 2]>);

/// The criteria and the figure settings (minus `dt` and the segment, set per file) of `args`.
pub fn criteria_of(args: &AssessArgs) -> Result<Criteria, CliError> {
    let slopes = parse_list("--slopes", &args.slopes)?;
    if slopes.is_empty() || slopes.iter().any(|&m| m <= 0.0) {
        return Err(CliError::input(format!("--slopes: '{}' must list slopes > 0", args.slopes)));
    }
    let criteria = AcceptanceCriteria {
        damage_ratio: Some(parse_pair("--damage-band", &args.damage_band)?),
        slope_bands: Vec::new(),
        max_rms_error_percent: args.max_rms_error,
        max_psd_error_db: args.max_psd_error_db,
        peak_ratio: args.peak_band.as_deref().map(|b| parse_pair("--peak-band", b)).transpose()?,
    };
    criteria.check().map_err(|e| CliError::input(format!("the acceptance criteria: {e}")))?;
    let psd_range = args.psd_range.as_deref().map(|r| parse_pair("--psd-range", r)).transpose()?;
    Ok((criteria, slopes, psd_range))
}

fn quoted(th: &TimeHistory) -> String {
    th.channels.iter().map(|c| format!("'{}'", c.name.trim())).collect::<Vec<_>>().join(", ")
}

/// For each target channel, the response channel it is judged against, and "name" or "order".
pub fn match_pairs(
    target: &TimeHistory,
    tfile: &str,
    response: &TimeHistory,
    rfile: &str,
) -> Result<(Vec<usize>, &'static str), CliError> {
    let same = |a: &str, b: &str| a.trim().eq_ignore_ascii_case(b.trim());
    let both = || format!("{tfile} has {}; {rfile} has {}", quoted(target), quoted(response));
    let mut by_name = Vec::new();
    let mut unnamed = Vec::new();
    for t in &target.channels {
        let hits: Vec<usize> =
            (0..response.channels.len()).filter(|&c| same(&response.channels[c].name, &t.name)).collect();
        match hits.as_slice() {
            [] => unnamed.push(t.name.trim().to_string()),
            [c] => by_name.push(*c),
            _ => {
                return Err(CliError::input(format!(
                    "{rfile}: {} channels are named '{}', so the response of target channel '{}' is ambiguous ({})",
                    hits.len(),
                    t.name.trim(),
                    t.name.trim(),
                    both()
                )))
            }
        }
    }
    if unnamed.is_empty() {
        return Ok((by_name, "name"));
    }
    if unnamed.len() == target.channels.len() {
        if response.channels.len() == target.channels.len() {
            return Ok(((0..target.channels.len()).collect(), "order"));
        }
        return Err(CliError::input(format!(
            "{rfile}: holds {} channels for the {} of {tfile} and names none of them (target channel '{}'), so they cannot be matched by order ({})",
            response.channels.len(),
            target.channels.len(),
            unnamed[0],
            both()
        )));
    }
    let names: Vec<String> = unnamed.iter().map(|n| format!("'{n}'")).collect();
    Err(CliError::input(format!(
        "{rfile}: no channel is named {} while others match target channels of {tfile} by name; name every target channel, or none ({})",
        names.join(", "),
        both()
    )))
}

fn check_finite(th: &TimeHistory, c: usize, file: &str) -> Result<(), CliError> {
    if let Some(i) = th.data[c].iter().position(|v| !v.is_finite()) {
        return Err(CliError::input(format!(
            "{file}: channel '{}' sample {i} is not finite ({})",
            th.channels[c].name.trim(),
            th.data[c][i]
        )));
    }
    Ok(())
}

/// Assesses `response` against `target` (already read); the file names appear in errors.
#[allow(clippy::too_many_arguments)]
pub fn assess_histories(
    target: &TimeHistory,
    tfile: &str,
    response: &TimeHistory,
    rfile: &str,
    criteria: &AcceptanceCriteria,
    slopes: &[f64],
    segment: Option<usize>,
    psd_range: Option<[f64; 2]>,
) -> Result<Assessment, CliError> {
    if target.channels.is_empty() {
        return Err(CliError::input(format!("{tfile}: the file has no channels")));
    }
    let (pairs, mapped_by) = match_pairs(target, tfile, response, rfile)?;
    let first = (target.channels[0].name.trim(), response.channels[pairs[0]].name.trim());
    let rel = (target.dt - response.dt).abs() / target.dt.abs().max(response.dt.abs());
    if rel.is_nan() || rel > 1e-9 {
        return Err(CliError::input(format!(
            "{rfile}: channel '{}' is sampled every {} s but target channel '{}' of {tfile} every {} s; resample one of them",
            first.1, response.dt, first.0, target.dt
        )));
    }
    let n = target.samples();
    if response.samples() != n {
        return Err(CliError::input(format!(
            "{rfile}: channel '{}' has {} samples but target channel '{}' of {tfile} has {n}; cut both to the same length",
            first.1,
            response.samples(),
            first.0
        )));
    }
    let mut settings = FigureSettings::new(target.dt);
    settings.slopes = slopes.to_vec();
    settings.segment_len = segment.unwrap_or_else(|| default_segment(n));
    settings.psd_range = psd_range;
    let mut channels = Vec::new();
    for (tc, &rc) in pairs.iter().enumerate() {
        let tname = target.channels[tc].name.trim().to_string();
        let rname = response.channels[rc].name.trim().to_string();
        if n == 0 {
            return Err(CliError::input(format!("{tfile}: target channel '{tname}' has no samples")));
        }
        check_finite(target, tc, tfile)?;
        check_finite(response, rc, rfile)?;
        let t = &target.data[tc];
        if t.iter().all(|&v| v == t[0]) {
            return Err(CliError::input(format!(
                "{tfile}: target channel '{tname}' is constant (every sample is {}), so its damage, rms and PSD errors are undefined",
                t[0]
            )));
        }
        let figures = channel_figures(t, &response.data[rc], &settings).map_err(|e| match e {
            DurabilityError::SegmentTooLong { segment, len } => CliError::input(format!(
                "{tfile}: target channel '{tname}' has {len} samples, fewer than the Welch segment of {segment} (--segment)"
            )),
            e => CliError::input(format!("{tfile}: target channel '{tname}' against '{rname}' of {rfile}: {e}")),
        })?;
        let verdict = evaluate(criteria, &figures);
        channels.push(ChannelAssessment {
            name: tname,
            response_name: rname,
            unit: target.channels[tc].unit.clone(),
            figures,
            verdict,
        });
    }
    Ok(Assessment {
        target: tfile.to_string(),
        response: rfile.to_string(),
        dt: target.dt,
        samples: n,
        mapped_by: mapped_by.to_string(),
        criteria: criteria.clone(),
        pass: channels.iter().all(|c| c.verdict.pass),
        settings,
        channels,
    })
}

/// A CSV cell error (`file: line L, column C: "nan" is not a finite number`) with the channel
/// of column C named from the header row.
fn name_csv_column(path: &Path, e: rigloop_formats::FormatError) -> String {
    let text = e.to_string();
    if let rigloop_formats::FormatError::Line { column: Some(c), .. } = &e {
        let header = std::fs::read_to_string(path).ok().and_then(|t| t.lines().next().map(str::to_string));
        if let Some(name) =
            header.and_then(|h| h.split(',').nth(c.checked_sub(1)?).map(|n| n.trim().trim_matches('"').to_string()))
        {
            return format!("{text} (channel '{name}')");
        }
    }
    text
}

/// Reads both files and assesses them.
pub fn assess_files(args: &AssessArgs) -> Result<Assessment, CliError> {
    let (criteria, slopes, psd_range) = criteria_of(args)?;
    if args.segment.is_some_and(|s| s < 2) {
        return Err(CliError::input("--segment: a Welch segment needs at least 2 samples"));
    }
    let read = |p: &Path| read_time_history(p, args.dt).map_err(|e| CliError::input(name_csv_column(p, e)));
    let target = read(&args.target)?;
    let response = read(&args.response)?;
    let (tfile, rfile) = (args.target.display().to_string(), args.response.display().to_string());
    assess_histories(&target, &tfile, &response, &rfile, &criteria, &slopes, args.segment, psd_range)
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map(|v| format!("{v:.digits$}")).unwrap_or_else(|| "-".into())
}

/// Short text of a failed criterion, e.g. `damage m=8 2.144 outside [0.8, 1.25]`.
pub fn failure_text(c: &rigloop_durability::CriterionResult) -> String {
    use rigloop_durability::{Criterion, Limit};
    let what = match c.criterion {
        Criterion::DamageRatio { slope } => format!("damage ratio m={slope}"),
        Criterion::RmsErrorPercent => "rms error %".to_string(),
        Criterion::PsdErrorDb { lo, hi } => format!("|PSD error| dB over {lo:.3}-{hi:.3} Hz"),
        Criterion::PeakRatio => "peak ratio".to_string(),
    };
    let limit = match c.limit {
        Limit::Within { lo, hi } => format!("outside [{lo}, {hi}]"),
        Limit::AtMost { max } => format!("over {max}"),
    };
    format!("{what} {:.4} {limit}", c.value)
}

/// The text table: a row per channel, then the overall verdict.
pub fn table(a: &Assessment) -> String {
    let slopes = &a.settings.slopes;
    let mut head: Vec<String> = vec!["channel".into(), "rms err %".into()];
    head.extend(slopes.iter().map(|m| format!("D m={m}")));
    head.extend(["|PSD| dB", "peak", "crest t/r", "corr", "verdict"].map(String::from));
    let mut rows = vec![head];
    for c in &a.channels {
        let f = &c.figures;
        let mut row = vec![c.name.clone(), format!("{:.3}", f.rms_error_percent)];
        row.extend(f.damage.iter().map(|d| format!("{:.4}", d.ratio)));
        row.push(format!("{:.2}", f.psd_max_abs_error_db));
        row.push(format!("{:.4}", f.peak_ratio));
        row.push(format!("{}/{}", opt(f.target.crest_factor, 2), opt(f.response.crest_factor, 2)));
        row.push(opt(f.correlation, 4));
        row.push(if c.verdict.pass { "PASS".into() } else { "FAIL".into() });
        rows.push(row);
    }
    let widths: Vec<usize> =
        (0..rows[0].len()).map(|i| rows.iter().map(|r| r.get(i).map_or(0, |s| s.len())).max().unwrap_or(0)).collect();
    let mut out = String::new();
    for r in &rows {
        let cells: Vec<String> = r
            .iter()
            .enumerate()
            .map(|(i, s)| if i == 0 { format!("{s:<w$}", w = widths[i]) } else { format!("{s:>w$}", w = widths[i]) })
            .collect();
        out += cells.join("  ").trim_end();
        out.push('\n');
    }
    let failed: Vec<&ChannelAssessment> = a.channels.iter().filter(|c| !c.verdict.pass).collect();
    if failed.is_empty() {
        out += &format!(
            "PASS: all {} channel(s) of {} meet the criteria against {}\n",
            a.channels.len(),
            a.response,
            a.target
        );
    } else {
        let why: Vec<String> = failed
            .iter()
            .map(|c| {
                let f: Vec<String> = c.verdict.failures().map(failure_text).collect();
                format!("'{}' ({})", c.name, f.join("; "))
            })
            .collect();
        out += &format!("FAIL: {} of {} channel(s) fail: {}\n", failed.len(), a.channels.len(), why.join(", "));
    }
    out
}

/// `rigloop assess`: prints the table (or the JSON object); exit 0 all pass, 1 some fail.
pub fn assess(args: &AssessArgs) -> Result<u8, CliError> {
    let a = assess_files(args)?;
    if args.json {
        println!("{}", serde_json::to_string(&a).map_err(CliError::runtime)?);
    } else {
        print!("{}", table(&a));
    }
    Ok(if a.pass { 0 } else { 1 })
}
