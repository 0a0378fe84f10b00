//! The estimator's results as run-directory data (`rigloop_rundir`): the one conversion that
//! `rigloop solo` and the estimator process share. The run directory knows only plain data, so
//! the processes on the rig side link none of the estimator's numerics.

use crate::{CampaignResult, CampaignSetup, FrfMatrix, IterationRecord, Status, Target};
use rigloop_rundir::summary::{AbortSummary, HistoryEntry, Summary, SCHEMA, VERSION};
use rigloop_rundir::{drive_digest, CampaignResults, Channels, ConvergenceTable, Handover, IdentifiedFrf};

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

/// Everything of a finished campaign the run directory keeps but the summary, channels
/// labelled by `channels`.
pub fn results<'a>(setup: &'a CampaignSetup, result: &'a CampaignResult, channels: &Channels) -> CampaignResults<'a> {
    CampaignResults {
        scenario: &setup.scenario,
        dt: setup.dt,
        // the setup's channel names are the rig's (`CampaignSetup::new` got them from `channels`)
        frf: identified_frf(&result.frf, &setup.outputs, &setup.inputs),
        convergence: convergence_table(&channels.output_names(), &result.history),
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
}
