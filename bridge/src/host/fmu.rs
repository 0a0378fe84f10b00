//! Which FMU a remote campaign's plant may load: an FMU is native code, so the rig host loads
//! only FMUs from the directory its operator named when starting it (`rig-host --fmu-dir DIR`),
//! by file name. The workstation sends the file name and the SHA-256 of its own copy (the
//! target and the reports are computed on it), never the file; a path, a name that is not in
//! the directory (or leads out of it), or a copy that differs is refused before the plant
//! starts (exit 2 on the workstation, one sentence).

use rigloop_scenario::scenario::Scenario;
use sha2::{Digest, Sha256};
use std::path::{Component, Path};

/// The SHA-256 of a file, in lower-case hex.
pub fn sha256_hex(path: &Path) -> std::io::Result<String> {
    let bytes = std::fs::read(path)?;
    Ok(Sha256::digest(&bytes).iter().map(|b| format!("{b:02x}")).collect())
}

/// Points `scenario.model.fmu` (a bare file name) at the operator's copy in `fmu_dir`, checking
/// it against the workstation's `sha256`; the refusal is one sentence.
pub fn resolve(scenario: &mut Scenario, fmu_dir: Option<&Path>, sha256: Option<&str>) -> Result<(), String> {
    let Some(asked) = scenario.model.fmu.clone() else { return Ok(()) };
    let shown = asked.display();
    let mut parts = asked.components();
    let bare = matches!((parts.next(), parts.next()), (Some(Component::Normal(_)), None));
    if !bare {
        return Err(format!(
            "model.fmu = \"{shown}\": this rig host loads FMUs by file name from its --fmu-dir only, not by path"
        ));
    }
    let Some(dir) = fmu_dir else {
        return Err(format!(
            "model.fmu = \"{shown}\": this rig host loads no FMUs (its operator starts it with --fmu-dir DIR to allow them)"
        ));
    };
    let candidate = dir.join(&asked);
    let real = candidate
        .canonicalize()
        .map_err(|_| format!("model.fmu = \"{shown}\": there is no such FMU in this rig host's --fmu-dir"))?;
    if real.parent() != Some(dir) || !real.is_file() {
        return Err(format!("model.fmu = \"{shown}\": is not a file of this rig host's --fmu-dir"));
    }
    let ours =
        sha256_hex(&real).map_err(|e| format!("model.fmu = \"{shown}\": cannot be read on the rig host ({e})"))?;
    match sha256 {
        Some(theirs) if theirs != ours => {
            return Err(format!(
                "model.fmu = \"{shown}\": the rig host's copy differs from the workstation's (SHA-256 {} against {})",
                &ours[..12],
                &theirs[..theirs.len().min(12)]
            ))
        }
        Some(_) => {}
        None => return Err(format!("model.fmu = \"{shown}\": the campaign request carries no SHA-256 of the FMU")),
    }
    scenario.model.fmu = Some(real);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scenario(fmu: &str) -> Scenario {
        let mut s = Scenario::from_toml_str("[model]\npreset = \"sdof\"\n", "t.toml", &[]).unwrap();
        s.model.preset = None;
        s.model.fmu = Some(fmu.into());
        s
    }

    #[test]
    fn only_a_file_of_the_fmu_dir_by_name_with_the_same_bytes_is_accepted() {
        let dir = tempfile::tempdir().unwrap();
        let fmu_dir = dir.path().join("fmus");
        std::fs::create_dir(&fmu_dir).unwrap();
        let fmu_dir = fmu_dir.canonicalize().unwrap();
        std::fs::write(fmu_dir.join("car.fmu"), b"the operator's car").unwrap();
        std::fs::write(dir.path().join("outside.fmu"), b"elsewhere").unwrap();
        std::os::unix::fs::symlink(dir.path().join("outside.fmu"), fmu_dir.join("link.fmu")).unwrap();
        let sha = sha256_hex(&fmu_dir.join("car.fmu")).unwrap();

        let mut s = scenario("car.fmu");
        resolve(&mut s, Some(&fmu_dir), Some(&sha)).unwrap();
        assert_eq!(s.model.fmu.as_deref(), Some(fmu_dir.join("car.fmu").as_path()));

        let outside = dir.path().join("outside.fmu").display().to_string();
        let refused = [
            (outside.as_str(), Some(fmu_dir.as_path()), Some(sha.as_str()), "not by path"),
            ("../outside.fmu", Some(&fmu_dir), Some(&sha), "not by path"),
            ("fmus/car.fmu", Some(&fmu_dir), Some(&sha), "not by path"),
            ("link.fmu", Some(&fmu_dir), Some(&sha), "is not a file of"),
            ("other.fmu", Some(&fmu_dir), Some(&sha), "no such FMU"),
            ("car.fmu", None, Some(&sha), "loads no FMUs"),
            ("car.fmu", Some(&fmu_dir), Some("00"), "differs"),
            ("car.fmu", Some(&fmu_dir), None, "no SHA-256"),
        ];
        for (name, d, h, words) in refused {
            let e = resolve(&mut scenario(name), d, h).unwrap_err();
            assert!(e.contains(words) && e.starts_with("model.fmu"), "{name}: {e}");
        }
    }
}
