//! Progress on stderr: one plain line per identification play and per drive cycle (nothing with
//! `--quiet`), so long campaigns show they are alive without touching stdout.

use rigloop_estimator::{FrfMatrix, IterationRecord, Observer};
use rigloop_shared::play::{Phase, PlayRequest};

/// Writes progress lines to stderr.
pub struct Progress {
    quiet: bool,
    scenario: String,
    tolerance: f64,
}

impl Progress {
    /// Progress for `scenario`; silent when `quiet`.
    pub fn new(scenario: &str, tolerance: f64, quiet: bool) -> Progress {
        Progress { quiet, scenario: scenario.to_string(), tolerance }
    }
}

impl Observer for Progress {
    fn play_started(&mut self, request: &PlayRequest, _total: u32) {
        if !self.quiet && request.phase == Phase::Identification {
            eprintln!("{}: identification play {}", self.scenario, request.cycle + 1);
        }
    }

    fn identified(&mut self, frf: &FrfMatrix) {
        if !self.quiet {
            let active = frf.active.iter().filter(|a| **a).count();
            eprintln!("{}: FRF identified on {active} of {} lines", self.scenario, frf.lines());
        }
    }

    fn iteration(&mut self, r: &IterationRecord) {
        if !self.quiet {
            let errs: Vec<String> = r.error_pct.iter().map(|e| format!("{e:.4}")).collect();
            eprintln!(
                "{}: iteration {:>3}: error % [{}] united {:.4} (tolerance {})",
                self.scenario,
                r.iteration,
                errs.join(", "),
                r.united_error_pct,
                self.tolerance
            );
        }
    }
}
