//! The scenario's `[realtime]` table (`docs/scenario.md`): real-time hardening of the plant and
//! the estimator in `rigloop run`, the same as `rigloop run --rt [--rt-priority N]`.

use serde::{Deserialize, Serialize};

/// `SCHED_FIFO` priority used when none is given.
pub const DEFAULT_RT_PRIORITY: i32 = 80;

/// `[realtime]`: lock memory, pre-fault, `SCHED_FIFO` for plant and estimator (when permitted).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RealtimeSpec {
    /// Harden `rigloop run` (no effect on `solo`).
    #[serde(default)]
    pub enabled: bool,
    /// `SCHED_FIFO` priority, 1 to 99.
    #[serde(default = "default_priority")]
    pub priority: i32,
}

fn default_priority() -> i32 {
    DEFAULT_RT_PRIORITY
}

impl Default for RealtimeSpec {
    fn default() -> Self {
        RealtimeSpec { enabled: false, priority: DEFAULT_RT_PRIORITY }
    }
}

impl RealtimeSpec {
    /// True for the default table, which the resolved scenario leaves out.
    pub fn is_default(&self) -> bool {
        *self == RealtimeSpec::default()
    }

    /// The range check of `realtime.priority`: the problem, if any.
    pub fn problem(&self) -> Option<String> {
        (!(1..=99).contains(&self.priority)).then(|| format!("must be between 1 and 99, not {}", self.priority))
    }
}
