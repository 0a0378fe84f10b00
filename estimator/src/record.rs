//! The estimator's results as run-directory data (`rigloop_rundir`): the one conversion that
//! `rigloop solo` and the estimator process share. The run directory knows only plain data, so
//! the processes on the rig side link none of the estimator's numerics.

use crate::acceptance::criterion_name;
use crate::{CampaignResult, CampaignSetup, FinalAcceptance, FrfMatrix, IterationRecord, Status, Target, Truths};
use rigloop_durability::{CriterionResult, Limit};
use rigloop_rundir::acceptance::{
    AcceptanceRow, AcceptanceSummary, AcceptanceTable, ChannelAcceptanceSummary, CriterionOutcome, HeldLastSummary,
};
use rigloop_rundir::summary::{
    AbortSummary, DriveChannelSummary, ForceBandSummary, ForceBandsSummary, HistoryEntry, RigTimeSummary, Summary,
    SCHEMA, VERSION,
};
use rigloop_rundir::{drive_digest, CampaignResults, Channels, ConvergenceTable, Handover, IdentifiedFrf};
use rigloop_scenario::scenario::{LimitAction, Scenario};

/// `frf` as the run directory writes it, channels named by `outputs` and `inputs`: a view of
/// its own storage, nothing copied.
pub fn identified_frf<'a>(frf: &'a FrfMatrix, outputs: &'a [String], inputs: &'a [String]) -> IdentifiedFrf<'a> {
    IdentifiedFrf { outputs, inputs, n: frf.n, dt: frf.dt, active: &frf.active, h: &frf.h, coherence: &frf.coherence }
}

/// The convergence table of a campaign's history, one column per output.
pub fn convergence_table(outputs: &[String], records: &[IterationRecord]) -> ConvergenceTable {
    ConvergenceTable {
        channels: outputs.to_vec(),
        history: records.iter().map(|r| (r.iteration, r.error_pct.clone())).collect(),
    }
}

/// `acceptance.csv` of a campaign's history: every cycle's figures per output (cycles whose
/// figures could not be computed have no rows).
pub fn acceptance_table(outputs: &[String], slopes: &[f64], records: &[IterationRecord]) -> AcceptanceTable {
    let mut rows = Vec::new();
    for r in records {
        let Some(a) = &r.acceptance else { continue };
        for (ch, name) in a.channels.iter().zip(outputs) {
            let f = &ch.figures;
            rows.push(AcceptanceRow {
                iteration: r.iteration,
                channel: name.clone(),
                rms_error_pct: f.rms_error_percent,
                damage_ratio: f.damage.iter().map(|d| d.ratio).collect(),
                psd_max_error_db: f.psd_max_abs_error_db,
                psd_worst_hz: f.psd_worst_hz,
                peak_ratio: f.peak_ratio,
                correlation: f.correlation.unwrap_or(f64::NAN),
                pass: ch.verdict.pass,
                failed: ch.verdict.failures().map(|c| criterion_name(&c.criterion)).collect(),
            });
        }
    }
    AcceptanceTable { slopes: slopes.to_vec(), rows }
}

/// A criterion's outcome in the summary's words.
pub fn criterion_outcome(c: &CriterionResult) -> CriterionOutcome {
    let (min, max) = match c.limit {
        Limit::Within { lo, hi } => (Some(lo), hi),
        Limit::AtMost { max } => (None, max),
    };
    CriterionOutcome { criterion: criterion_name(&c.criterion), value: c.value, min, max, pass: c.pass }
}

/// The summary's `acceptance` object of a campaign's final acceptance.
pub fn acceptance_summary(setup: &CampaignSetup, result: &CampaignResult, a: &FinalAcceptance) -> AcceptanceSummary {
    let plan = &setup.acceptance;
    let channels = a
        .cycle
        .channels
        .iter()
        .enumerate()
        .zip(&setup.outputs)
        .map(|((c, ch), name)| {
            let f = &ch.figures;
            ChannelAcceptanceSummary {
                channel: name.clone(),
                pass: ch.verdict.pass,
                criteria: ch.verdict.criteria.iter().map(criterion_outcome).collect(),
                rms_error_pct: f.rms_error_percent,
                damage_ratio: f.damage.iter().map(|d| d.ratio).collect(),
                target_damage: a.target_damage.get(c).cloned().unwrap_or_default(),
                psd_max_error_db: f.psd_max_abs_error_db,
                psd_worst_hz: f.psd_worst_hz,
                peak_ratio: f.peak_ratio,
                correlation: f.correlation,
                rms: a.rms.get(c).copied().unwrap_or([f64::NAN; 2]),
                crest_factor: a.crest_factor.get(c).copied().unwrap_or([None; 2]),
            }
        })
        .collect();
    AcceptanceSummary {
        configured: plan.configured,
        stop: plan.stop,
        stopped: a.stopped,
        pass: a.pass,
        cycle: result.best_iteration,
        slopes: plan.settings.slopes.clone(),
        segment: plan.settings.segment_len,
        psd_range_hz: a.cycle.channels.first().map_or([0.0, 0.0], |c| c.figures.psd_range),
        channels,
        held_last: a.held_last.as_ref().map(|h| HeldLastSummary {
            channel: setup.outputs.get(h.channel).cloned().unwrap_or_default(),
            criterion: criterion_name(&h.criterion),
            since_cycle: h.since,
        }),
    }
}

/// Why acceptance stopped the campaign, in words (`reason` of the summary).
pub fn acceptance_reason(summary: &AcceptanceSummary) -> Option<String> {
    if !summary.stopped {
        return None;
    }
    let last = summary
        .held_last
        .as_ref()
        .map(|h| {
            format!(
                "; the last criterion to hold was {} on '{}' (from cycle {})",
                h.criterion, h.channel, h.since_cycle
            )
        })
        .unwrap_or_default();
    Some(format!("acceptance: every channel passed its [acceptance] criteria at cycle {}{last}", summary.cycle))
}

/// Everything of a finished campaign the run directory keeps but the summary, channels
/// labelled by `channels`: the whole `scenario` (model included, which the campaign never saw)
/// and a simulated target's `truths` are written beside it.
pub fn results<'a>(
    scenario: &'a Scenario,
    setup: &'a CampaignSetup,
    result: &'a CampaignResult,
    channels: &Channels,
    truths: &'a Truths,
) -> CampaignResults<'a> {
    CampaignResults {
        scenario,
        dt: setup.dt,
        // the setup's channel names are the rig's (`CampaignSetup::new` got them from `channels`)
        frf: identified_frf(&result.frf, &setup.outputs, &setup.inputs),
        convergence: convergence_table(&channels.output_names(), &result.history),
        acceptance: acceptance_table(&channels.output_names(), &setup.acceptance.settings.slopes, &result.history),
        target: &setup.target.values,
        clean_target: truths.clean.as_deref(),
        force: truths.force.as_deref(),
        final_response: &result.final_response,
        final_drive: &result.final_drive,
        unconverged_status: (result.status != Status::Converged).then(|| result.status.as_str().to_string()),
    }
}

/// The final drive per input (`drive` of the summary): name and unit from `channels`, peak
/// and RMS, and the input's drive limit when the scenario sets one.
pub fn drive_summary(setup: &CampaignSetup, result: &CampaignResult, channels: &Channels) -> Vec<DriveChannelSummary> {
    (0..setup.n_in)
        .map(|c| {
            let label = channels.inputs.get(c);
            let name = label.map_or_else(|| setup.inputs.get(c).cloned().unwrap_or_default(), |l| l.name.clone());
            let unit = label.map_or("", |l| l.unit.as_str());
            let limit = setup.drive_limit.as_ref().and_then(|l| l.get(c).copied());
            let mut d = DriveChannelSummary::of(&result.final_drive, setup.n_in, c, &name, unit, limit);
            if let (Some(l), Some(LimitAction::Clip)) = (limit, setup.spec.iteration.limit_action) {
                // the final drive's samples held at the limit: those the clip cut
                let at = result.final_drive.iter().skip(c).step_by(setup.n_in).filter(|x| x.abs() >= l).count();
                d.clipped = Some(at as u64);
            }
            d
        })
        .collect()
}

/// The warnings a summary gives about the final drive itself: no `iteration.drive_limit`
/// guarded it (naming its largest peak), and a campaign that did not converge left it in
/// `drive.drv`.
pub fn drive_warnings(setup: &CampaignSetup, result: &CampaignResult, drive: &[DriveChannelSummary]) -> Vec<String> {
    let mut warnings = Vec::new();
    if setup.drive_limit.is_none() {
        let top = drive.iter().fold(None::<&DriveChannelSummary>, |m, d| match m {
            Some(m) if m.peak >= d.peak => Some(m),
            _ => Some(d),
        });
        if let Some(d) = top {
            warnings.push(format!(
                "no iteration.drive_limit guarded the drive: its peak is {} {} on input '{}'",
                rigloop_rundir::summary::significant(d.peak),
                d.unit,
                d.name
            ));
        }
    }
    let clipped: u64 = drive.iter().filter_map(|d| d.clipped).sum();
    if clipped > 0 {
        let per: Vec<String> = drive
            .iter()
            .filter(|d| d.clipped.unwrap_or(0) > 0)
            .map(|d| format!("'{}' {}", d.name, d.clipped.unwrap_or(0)))
            .collect();
        warnings.push(format!(
            "{clipped} samples of the final drive are clipped to iteration.drive_limit ({}): the rig is asked for less than the correction wanted there",
            per.join(", ")
        ));
    }
    if result.status != Status::Converged {
        warnings.push(format!(
            "drive.drv is the best drive of a campaign that did not converge (status {}); check it before you play it",
            result.status.as_str()
        ));
    }
    warnings
}

/// The summary of `result` for the campaign `setup` on the rig's `channels`: `wall_s` of the
/// command, `processes` that ran it, in the run directory `run_dir`.
pub fn summary(
    setup: &CampaignSetup,
    result: &CampaignResult,
    channels: &Channels,
    wall_s: f64,
    processes: u32,
    run_dir: &str,
) -> Summary {
    let scenario = &setup.spec;
    let acceptance = result.acceptance.as_ref().map(|a| acceptance_summary(setup, result, a));
    let reason = acceptance.as_ref().and_then(acceptance_reason).or_else(|| result.stagnated.map(|s| s.reason()));
    let mut warnings = Vec::new();
    if let Some(p) = &result.acceptance_problem {
        warnings.push(format!("durability figures not computed for {p}"));
    }
    let drive = drive_summary(setup, result, channels);
    warnings.extend(drive_warnings(setup, result, &drive));
    Summary {
        scenario: scenario.name.clone(),
        rigloop_version: VERSION.to_string(),
        schema: SCHEMA,
        status: result.status.as_str().to_string(),
        law: result.law.as_str().to_string(),
        law_ran: result.law_ran.map(|l| l.as_str().to_string()),
        converged: result.status == Status::Converged,
        iterations: result.iterations,
        tolerance_pct: scenario.iteration.tolerance_pct,
        channel_tolerance_pct: scenario.iteration.channel_tolerance_pct.clone(),
        criterion: scenario.iteration.criterion.as_str().to_string(),
        best_iteration: result.best_iteration,
        error_pct: result.error_pct.clone(),
        united_error_pct: result.united_error_pct,
        clean_error_pct: result.clean_error_pct.clone(),
        force_error_pct: result.force_error_pct.clone(),
        drive_peak_ratio: result.drive_peak_ratio.clone(),
        noise_floor_pct: result.noise_floor_pct.clone(),
        history: result
            .history
            .iter()
            .map(|h| HistoryEntry {
                iteration: h.iteration,
                error_pct: h.error_pct.clone(),
                united_error_pct: h.united_error_pct,
            })
            .collect(),
        drive_digest: drive_digest(&result.final_drive),
        wall_s,
        processes,
        run_dir: run_dir.to_string(),
        timing: None,
        deadline_misses: None,
        target_channels: None,
        abort: result.abort.as_ref().map(|a| AbortSummary {
            input: setup.inputs.get(a.input).cloned().unwrap_or_else(|| format!("input {}", a.input)),
            sample: a.sample,
            peak: a.peak,
            limit: a.limit,
            gain: a.gain,
        }),
        warnings,
        rt: None,
        faults: Vec::new(),
        lost_timing_samples: None,
        remote: None,
        acceptance,
        reason,
        drive,
        force_error_bands: result.force_error_bands.as_ref().map(|per_input| {
            per_input
                .iter()
                .zip(channels.input_names())
                .map(|(bands, input)| ForceBandsSummary {
                    input,
                    bands: bands
                        .iter()
                        .map(|b| ForceBandSummary {
                            band_hz: b.band_hz,
                            force_energy_pct: b.force_energy_pct,
                            error_pct: b.error_pct,
                        })
                        .collect(),
                })
                .collect()
        }),
        rig_time: Some(RigTimeSummary {
            identification_s: result.rig_time.identification_s,
            cycles_s: result.rig_time.cycles_s,
            total_s: result.rig_time.total_s(),
        }),
    }
}

/// What the supervisor hands to the pipeline processes: the rig's `channels`, the `target`, its
/// `truths` (for the estimator's final report) and the sensors' noise levels.
pub fn handover(channels: Channels, target: &Target, truths: &Truths, sensor_sigma: Option<Vec<f64>>) -> Handover {
    Handover {
        channels,
        target: target.values.clone(),
        clean_target: truths.clean.clone(),
        force: truths.force.clone(),
        sensor_sigma,
    }
}

/// The target and its truths a hand-over carries, moved out of it (a target is the whole cycle
/// per channel: no second copy of it in the estimator process).
pub fn target(handover: Handover) -> (Target, Truths) {
    (Target { values: handover.target }, Truths { clean: handover.clean_target, force: handover.force })
}

/// The FRF a run directory's `frf.bin` holds, as the campaign on `setup` inverts it (`--from`):
/// every (output, input) pair of the campaign must be there by name, on the lines of its cycle of
/// `n` samples every `dt` s. Lines the file does not list stay inactive.
pub fn frf_from_table(
    table: &rigloop_rundir::FrfTable,
    outputs: &[String],
    inputs: &[String],
    n: usize,
    dt: f64,
) -> Result<FrfMatrix, String> {
    use num_complex::Complex64;
    let (n_out, n_in) = (outputs.len(), inputs.len());
    let lines = n / 2 + 1;
    let mut frf = FrfMatrix {
        n_out,
        n_in,
        n,
        dt,
        h: vec![Complex64::new(0.0, 0.0); lines * n_out * n_in],
        coherence: vec![0.0; lines * n_out * n_in],
        active: vec![false; lines],
    };
    let spacing = 1.0 / (n as f64 * dt);
    let mut seen: Option<Vec<usize>> = None;
    for (o, out) in outputs.iter().enumerate() {
        for (i, inp) in inputs.iter().enumerate() {
            let s = table.series.iter().find(|s| &s.output == out && &s.input == inp).ok_or_else(|| {
                format!("it holds no FRF from input '{inp}' to output '{out}' (was it identified on another rig?)")
            })?;
            let mut ks = Vec::with_capacity(s.freq_hz.len());
            for (j, &f) in s.freq_hz.iter().enumerate() {
                let k = (f / spacing).round();
                if !(k >= 0.0 && (k as usize) < lines && (f - k * spacing).abs() <= 1e-6 * spacing.max(f)) {
                    return Err(format!(
                        "its line at {f} Hz is not a line of this campaign's cycle ({n} samples every {dt} s: lines every {spacing} Hz); samples and dt must be the run's"
                    ));
                }
                let k = k as usize;
                let (mag, ph) = (s.magnitude[j], s.phase_deg[j].to_radians());
                if !(mag.is_finite() && ph.is_finite() && s.coherence[j].is_finite()) {
                    return Err(format!("its FRF from '{inp}' to '{out}' at {f} Hz is not finite"));
                }
                let idx = (k * n_out + o) * n_in + i;
                frf.h[idx] = Complex64::from_polar(mag, ph);
                frf.coherence[idx] = s.coherence[j];
                ks.push(k);
            }
            match &seen {
                None => seen = Some(ks),
                Some(first) if *first != ks => {
                    return Err(format!("its pairs are identified on different lines ('{inp}' to '{out}')"))
                }
                Some(_) => {}
            }
        }
    }
    for k in seen.unwrap_or_default() {
        frf.active[k] = true;
    }
    if !frf.active.iter().any(|a| *a) {
        return Err("it holds no identified line".into());
    }
    Ok(frf)
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_complex::Complex64;

    #[test]
    fn the_view_lends_the_frf_and_walks_only_its_active_lines() {
        let (n_out, n_in, n) = (2, 1, 8);
        let lines = n / 2 + 1;
        let h = (0..lines * 2).map(|x| Complex64::new(x as f64, -(x as f64))).collect();
        let coherence = (0..lines * 2).map(|x| x as f64 / 10.0).collect();
        let active = vec![false, true, false, true, true];
        let frf = FrfMatrix { n_out, n_in, n, dt: 0.5, h, coherence, active };
        let (outputs, inputs) = (["a".to_string(), "b".to_string()], ["f".to_string()]);
        let id = identified_frf(&frf, &outputs, &inputs);
        assert_eq!(id.lines().collect::<Vec<_>>(), vec![1, 3, 4]);
        assert_eq!(id.identified_lines(), 3);
        for k in id.lines() {
            assert_eq!(id.at(k), frf.at(k));
            assert_eq!(id.coherence_at(k), frf.coherence_at(k));
            assert_eq!(id.frequency(k), frf.frequency(k));
        }
        // a view of the FRF's own storage, not a copy
        assert!(std::ptr::eq(id.h, frf.h.as_slice()) && std::ptr::eq(id.coherence, frf.coherence.as_slice()));
    }

    #[test]
    fn an_frf_read_back_from_frf_bin_is_the_one_written_to_float_precision() {
        let (n_out, n_in, n, dt) = (2, 2, 64, 0.01);
        let lines = n / 2 + 1;
        let m = n_out * n_in;
        let h: Vec<Complex64> =
            (0..lines * m).map(|x| Complex64::from_polar(1.0 + x as f64 / 7.0, x as f64 * 0.37 - 2.0)).collect();
        let coherence: Vec<f64> = (0..lines * m).map(|x| 0.5 + 0.4 * (((x / n_in) % 5) as f64) / 5.0).collect();
        let active: Vec<bool> = (0..lines).map(|k| (3..20).contains(&k)).collect();
        let frf = FrfMatrix { n_out, n_in, n, dt, h, coherence, active };
        let (outputs, inputs) = (vec!["a".to_string(), "b".to_string()], vec!["f".to_string(), "g".to_string()]);
        let bytes = rigloop_rundir::frf_bin::encode_frf_bin(&identified_frf(&frf, &outputs, &inputs));
        let table = rigloop_rundir::frf_bin::parse_frf_bin(&bytes, std::path::Path::new("frf.bin")).unwrap();
        let back = frf_from_table(&table, &outputs, &inputs, n, dt).unwrap();
        assert_eq!(back.active, frf.active);
        for k in (0..lines).filter(|&k| frf.active[k]) {
            for (x, y) in frf.at(k).iter().zip(back.at(k)) {
                assert!((x - y).norm() <= 1e-6 * x.norm(), "line {k}: {x} vs {y}");
            }
            for (x, y) in frf.coherence_at(k).iter().zip(back.coherence_at(k)) {
                assert!((x - y).abs() < 1e-6, "line {k}: coherence {x} vs {y}");
            }
        }
        // another cycle's lines, and a rig without one of the pairs, are refused
        assert!(frf_from_table(&table, &outputs, &inputs, 100, dt).unwrap_err().contains("not a line"));
        let other = vec!["a".to_string(), "c".to_string()];
        assert!(frf_from_table(&table, &other, &inputs, n, dt).unwrap_err().contains("'c'"));
    }
}
