//! Choosing a run's directory so that two runs never mix and nothing of the user's is lost: the
//! default is a fresh `runs/<scenario>-<time>-<pid>/`; an `--out` that already holds files is
//! refused unless `--force`, and `--force` clears only a directory rigloop itself wrote (it holds
//! the run marker, or only files of rigloop's names), only the files rigloop writes, and never
//! one that holds an input of the run. The chosen directory is claimed at once (created, marked,
//! shown to be writable) so that no campaign plays into a directory it cannot write. The path is
//! made absolute, so the summary's `run_dir` names the same directory from anywhere.

use crate::error::CliError;
use rigloop_rundir::RunDir;
use std::path::{Path, PathBuf};

/// The marker file every run directory holds: what makes it one `--force` may clear.
pub const MARKER: &str = ".rigloop-run";

/// The entries rigloop writes into a run directory: `--force` removes these and nothing else.
pub const OWN_ENTRIES: &[&str] = &[
    MARKER,
    "summary.json",
    "scenario.toml",
    "convergence.csv",
    "acceptance.csv",
    "frf.csv",
    "frf.bin",
    "target.rsp",
    "response.rsp",
    "drive.drv",
    "force.drv",
    "clean_target.rsp",
    "report.html",
    "scheduling.json",
    "histograms",
    "plots",
    "pipeline",
    "offline",
    "PLAY.md",
];

/// The run directory for `out` (or the default for scenario `name`), absolute, checked to be
/// absent or empty (with `force`: a run directory of rigloop's, cleared of rigloop's files,
/// holding none of the run's `inputs`), then claimed: created with its marker.
pub fn choose(out: Option<&Path>, force: bool, name: &str, inputs: &[&Path]) -> Result<RunDir, CliError> {
    let path = match out {
        Some(p) => p.to_path_buf(),
        None => crate::default_run_dir(name),
    };
    let abs = std::path::absolute(&path)
        .map_err(|e| CliError::input(format!("--out {}: cannot make the path absolute: {e}", path.display())))?;
    prepare(&abs, force, inputs)?;
    claim(&abs)?;
    Ok(RunDir::new(abs))
}

/// Creates `dir` and its marker: an `--out` that cannot be written fails here, before anything
/// is played.
fn claim(dir: &Path) -> Result<(), CliError> {
    let fail = |what: &str, e: std::io::Error| {
        CliError::input(format!("--out {}: cannot {what}: {e}; choose a directory you can write", dir.display()))
    };
    std::fs::create_dir_all(dir).map_err(|e| fail("create it", e))?;
    std::fs::write(
        dir.join(MARKER),
        format!("rigloop {} run directory: `--force` may clear rigloop's own files here\n", env!("CARGO_PKG_VERSION")),
    )
    .map_err(|e| fail("write into it", e))
}

/// Refuses an output directory `dir` (given as option `flag`) that already holds anything: a
/// command that writes several run directories below it (`thesis --out`) or a plot into it
/// (`compare --out`) never mixes its files with others.
pub fn require_empty(flag: &str, dir: &Path) -> Result<(), CliError> {
    if !dir.exists() {
        return Ok(());
    }
    if !dir.is_dir() {
        return Err(CliError::input(format!("{flag} {}: exists and is not a directory", dir.display())));
    }
    let found = entries(dir)?;
    if let Some(first) = found.first() {
        return Err(CliError::input(format!(
            "{flag} {}: is not empty ({} entries, e.g. {}); choose a new directory",
            dir.display(),
            found.len(),
            first.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default()
        )));
    }
    Ok(())
}

/// The files a run reads: its scenario file, its target file (`--target` or `target.file`).
pub fn inputs_of<'a>(args: &'a crate::load::ScenarioArgs, scenario: &'a rigloop_scenario::Scenario) -> Vec<&'a Path> {
    [args.config.as_deref(), args.target.as_deref(), scenario.target.file.as_deref()].into_iter().flatten().collect()
}

fn entries(dir: &Path) -> Result<Vec<PathBuf>, CliError> {
    let read =
        std::fs::read_dir(dir).map_err(|e| CliError::input(format!("--out {}: cannot read: {e}", dir.display())))?;
    let mut v: Vec<PathBuf> = read.filter_map(|e| e.ok()).map(|e| e.path()).collect();
    v.sort();
    Ok(v)
}

fn is_own(p: &Path) -> bool {
    p.file_name().and_then(|n| n.to_str()).is_some_and(|n| OWN_ENTRIES.contains(&n) || is_offline_play(n))
}

/// An offline campaign's drive file: `ident-NN.drv`/`.csv` or `drive-NNN.drv`/`.csv`.
fn is_offline_play(name: &str) -> bool {
    let Some((stem, ext)) = name.rsplit_once('.') else { return false };
    let digits = |d: &str| !d.is_empty() && d.bytes().all(|b| b.is_ascii_digit());
    matches!(ext, "drv" | "csv")
        && (stem.strip_prefix("ident-").is_some_and(digits) || stem.strip_prefix("drive-").is_some_and(digits))
}

fn prepare(dir: &Path, force: bool, inputs: &[&Path]) -> Result<(), CliError> {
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
    let names = |v: &[&PathBuf]| -> String {
        v.iter()
            .take(3)
            .filter_map(|p| p.file_name())
            .map(|n| n.to_string_lossy().into_owned())
            .collect::<Vec<_>>()
            .join(", ")
    };
    if !force {
        return Err(CliError::input(format!(
            "--out {}: is not empty ({} entries, e.g. {}); choose a new directory, or pass --force to clear a previous run's files from it",
            dir.display(),
            found.len(),
            names(&found.iter().collect::<Vec<_>>())
        )));
    }
    if dir.parent().is_none() {
        return Err(CliError::input(format!("--out {}: refusing to clear a file-system root", dir.display())));
    }
    let canonical = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
    let here = canonical(dir);
    if let Some(input) = inputs.iter().map(|p| canonical(p)).find(|p| p.starts_with(&here)) {
        return Err(CliError::input(format!(
            "--out {}: holds {}, an input of this run; --force will not clear it: choose another directory",
            dir.display(),
            input.display()
        )));
    }
    let marked = dir.join(MARKER).is_file();
    let foreign: Vec<&PathBuf> = found.iter().filter(|p| !is_own(p)).collect();
    if !marked && !foreign.is_empty() {
        return Err(CliError::input(format!(
            "--out {}: is not a rigloop run directory (no {MARKER}, and it holds {} other entries, e.g. {}); --force clears only rigloop's own run directories: choose a new directory",
            dir.display(),
            foreign.len(),
            names(&foreign)
        )));
    }
    // Only rigloop's own entries go; anything else in a marked directory stays where it is.
    for p in found.iter().filter(|p| is_own(p)) {
        let removed = if p.is_dir() && !p.is_symlink() { std::fs::remove_dir_all(p) } else { std::fs::remove_file(p) };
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
        assert_eq!(choose(Some(&d), false, "x", &[]).unwrap().path(), d.as_path());
        assert!(d.join(MARKER).is_file(), "claimed at once");
        std::fs::remove_dir_all(&d).unwrap();
        std::fs::create_dir_all(&d).unwrap();
        assert!(choose(Some(&d), false, "x", &[]).is_ok());
        let rel_root = scratch("rel");
        let rel = choose(Some(&rel_root.join("some/rel")), false, "x", &[]).unwrap();
        assert!(rel.path().is_absolute() && rel.path().ends_with("some/rel"));
        std::fs::remove_dir_all(&d).unwrap();
        std::fs::remove_dir_all(&rel_root).unwrap();
    }

    #[test]
    fn non_empty_is_refused_unless_forced_which_empties_it() {
        let d = scratch("full");
        std::fs::create_dir_all(d.join("plots")).unwrap();
        std::fs::write(d.join("summary.json"), "{}").unwrap();
        std::fs::write(d.join("plots/old.svg"), "<svg/>").unwrap();
        let e = choose(Some(&d), false, "x", &[]).unwrap_err();
        assert_eq!(e.code, 2);
        assert!(e.message.contains("not empty") && e.message.contains("--force"), "{e}");
        assert!(d.join("summary.json").exists(), "a refused --out is left alone");
        // only rigloop's names (a run directory of an older rigloop): cleared
        choose(Some(&d), true, "x", &[]).unwrap();
        assert_eq!(entries(&d).unwrap(), vec![d.join(MARKER)]);
        // A plain file is not a directory to run in.
        let f = d.join("file");
        std::fs::write(&f, "x").unwrap();
        assert_eq!(choose(Some(&f), true, "x", &[]).unwrap_err().code, 2);
        std::fs::remove_dir_all(&d).unwrap();
    }
}

#[cfg(test)]
mod force_tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("rigloop-outdir-force-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn force_never_clears_a_folder_that_is_not_a_run_directory() {
        let d = scratch("user");
        std::fs::create_dir_all(d.join("sub")).unwrap();
        for f in ["thesis.docx", "sub/data.bin", "my.toml"] {
            std::fs::write(d.join(f), "mine").unwrap();
        }
        let e = choose(Some(&d), true, "x", &[]).unwrap_err();
        assert_eq!(e.code, 2);
        assert!(e.message.contains("not a rigloop run directory"), "{e}");
        for f in ["thesis.docx", "sub/data.bin", "my.toml"] {
            assert!(d.join(f).exists(), "{f} was removed");
        }
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn force_clears_only_rigloops_files_from_a_marked_directory() {
        let d = scratch("marked");
        choose(Some(&d), false, "x", &[]).unwrap();
        std::fs::create_dir_all(d.join("plots")).unwrap();
        std::fs::write(d.join("summary.json"), "{}").unwrap();
        std::fs::write(d.join("notes.txt"), "mine").unwrap();
        choose(Some(&d), true, "x", &[]).unwrap();
        assert!(!d.join("summary.json").exists() && !d.join("plots").exists());
        assert_eq!(std::fs::read_to_string(d.join("notes.txt")).unwrap(), "mine", "not rigloop's: left alone");
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn force_refuses_a_directory_that_holds_an_input_of_the_run() {
        let d = scratch("input");
        choose(Some(&d), false, "x", &[]).unwrap();
        std::fs::write(d.join("target.rsp"), "a previous run's target").unwrap();
        let input = d.join("target.rsp");
        let e = choose(Some(&d), true, "x", &[input.as_path()]).unwrap_err();
        assert!(e.message.contains("an input of this run"), "{e}");
        assert!(input.exists());
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn an_unwritable_out_fails_before_anything_runs() {
        let d = scratch("ro");
        let f = d.join("a-file");
        std::fs::write(&f, "x").unwrap();
        // a directory below a plain file can never be created
        let e = choose(Some(&f.join("run")), false, "x", &[]).unwrap_err();
        assert_eq!(e.code, 2);
        assert!(e.message.contains("cannot create"), "{e}");
        std::fs::remove_dir_all(&d).unwrap();
    }
}
