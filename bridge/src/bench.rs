//! `rigloop bench latency --transport zenoh` in the one binary linking Zenoh: opens the two
//! Zenoh sessions the way a remote campaign does ([`crate::session`]: the ping side listens like
//! the rig host on a free loopback port, the pong side `rigloop-bridge bench-pong` connects like
//! the workstation) and runs the latency crate's Zenoh ping-pong ([`rigloop_latency::zenoh`])
//! over them.

use crate::session::{open, Side};
use crate::RemoteError;
use rigloop_latency::{BenchOptions, LatencyResult};
use std::process::Command;

/// A free loopback TCP port (bound and released; the race with other programs is accepted).
pub fn free_port() -> Result<u16, RemoteError> {
    let io = |source| RemoteError::Io { op: "binding", path: "127.0.0.1:0".into(), source };
    let l = std::net::TcpListener::bind("127.0.0.1:0").map_err(io)?;
    l.local_addr().map(|a| a.port()).map_err(io)
}

/// A benchmark failure as the bridge's error (exit 3).
fn failed(e: rigloop_latency::BenchError) -> RemoteError {
    RemoteError::Zenoh { op: "bench latency", detail: e.to_string() }
}

/// The ping side: the Zenoh rows of `opts.sizes`, the pong side started as
/// `rigloop-bridge bench-pong LOCATOR`.
pub fn ping(opts: &BenchOptions) -> Result<Vec<LatencyResult>, RemoteError> {
    let locator = format!("tcp/127.0.0.1:{}", free_port()?);
    let (session, _d) = open(Side::Host, &locator, None)?;
    let exe = std::env::current_exe().map_err(|source| RemoteError::Io {
        op: "locating",
        path: "rigloop-bridge".into(),
        source,
    })?;
    let rows = rigloop_latency::zenoh::latency(opts, &session, &|| {
        let mut c = Command::new(&exe);
        c.args(["bench-pong", &locator]);
        c
    });
    let _ = zenoh::Wait::wait(session.close());
    rows.map_err(failed)
}

/// The pong side: connects to `locator` and echoes every ping until the ping side goes away.
pub fn pong(locator: &str) -> Result<(), RemoteError> {
    let (session, _d) = open(Side::Workstation, locator, None)?;
    rigloop_latency::zenoh::pong(&session).map_err(failed)
}
