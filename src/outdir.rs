//! Choosing a run's directory so that two runs never mix: the default is a fresh
//! `runs/<scenario>-<time>-<pid>/`; an `--out` that already holds files is refused unless
//! `--force`, which empties it first. The path is made absolute, so the summary's `run_dir`
//! names the same directory from anywhere.

use crate::error::CliError;
use rigloop_rundir::RunDir;
use std::path::{Path, PathBuf};

/// The run directory for `out` (or the default for scenario `name`), absolute, checked to be
/// absent or empty; with `force` a non-empty directory is emptied. Nothing is created here.
pub fn choose(out: Option<&Path>, force: bool, name: &str) -> Result<RunDir, CliError> {
    let path = match out {
        Some(p) => p.to_path_buf(),
        None => crate::default_run_dir(name),
    };
    let abs = std::path::absolute(&path)
        .map_err(|e| CliError::input(format!("--out {}: cannot make the path absolute: {e}", path.display())))?;
    prepare(&abs, force)?;
    Ok(RunDir::new(abs))
}

fn entries(dir: &Path) -> Result<Vec<PathBuf>, CliError> {
    let read =
        std::fs::read_dir(dir).map_err(|e| CliError::input(format!("--out {}: cannot read: {e}", dir.display())))?;
    let mut v: Vec<PathBuf> = read.filter_map(|e| e.ok()).map(|e| e.path()).collect();
    v.sort();
    Ok(v)
}

fn prepare(dir: &Path, force: bool) -> Result<(), CliError> {
    if !dir.exists() {
        return Ok(());
    }
    if !dir.is_dir() {
        return Err(CliError::input(format!("--out {}: exists and is not a directory", dir.display())));
    }
    let found = entries(dir)?;
    if found.is_empty() {
        return Ok(());
    }
    if !force {
        let names: Vec<String> =
            found.iter().take(3).filter_map(|p| p.file_name()).map(|n| n.to_string_lossy().into_owned()).collect();
        return Err(CliError::input(format!(
            "--out {}: is not empty ({} entries, e.g. {}); choose a new directory, or pass --force to empty it first",
            dir.display(),
            found.len(),
            names.join(", ")
        )));
    }
    if dir.parent().is_none() {
        return Err(CliError::input(format!("--out {}: refusing to empty a file-system root", dir.display())));
    }
    for p in found {
        let removed =
            if p.is_dir() && !p.is_symlink() { std::fs::remove_dir_all(&p) } else { std::fs::remove_file(&p) };
        removed.map_err(|e| CliError::runtime(format!("--force: cannot remove {}: {e}", p.display())))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("rigloop-outdir-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    #[test]
    fn absent_or_empty_is_taken_and_made_absolute() {
        let d = scratch("absent");
        assert_eq!(choose(Some(&d), false, "x").unwrap().path(), d.as_path());
        std::fs::create_dir_all(&d).unwrap();
        assert!(choose(Some(&d), false, "x").is_ok());
        let rel = choose(Some(Path::new("some/rel")), false, "x").unwrap();
        assert!(rel.path().is_absolute() && rel.path().ends_with("some/rel"));
        let default = choose(None, false, "thesis-2dof-lin").unwrap();
        assert!(default.path().is_absolute());
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn non_empty_is_refused_unless_forced_which_empties_it() {
        let d = scratch("full");
        std::fs::create_dir_all(d.join("plots")).unwrap();
        std::fs::write(d.join("summary.json"), "{}").unwrap();
        std::fs::write(d.join("plots/old.svg"), "<svg/>").unwrap();
        let e = choose(Some(&d), false, "x").unwrap_err();
        assert_eq!(e.code, 2);
        assert!(e.message.contains("not empty") && e.message.contains("--force"), "{e}");
        assert!(d.join("summary.json").exists(), "a refused --out is left alone");
        choose(Some(&d), true, "x").unwrap();
        assert!(d.is_dir() && entries(&d).unwrap().is_empty());
        // A plain file is not a directory to run in.
        let f = d.join("file");
        std::fs::write(&f, "x").unwrap();
        assert_eq!(choose(Some(&f), true, "x").unwrap_err().code, 2);
        std::fs::remove_dir_all(&d).unwrap();
    }
}
