//! The estimator's results as run-directory data (`rigloop_rundir`): the one conversion that
//! `rigloop solo` and the estimator process share. The run directory knows only plain data, so
//! the processes on the rig side link none of the estimator's numerics.

use crate::{CampaignResult, CampaignSetup, FrfMatrix, IterationRecord, Status, Target};
use rigloop_rundir::summary::{AbortSummary, HistoryEntry, Summary, SCHEMA, VERSION};
use rigloop_rundir::{drive_digest, CampaignResults, Channels, ConvergenceTable, Handover, IdentifiedFrf};

/// The identified lines of `frf`, channels named by `outputs` and `inputs`.
pub fn identified_frf(frf: &FrfMatrix, outputs: &[String], inputs: &[String]) -> IdentifiedFrf {
    let lines: Vec<usize> = (0..frf.lines()).filter(|&k| frf.active[k]).collect();
    IdentifiedFrf {
        outputs: outputs.to_vec(),
        inputs: inputs.to_vec(),
        n: frf.n,
        dt: frf.dt,
        h: lines.iter().flat_map(|&k| frf.at(k).iter().copied()).collect(),
        coherence: lines.iter().flat_map(|&k| frf.coherence_at(k).iter().copied()).collect(),
        lines,
    }
}

/// The convergence table of a campaign's history, one column per output.
pub fn convergence_table(outputs: &[String], records: &[IterationRecord]) -> ConvergenceTable {
    ConvergenceTable {
        channels: outputs.to_vec(),
        history: records.iter().map(|r| (r.iteration, r.error_pct.clone())).collect(),
    }
}

/// Everything of a finished campaign the run directory keeps but the summary, channels
/// labelled by `channels`.
pub fn results<'a>(setup: &'a CampaignSetup, result: &'a CampaignResult, channels: &Channels) -> CampaignResults<'a> {
    let (outputs, inputs) = (channels.output_names(), channels.input_names());
    CampaignResults {
        scenario: &setup.scenario,
        dt: setup.dt,
        frf: identified_frf(&result.frf, &outputs, &inputs),
        convergence: convergence_table(&outputs, &result.history),
        target: &setup.target.values,
        clean_target: setup.target.clean.as_deref(),
        force: setup.target.force.as_deref(),
        final_response: &result.final_response,
        final_drive: &result.final_drive,
    }
}

/// The summary of `result` for the campaign `setup`: `wall_s` of the command, `processes` that
/// ran it, in the run directory `run_dir`.
pub fn summary(setup: &CampaignSetup, result: &CampaignResult, wall_s: f64, processes: u32, run_dir: &str) -> Summary {
    let scenario = &setup.scenario;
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
        warnings: Vec::new(),
        rt: None,
        faults: Vec::new(),
        lost_timing_samples: None,
        remote: None,
    }
}

/// What the supervisor hands to the pipeline processes: the rig's `channels`, the `target` with
/// its truths, and the sensors' noise levels.
pub fn handover(channels: Channels, target: &Target, sensor_sigma: Option<Vec<f64>>) -> Handover {
    Handover {
        channels,
        target: target.values.clone(),
        clean_target: target.clean.clone(),
        force: target.force.clone(),
        sensor_sigma,
    }
}

/// The target a hand-over carries, moved out of it (a target is the whole cycle per channel:
/// no second copy of it in the estimator process).
pub fn target(handover: Handover) -> Target {
    Target { values: handover.target, clean: handover.clean_target, force: handover.force }
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_complex::Complex64;

    #[test]
    fn only_the_active_lines_are_kept_in_line_order() {
        let (n_out, n_in, n) = (2, 1, 8);
        let lines = n / 2 + 1;
        let h = (0..lines * 2).map(|x| Complex64::new(x as f64, -(x as f64))).collect();
        let coherence = (0..lines * 2).map(|x| x as f64 / 10.0).collect();
        let active = vec![false, true, false, true, true];
        let frf = FrfMatrix { n_out, n_in, n, dt: 0.5, h, coherence, active };
        let id = identified_frf(&frf, &["a".into(), "b".into()], &["f".into()]);
        assert_eq!(id.lines, vec![1, 3, 4]);
        for (r, &k) in id.lines.iter().enumerate() {
            assert_eq!(id.at(r), frf.at(k));
            assert_eq!(id.coherence_at(r), frf.coherence_at(k));
            assert_eq!(id.frequency(k), frf.frequency(k));
        }
    }
}
