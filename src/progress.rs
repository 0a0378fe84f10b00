//! Progress on stderr: a progress bar over identification plays and drive cycles when stderr is
//! a terminal, one plain line per event otherwise, nothing with `--quiet`. Stdout stays free
//! for `--json`. The bar measures rig time (samples played against the most the campaign may
//! play), so its estimate of the time left holds when the plays differ in length (a short
//! identification period before long drive cycles); it is an upper bound, since a campaign that
//! converges early plays less.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rigloop_estimator::{FrfMatrix, IterationRecord, Observer};
use rigloop_rig::{Phase, PlayRequest};
use std::io::IsTerminal;

/// Writes progress to stderr.
pub struct Progress {
    quiet: bool,
    scenario: String,
    tolerance: f64,
    bar: Option<ProgressBar>,
}

impl Progress {
    /// Progress for `scenario`; silent when `quiet`; a bar only when stderr is a terminal.
    pub fn new(scenario: &str, tolerance: f64, quiet: bool) -> Progress {
        let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
            let b = ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr());
            b.set_style(
                ProgressStyle::with_template("{prefix} [{bar:30}] {percent:>3}% {elapsed} (at most {eta} left) {msg}")
                    .unwrap_or_else(|_| ProgressStyle::default_bar())
                    .progress_chars("=> "),
            );
            b.set_prefix(scenario.to_string());
            b
        });
        Progress { quiet, scenario: scenario.to_string(), tolerance, bar }
    }

    /// Removes the bar (call before printing results).
    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        self.finish();
    }
}

impl Observer for Progress {
    fn rig_progress(&mut self, played: u64, at_most: u64) {
        if let Some(b) = &self.bar {
            b.set_length(at_most.max(1));
            b.set_position(played);
        }
    }

    fn play_started(&mut self, request: &PlayRequest, _total: u32) {
        if let Some(b) = &self.bar {
            if request.phase == Phase::Identification {
                b.set_message(format!("identification play {}", request.cycle + 1));
            }
        } else if !self.quiet && request.phase == Phase::Identification {
            eprintln!("{}: identification play {}", self.scenario, request.cycle + 1);
        }
    }

    fn identified(&mut self, frf: &FrfMatrix) {
        let active = frf.active.iter().filter(|a| **a).count();
        tracing::info!(scenario = %self.scenario, active, lines = frf.lines(), "FRF identified");
        match &self.bar {
            Some(b) => b.set_message(format!("FRF identified on {active} of {} lines", frf.lines())),
            None if !self.quiet => eprintln!("{}: FRF identified on {active} of {} lines", self.scenario, frf.lines()),
            None => {}
        }
    }

    fn iteration(&mut self, r: &IterationRecord) {
        let worst = r.error_pct.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        tracing::debug!(scenario = %self.scenario, iteration = r.iteration, united = r.united_error_pct, worst, "drive cycle");
        if let Some(b) = &self.bar {
            b.set_message(format!(
                "iteration {}: worst channel {worst:.3} %, united {:.3} % (tolerance {} %)",
                r.iteration, r.united_error_pct, self.tolerance
            ));
        } else if !self.quiet {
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
