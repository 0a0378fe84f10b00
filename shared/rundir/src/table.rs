//! What the run directory's readers share: the CSV tables' (`convergence.csv`, `frf.csv`) header
//! check, field splitting, number parsing and first-seen ordering, and reading a file that may
//! be absent.

use crate::RunDirError;
use std::path::Path;

/// Checks the header and yields `(1-based line number, trimmed fields)` per non-blank data
/// line; errors are `(line, message)`.
pub(crate) fn data_lines<'a>(
    text: &'a str,
    header: &str,
) -> Result<impl Iterator<Item = (usize, Vec<&'a str>)> + 'a, (usize, String)> {
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l));
    let found =
        lines.by_ref().find(|(_, l)| !l.trim().is_empty()).map(|(n, l)| (n, l.trim().trim_start_matches('\u{feff}')));
    match found {
        Some((_, l)) if l.split(',').map(str::trim).collect::<Vec<_>>().join(",") == header => {}
        Some((n, l)) => return Err((n, format!("expected header '{header}', found '{l}'"))),
        None => return Err((1, format!("missing header '{header}'"))),
    }
    Ok(lines.filter(|(_, l)| !l.trim().is_empty()).map(|(n, l)| (n, l.split(',').map(str::trim).collect())))
}

/// Exactly `N` fields.
pub(crate) fn fields_exact<'a, const N: usize>(fields: &[&'a str]) -> Result<[&'a str; N], String> {
    <[&str; N]>::try_from(fields).map_err(|_| format!("expected {N} comma-separated fields, found {}", fields.len()))
}

/// A number field.
pub(crate) fn parse_f64(what: &str, s: &str) -> Result<f64, String> {
    s.parse().map_err(|_| format!("{what} '{s}' is not a number"))
}

/// The index of the first element `is` accepts, pushing `new()` first when there is none.
pub(crate) fn position_or_push<T>(v: &mut Vec<T>, is: impl Fn(&T) -> bool, new: impl FnOnce() -> T) -> usize {
    match v.iter().position(is) {
        Some(i) => i,
        None => {
            v.push(new());
            v.len() - 1
        }
    }
}

/// Reads and parses the file at `path`, `None` when there is none.
pub(crate) fn read_opt<T>(
    path: &Path,
    parse: impl FnOnce(&str, &Path) -> Result<T, RunDirError>,
) -> crate::Result<Option<T>> {
    if !path.exists() {
        return Ok(None);
    }
    parse(&crate::read_text(path)?, path).map(Some)
}
