//! What an offline campaign says to the people at the rig: `PLAY.md` (what to play now and how
//! to record it) and the text form of each step's report.

use super::{PlayFile, Stage, State};
use crate::error::CliError;
use rigloop_rundir::{Channels, RunDir, Summary};

/// A duration as a lab reads it: seconds, or minutes and seconds past a minute.
pub(super) fn seconds(s: f64) -> String {
    if s >= 60.0 {
        format!("{:.0} min {:.1} s", (s / 60.0).floor(), s % 60.0)
    } else {
        format!("{s:.1} s")
    }
}

/// PLAY.md: what to play now and how to record it, in a lab's words.
pub(super) fn write_play_md(run: &RunDir, state: &State, channels: &Channels) -> Result<(), CliError> {
    let d = run.path().display();
    let list = |v: &[rigloop_rundir::ChannelLabel]| {
        v.iter().map(|c| format!("`{}` [{}]", c.name, c.unit)).collect::<Vec<_>>().join(", ")
    };
    let mut s = format!("# Offline campaign `{}`\n\n", state.scenario);
    let files: Vec<&PlayFile> = match state.stage {
        Stage::Identify => state.identification.iter().collect(),
        Stage::Iterate => state.pending.iter().collect(),
        Stage::Done => Vec::new(),
    };
    if files.is_empty() {
        s.push_str("The campaign has ended: `summary.json` says how, `drive.drv` is its final drive and\n");
        s.push_str("`report.html` shows it. Check the drive (its status, peaks and RMS) before you play it.\n");
    } else {
        s.push_str("Play each file below once, from rest, and record the whole play: every response channel\n");
        s.push_str(&format!(
            "at the file's sample interval, in the units listed.\n\n- Drive channels: {}\n",
            list(&channels.inputs)
        ));
        s.push_str(&format!("- Response channels: {}\n\n", list(&channels.outputs)));
        s.push_str("| file | samples | time, s | cycle repeated | evaluated |\n| --- | ---: | ---: | ---: | ---: |\n");
        for p in &files {
            s.push_str(&format!(
                "| {} | {} | {:.2} | {} | last {} |\n",
                p.file,
                p.samples,
                p.seconds,
                p.lead_in + p.measured,
                p.measured
            ));
        }
        s.push_str("\nThe responses may hold the whole play or only its evaluated repetitions. Then run\n\n```\n");
        match state.stage {
            Stage::Identify => s.push_str(&format!(
                "rigloop offline identify {d} {}\n",
                files.iter().map(|p| format!("RESPONSE-{}", p.cycle + 1)).collect::<Vec<_>>().join(" ")
            )),
            _ => s.push_str(&format!("rigloop offline next {d} RESPONSE\n")),
        }
        s.push_str("```\n\nwith the recorded files (RPC-III or CSV), one per drive, in the order above.\n");
    }
    s.push_str(&format!("\nRig time played so far: {}.\n", seconds(state.rig_time_s)));
    rigloop_rundir::write_atomic(&run.path().join("PLAY.md"), s.as_bytes()).map_err(CliError::runtime)
}

/// The text form of a step's report.
pub(super) fn text(report: &serde_json::Value) -> String {
    let mut s = String::new();
    let dir = report["dir"].as_str().unwrap_or("");
    match report["step"].as_str().unwrap_or("") {
        "start" => {
            s.push_str(&format!(
                "{}: identification drives written to {dir}:\n",
                report["scenario"].as_str().unwrap_or("")
            ));
            for p in report["play"].as_array().into_iter().flatten() {
                s.push_str(&format!(
                    "  {}  {} samples, {:.2} s\n",
                    p["file"].as_str().unwrap_or(""),
                    p["samples"],
                    p["seconds"].as_f64().unwrap_or(0.0)
                ));
            }
            s.push_str(&format!("play them (PLAY.md says how), then: {}\n", report["next"].as_str().unwrap_or("")));
        }
        "status" => {
            s.push_str(&format!(
                "{}: stage {}, {} responses taken, {:.1} s of rig time\n{}\n",
                report["scenario"].as_str().unwrap_or(""),
                report["stage"].as_str().unwrap_or(""),
                report["responses_taken"],
                report["rig_time_s"].as_f64().unwrap_or(0.0),
                report["next"].as_str().unwrap_or("")
            ));
        }
        step => {
            if step == "identify" {
                let f = &report["frf"];
                s.push_str(&format!(
                    "identified {} lines, coherence min {} mean {}\n",
                    f["lines"],
                    f["coherence_min"].as_f64().map(|x| format!("{x:.3}")).unwrap_or("-".into()),
                    f["coherence_mean"].as_f64().map(|x| format!("{x:.3}")).unwrap_or("-".into())
                ));
            } else {
                let errs: Vec<String> = report["error_pct"]
                    .as_array()
                    .into_iter()
                    .flatten()
                    .map(|e| {
                        format!(
                            "{} {}",
                            e["channel"].as_str().unwrap_or(""),
                            e["error_pct"].as_f64().map(|x| format!("{x:.2} %")).unwrap_or("-".into())
                        )
                    })
                    .collect();
                s.push_str(&format!(
                    "cycle {}: united error {} ({})\n",
                    report["cycle"],
                    report["united_error_pct"].as_f64().map(|x| format!("{x:.2} %")).unwrap_or("-".into()),
                    errs.join(", ")
                ));
            }
            match report["status"].as_str() {
                None => {
                    let d = &report["drive"];
                    let peaks: Vec<String> = d["channels"]
                        .as_array()
                        .into_iter()
                        .flatten()
                        .map(|c| {
                            format!(
                                "{} peak {:.4e} {}",
                                c["channel"].as_str().unwrap_or(""),
                                c["peak"].as_f64().unwrap_or(0.0),
                                c["unit"].as_str().unwrap_or("")
                            )
                        })
                        .collect();
                    s.push_str(&format!(
                        "next drive {} ({:.2} s; {})\nplay it, then: {}\n",
                        d["file"].as_str().unwrap_or(""),
                        d["seconds"].as_f64().unwrap_or(0.0),
                        peaks.join(", "),
                        report["next"].as_str().unwrap_or("")
                    ));
                }
                Some(st) => {
                    if let Ok(summary) = serde_json::from_value::<Summary>(report["summary"].clone()) {
                        s.push_str(&crate::summary_text(&summary));
                        s.push_str(&format!(
                            "rig time played: {}\n",
                            seconds(report["rig_time_s"].as_f64().unwrap_or(0.0))
                        ));
                    } else {
                        s.push_str(&format!("campaign ended: {st}\n"));
                    }
                }
            }
        }
    }
    s
}
