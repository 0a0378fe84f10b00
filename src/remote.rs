//! The rig on another host, seen from the root CLI (which does not link Zenoh): which binary
//! takes the plant's place in `rigloop run` ([`PlantSide`]), `rigloop rig-host` (it becomes
//! `rigloop-bridge host`), and merging the bridge's report into the summary. The Zenoh side
//! lives in the `rigloop-bridge` crate and its `rigloop-bridge` binary (docs/remote.md).

use crate::error::CliError;
use rigloop_launch::Role;
use rigloop_rundir::{RunDir, Summary};
use std::path::{Path, PathBuf};

/// The Zenoh binary, beside the pipeline binaries.
pub const BRIDGE: &str = "rigloop-bridge";

/// Where the plant runs in `rigloop run`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PlantSide {
    /// `rigloop-plant` on this host, as usual.
    Local,
    /// On the rig host at `rig` (`--rig`), reached through `rigloop-bridge relay`.
    Remote {
        /// The rig host's locator.
        rig: String,
        /// The `--auth` file, made absolute.
        auth: Option<PathBuf>,
    },
}

impl PlantSide {
    /// From `--rig` and `--auth`.
    pub fn new(rig: Option<&str>, auth: Option<&Path>) -> Result<PlantSide, CliError> {
        match (rig, auth) {
            (None, None) => Ok(PlantSide::Local),
            (None, Some(_)) => Err(CliError::input("--auth applies only with --rig")),
            (Some(rig), auth) => {
                let auth = match auth {
                    Some(a) if !a.is_file() => {
                        return Err(CliError::input(format!("--auth {}: no such file", a.display())))
                    }
                    Some(a) => {
                        warn_if_readable_by_others(a);
                        Some(std::fs::canonicalize(a).unwrap_or_else(|_| a.to_path_buf()))
                    }
                    None => None,
                };
                Ok(PlantSide::Remote { rig: rig.to_string(), auth })
            }
        }
    }

    /// The binary started in the plant's place.
    pub fn binary(&self) -> &'static str {
        match self {
            PlantSide::Local => "rigloop-plant",
            PlantSide::Remote { .. } => BRIDGE,
        }
    }

    /// The pipeline binaries in start order, with this plant side.
    pub fn processes(&self, local: [&'static str; 3]) -> [&'static str; 3] {
        local.map(|n| if n == "rigloop-plant" { self.binary() } else { n })
    }

    /// Arguments that go before the common process arguments of binary `name`.
    pub fn args_for(&self, name: &str) -> Vec<String> {
        match self {
            PlantSide::Remote { rig, auth } if name == BRIDGE => {
                let mut a = vec!["relay".to_string(), "--rig".into(), rig.clone()];
                if let Some(p) = auth {
                    a.extend(["--auth".into(), p.display().to_string()]);
                }
                a
            }
            _ => Vec::new(),
        }
    }

    /// The name under which the binary of `role` leaves its one-sentence failure
    /// (`pipeline/<name>.error`, docs/run-directory.md): `bridge` for the bridge in the plant's
    /// place, else the role's name.
    pub fn error_name(&self, role: Role) -> &'static str {
        match self {
            PlantSide::Remote { .. } if role == Role::Plant => "bridge",
            _ => role.as_str(),
        }
    }

    /// Adds the bridge's report (clock offset, `network_latency`) to the summary.
    pub fn merge(&self, dir: &RunDir, summary: &mut Summary) -> Result<(), CliError> {
        if *self == PlantSide::Local {
            return Ok(());
        }
        let report = dir.read_remote().map_err(CliError::runtime)?;
        summary.timing.get_or_insert_with(Default::default).insert("network_latency".into(), report.network_latency);
        summary.remote = Some(report.remote);
        Ok(())
    }
}

/// `rigloop rig-host`: replaces this process with `rigloop-bridge host` (which links Zenoh).
/// `fmu_dir`: the one directory FMU plants may be loaded from, by file name (none without it).
pub fn rig_host(listen: &str, auth: Option<&Path>, fmu_dir: Option<&Path>) -> Result<u8, CliError> {
    use std::os::unix::process::CommandExt as _;
    if let Some(d) = fmu_dir {
        if !d.is_dir() {
            return Err(CliError::input(format!("--fmu-dir {}: is not a directory", d.display())));
        }
    }
    let bin = crate::binaries::binary(BRIDGE)?;
    let mut c = std::process::Command::new(&bin);
    c.args(["host", "--listen", listen]);
    if let Some(a) = auth {
        warn_if_readable_by_others(a);
        c.arg("--auth").arg(a);
    }
    if let Some(d) = fmu_dir {
        c.arg("--fmu-dir").arg(d);
    }
    let e = c.exec();
    Err(CliError::runtime(format!("cannot start {}: {e}", bin.display())))
}

/// An auth file holds a password: a warning on stderr when users other than its owner may read
/// it (group or others bits), with the command that fixes it.
pub fn warn_if_readable_by_others(path: &Path) {
    if let Some(mode) = readable_by_others(path) {
        eprintln!(
            "warning: --auth {}: holds a password but is readable by other users (mode {mode:o}); chmod 600 {}",
            path.display(),
            path.display()
        );
    }
}

/// The file's permission bits when group or others may read it.
pub fn readable_by_others(path: &Path) -> Option<u32> {
    use std::os::unix::fs::PermissionsExt as _;
    let mode = std::fs::metadata(path).ok()?.permissions().mode() & 0o777;
    (mode & 0o044 != 0).then_some(mode)
}

#[cfg(test)]
mod auth_mode_tests {
    use super::readable_by_others;
    use std::os::unix::fs::PermissionsExt as _;

    #[test]
    fn a_world_readable_auth_file_is_noticed_and_a_private_one_is_not() {
        let p = std::env::temp_dir().join(format!("rigloop-auth-mode-{}.toml", std::process::id()));
        std::fs::write(&p, "user = \"u\"\npassword = \"p\"\n").unwrap();
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o644)).unwrap();
        assert_eq!(readable_by_others(&p), Some(0o644));
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o600)).unwrap();
        assert_eq!(readable_by_others(&p), None);
        std::fs::remove_file(&p).unwrap();
    }
}
