//! Opening the Zenoh sessions of both sides: the rig host listens on its locator, the
//! workstation's bridge connects to it as a client; multicast scouting is off (the locator is
//! given), the link lease is short so a dead peer is noticed within [`LOSS_DEADLINE`], and an
//! `--auth` file turns on user/password authentication and, for `tls/` locators, TLS.

use crate::auth::AuthFile;
use std::path::PathBuf;
use std::time::Duration;
use zenoh::{Config, Session, Wait};

/// Zenoh link lease: a link silent for this long is closed (keep-alives go 4 times per lease).
pub const LEASE: Duration = Duration::from_millis(2000);

/// How soon a lost connection or a dead peer is reported: the lease plus a margin for the
/// liveliness notification and our polling.
pub const LOSS_DEADLINE: Duration = Duration::from_secs(5);

/// The key expressions of the rig host and of one campaign.
pub mod keys {
    /// The rig host's campaign queryable (the handshake).
    pub const CAMPAIGN: &str = "rigloop/host/campaign";
    /// The rig host's clock queryable (offset estimation).
    pub const CLOCK: &str = "rigloop/host/clock";
    /// Drive blocks, workstation to rig host.
    pub fn drive(run: u64) -> String {
        format!("rigloop/{run:016x}/drive")
    }
    /// Response blocks, rig host to workstation.
    pub fn response(run: u64) -> String {
        format!("rigloop/{run:016x}/response")
    }
    /// The plant's statistics records, rig host to workstation.
    pub fn plant_stats(run: u64) -> String {
        format!("rigloop/{run:016x}/stats/plant")
    }
    /// What real-time hardening the rig host's plant was granted (`rt-plant.json`), with `--rt`.
    pub fn rt_grant(run: u64) -> String {
        format!("rigloop/{run:016x}/rt/plant")
    }
    /// A failure of the campaign on the rig host, as JSON `{code, message}`.
    pub fn status(run: u64) -> String {
        format!("rigloop/{run:016x}/status")
    }
    /// Liveliness token of the rig host's side of a campaign.
    pub fn rig_alive(run: u64) -> String {
        format!("rigloop/{run:016x}/alive/rig")
    }
    /// Liveliness token of the workstation's side of a campaign.
    pub fn workstation_alive(run: u64) -> String {
        format!("rigloop/{run:016x}/alive/workstation")
    }
}

/// A Zenoh session could not be configured or opened.
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    /// The locator is not `tcp/ADDR:PORT` or `tls/ADDR:PORT`.
    #[error("locator {0:?} is not tcp/ADDR:PORT or tls/ADDR:PORT")]
    Locator(String),
    /// A `tls/` locator without TLS material in the auth file.
    #[error(
        "locator {0} needs an --auth file with tls_root_ca (and, on the rig host, tls_certificate and tls_private_key)"
    )]
    TlsWithoutFile(String),
    /// Zenoh refused the configuration.
    #[error("zenoh configuration {key}: {detail}")]
    Config {
        /// The configuration key.
        key: String,
        /// Zenoh's message.
        detail: String,
    },
    /// The session could not be opened (address in use, host unreachable, credentials refused).
    #[error("{0}")]
    Open(String),
    /// The user/password dictionary could not be written.
    #[error("cannot write the credentials dictionary {}: {source}", path.display())]
    Dictionary {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
}

/// Checks a locator's shape (`tcp/HOST:PORT` or `tls/HOST:PORT`).
pub fn check_locator(locator: &str) -> Result<(), SessionError> {
    let bad = || SessionError::Locator(locator.to_string());
    let rest = locator.strip_prefix("tcp/").or_else(|| locator.strip_prefix("tls/")).ok_or_else(bad)?;
    let (host, port) = rest.rsplit_once(':').ok_or_else(bad)?;
    if host.is_empty() || port.parse::<u16>().is_err() {
        return Err(bad());
    }
    Ok(())
}

fn set(config: &mut Config, key: &str, json5: String) -> Result<(), SessionError> {
    config.insert_json5(key, &json5).map_err(|e| SessionError::Config { key: key.to_string(), detail: e.to_string() })
}

fn quoted(s: &str) -> String {
    serde_json::Value::String(s.to_string()).to_string()
}

/// Which side a session is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// The rig host: listens.
    Host,
    /// The workstation's bridge: connects.
    Workstation,
}

/// Removes the credentials dictionary written for a rig host when dropped.
#[derive(Debug)]
pub struct Dictionary(Option<PathBuf>);

impl Drop for Dictionary {
    fn drop(&mut self) {
        if let Some(p) = &self.0 {
            let _ = std::fs::remove_file(p);
        }
    }
}

/// Builds the Zenoh config of `side` for `locator`, with `auth` if given.
pub fn config(side: Side, locator: &str, auth: Option<&AuthFile>) -> Result<(Config, Dictionary), SessionError> {
    check_locator(locator)?;
    let mut c = Config::default();
    match side {
        Side::Host => {
            set(&mut c, "mode", quoted("peer"))?;
            set(&mut c, "listen/endpoints", format!("[{}]", quoted(locator)))?;
            set(&mut c, "listen/exit_on_failure", "true".into())?;
        }
        Side::Workstation => {
            set(&mut c, "mode", quoted("client"))?;
            set(&mut c, "connect/endpoints", format!("[{}]", quoted(locator)))?;
            set(&mut c, "connect/timeout_ms", "5000".into())?;
            set(&mut c, "connect/exit_on_failure", "true".into())?;
        }
    }
    set(&mut c, "scouting/multicast/enabled", "false".into())?;
    set(&mut c, "scouting/gossip/enabled", "false".into())?;
    set(&mut c, "transport/link/tx/lease", LEASE.as_millis().to_string())?;
    set(&mut c, "transport/link/tx/keep_alive", "4".into())?;
    set(&mut c, "adminspace/enabled", "false".into())?;
    let mut dictionary = Dictionary(None);
    if let Some(a) = auth {
        set(&mut c, "transport/auth/usrpwd/user", quoted(&a.user))?;
        set(&mut c, "transport/auth/usrpwd/password", quoted(&a.password))?;
        if side == Side::Host {
            // The host accepts exactly the auth file's user; Zenoh reads the dictionary at open.
            let path = std::env::temp_dir().join(format!("rigloop-rig-host-{}.usrpwd", std::process::id()));
            write_private(&path, format!("{}:{}\n", a.user, a.password).as_bytes())
                .map_err(|source| SessionError::Dictionary { path: path.clone(), source })?;
            set(&mut c, "transport/auth/usrpwd/dictionary_file", quoted(&path.display().to_string()))?;
            dictionary = Dictionary(Some(path));
        }
        let p = |p: &PathBuf| quoted(&p.display().to_string());
        if let Some(ca) = &a.tls_root_ca {
            set(&mut c, "transport/link/tls/root_ca_certificate", p(ca))?;
        }
        if let (Some(cert), Some(key)) = (&a.tls_certificate, &a.tls_private_key) {
            match side {
                Side::Host => {
                    set(&mut c, "transport/link/tls/listen_certificate", p(cert))?;
                    set(&mut c, "transport/link/tls/listen_private_key", p(key))?;
                    set(&mut c, "transport/link/tls/enable_mtls", "true".into())?;
                }
                Side::Workstation => {
                    set(&mut c, "transport/link/tls/connect_certificate", p(cert))?;
                    set(&mut c, "transport/link/tls/connect_private_key", p(key))?;
                    set(&mut c, "transport/link/tls/enable_mtls", "true".into())?;
                }
            }
        }
    }
    if locator.starts_with("tls/") && !auth.is_some_and(AuthFile::has_tls) {
        return Err(SessionError::TlsWithoutFile(locator.to_string()));
    }
    Ok((c, dictionary))
}

fn write_private(path: &std::path::Path, bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write as _;
    use std::os::unix::fs::OpenOptionsExt as _;
    let _ = std::fs::remove_file(path);
    let mut f = std::fs::OpenOptions::new().write(true).create_new(true).mode(0o600).open(path)?;
    f.write_all(bytes)
}

/// Zenoh's error text without the source locations it appends (` at /path/file.rs:N.`).
pub fn plain(message: &str) -> String {
    let cut = message.find(" at /").map_or(message, |i| &message[..i]);
    cut.replace(['[', ']'], "").trim_end_matches('.').trim().to_string()
}

/// Opens a session of `side` on `locator`.
pub fn open(side: Side, locator: &str, auth: Option<&AuthFile>) -> Result<(Session, Dictionary), SessionError> {
    let (config, dictionary) = config(side, locator, auth)?;
    let session = zenoh::open(config).wait().map_err(|e| SessionError::Open(plain(&e.to_string())))?;
    Ok((session, dictionary))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn locators_are_checked() {
        assert!(check_locator("tcp/127.0.0.1:7447").is_ok());
        assert!(check_locator("tls/rig.local:7447").is_ok());
        for bad in ["127.0.0.1:7447", "tcp/127.0.0.1", "udp/1.2.3.4:5", "tcp/:80", "tcp/h:99999"] {
            assert!(check_locator(bad).is_err(), "{bad}");
        }
        assert!(matches!(config(Side::Workstation, "tls/h:1", None), Err(SessionError::TlsWithoutFile(_))));
        assert_eq!(
            plain("Can not bind tcp/1.2.3.4:5: [1.2.3.4:5: Address already in use (os error 98) at /x/tcp.rs:61.] at /y/u.rs:338."),
            "Can not bind tcp/1.2.3.4:5: 1.2.3.4:5: Address already in use (os error 98)"
        );
    }
}
