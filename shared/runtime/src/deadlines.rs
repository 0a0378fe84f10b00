//! The runtime's time limits, in one place that every module can import: the process
//! helpers wait by them and the stall rule of [`crate::heartbeat`] allows for them.

use std::time::Duration;

/// How long a receive waits before checking whether the peers are still alive.
pub const LIVENESS_PERIOD: Duration = Duration::from_millis(500);

/// How long the start-up handshake may take.
pub const HANDSHAKE_TIMEOUT: Duration = Duration::from_secs(20);
