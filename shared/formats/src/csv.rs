//! CSV time histories: the text format for exchanging targets, drives and responses with
//! spreadsheets and scripts.
//!
//! Layout: a header row of channel names, optionally `name [unit]`; an optional first column
//! named `time`, `t` or `time_s` (any case) from which the sample interval is taken; then one row
//! per sample. Without a time column the sample interval must be given by the caller
//! (`rigloop convert --dt`). Cells may be double-quoted (`""` escapes a quote), so names can
//! hold commas. Every error names the file, the line and, for one cell, the column.

use std::path::Path;

use crate::timehistory::{write_atomic, ChannelInfo, FormatError, TimeHistory, TimeType};

/// Header names (compared case-insensitively) that mark the first column as time.
pub const TIME_COLUMN_NAMES: [&str; 3] = ["time", "t", "time_s"];

/// How far, as a fraction of the sample interval, a time-column value may sit from its place on
/// the uniform grid (times printed with few digits are still accepted).
pub const TIME_TOLERANCE: f64 = 0.01;

/// Reads a CSV time history; `dt` is the sample interval to use when there is no time column.
pub fn read_csv(path: &Path, dt: Option<f64>) -> Result<TimeHistory, FormatError> {
    let name = path.display().to_string();
    let bytes = crate::timehistory::read_input(path)?;
    let text = match std::str::from_utf8(&bytes) {
        Ok(t) => t,
        Err(e) => {
            let at = e.valid_up_to();
            let line = bytes[..at].iter().filter(|&&b| b == b'\n').count() + 1;
            return Err(FormatError::Line {
                file: name,
                line,
                column: None,
                message: format!("byte {at} is not UTF-8 text"),
            });
        }
    };
    parse_csv(text, &name, dt)
}

/// Splits one CSV line into trimmed cells, honouring double quotes.
fn split_cells(line: &str) -> Result<Vec<String>, String> {
    let mut cells = Vec::new();
    let mut cur = String::new();
    let mut chars = line.chars().peekable();
    let mut in_quotes = false;
    let mut quoted = false;
    while let Some(ch) = chars.next() {
        if in_quotes {
            if ch == '"' {
                if chars.peek() == Some(&'"') {
                    chars.next();
                    cur.push('"');
                } else {
                    in_quotes = false;
                }
            } else {
                cur.push(ch);
            }
        } else if ch == '"' && cur.trim().is_empty() && !quoted {
            cur.clear();
            in_quotes = true;
            quoted = true;
        } else if ch == ',' {
            cells.push(if quoted { std::mem::take(&mut cur) } else { cur.trim().to_string() });
            cur.clear();
            quoted = false;
        } else if quoted && !ch.is_whitespace() {
            return Err("text follows a closing quote".to_string());
        } else if !quoted {
            cur.push(ch);
        }
    }
    if in_quotes {
        return Err("a quoted cell is not closed".to_string());
    }
    cells.push(if quoted { cur } else { cur.trim().to_string() });
    Ok(cells)
}

/// Splits `name [unit]` into name and unit.
fn split_unit(cell: &str) -> (String, String) {
    let t = cell.trim();
    if let (Some(open), true) = (t.rfind('['), t.ends_with(']')) {
        let name = t[..open].trim();
        if !name.is_empty() {
            return (name.to_string(), t[open + 1..t.len() - 1].trim().to_string());
        }
    }
    (t.to_string(), String::new())
}

/// Parses CSV text; `name` names the file in errors, `dt` is the sample interval to use when
/// there is no time column (with a time column, the column's spacing is used).
pub fn parse_csv(text: &str, name: &str, dt: Option<f64>) -> Result<TimeHistory, FormatError> {
    let file = name;
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let line_err = |line: usize, column: Option<usize>, message: String| FormatError::Line {
        file: file.to_string(),
        line,
        column,
        message,
    };
    let mut lines = text
        .split('\n')
        .map(|l| l.strip_suffix('\r').unwrap_or(l))
        .enumerate()
        .map(|(i, l)| (i + 1, l))
        .filter(|(_, l)| !l.trim().is_empty());

    let (header_line, header) =
        lines.next().ok_or_else(|| FormatError::invalid(file, "the file is empty: no header row"))?;
    let header = split_cells(header).map_err(|m| line_err(header_line, None, m))?;
    let mut names = Vec::with_capacity(header.len());
    for (i, cell) in header.iter().enumerate() {
        let (n, u) = split_unit(cell);
        if n.is_empty() {
            return Err(line_err(
                header_line,
                Some(i + 1),
                "the header cell is empty; every column needs a name".to_string(),
            ));
        }
        names.push(ChannelInfo { name: n, unit: u });
    }
    let has_time = names.first().is_some_and(|c| TIME_COLUMN_NAMES.iter().any(|t| c.name.eq_ignore_ascii_case(t)));
    let channels: Vec<ChannelInfo> = names.into_iter().skip(usize::from(has_time)).collect();
    if channels.is_empty() {
        return Err(line_err(header_line, None, "the header names no data channels".to_string()));
    }
    let width = header.len();

    let mut data: Vec<Vec<f64>> = vec![Vec::new(); channels.len()];
    let mut times: Vec<(usize, f64)> = Vec::new();
    for (line, row) in lines {
        let cells = split_cells(row).map_err(|m| line_err(line, None, m))?;
        if cells.len() != width {
            return Err(line_err(line, None, format!("the row has {} cells but the header has {width}", cells.len())));
        }
        for (i, cell) in cells.iter().enumerate() {
            let v: f64 =
                cell.trim().parse().map_err(|_| {
                    let hint = if cell.contains(';') || cell.contains('\t') {
                        " (the file looks separated by semicolons or tabs; rigloop reads comma-separated CSV with '.' as the decimal point)"
                    } else {
                        ""
                    };
                    line_err(line, Some(i + 1), format!("{cell:?} is not a number{hint}"))
                })?;
            if !v.is_finite() {
                return Err(line_err(line, Some(i + 1), format!("{cell:?} is not a finite number")));
            }
            if has_time && i == 0 {
                times.push((line, v));
            } else if let Some(ch) = data.get_mut(i - usize::from(has_time)) {
                ch.push(v);
            }
        }
    }
    let n = data.first().map_or(0, Vec::len);
    if n == 0 {
        return Err(FormatError::invalid(file, "the file has a header row but no data rows"));
    }

    let dt = if has_time && n >= 2 {
        time_step(file, &times)?
    } else {
        match dt {
            Some(d) if d.is_finite() && d > 0.0 => d,
            Some(d) => {
                return Err(FormatError::invalid(
                    file,
                    format!("the given sample interval {d} is not a positive finite number"),
                ))
            }
            None if has_time => {
                return Err(FormatError::invalid(
                    file,
                    "one row of time cannot give the sample interval, and none was given (--dt)",
                ))
            }
            None => {
                return Err(FormatError::invalid(
                    file,
                    "there is no time column, so the sample interval must be given (--dt)",
                ))
            }
        }
    };
    Ok(TimeHistory { dt, channels, data, time_type: TimeType::Response })
}

/// The sample interval of a time column, checking uniform spacing within [`TIME_TOLERANCE`].
fn time_step(file: &str, times: &[(usize, f64)]) -> Result<f64, FormatError> {
    let (Some(&(_, t0)), Some(&(last_line, t_last))) = (times.first(), times.last()) else {
        return Err(FormatError::invalid(file, "the time column is empty"));
    };
    let steps = (times.len() - 1) as f64;
    let dt = (t_last - t0) / steps;
    if !(dt.is_finite() && dt > 0.0) {
        return Err(FormatError::Line {
            file: file.to_string(),
            line: last_line,
            column: Some(1),
            message: format!("the time column runs from {t0} to {t_last}, which gives no positive sample interval"),
        });
    }
    for (i, &(line, t)) in times.iter().enumerate() {
        let expected = t0 + i as f64 * dt;
        if (t - expected).abs() > TIME_TOLERANCE * dt {
            return Err(FormatError::Line {
                file: file.to_string(),
                line,
                column: Some(1),
                message: format!(
                    "time {t} is not uniformly spaced: the sample interval {dt} puts this row at {expected}"
                ),
            });
        }
    }
    Ok(dt)
}

fn quote(cell: &str) -> String {
    if cell.contains([',', '"']) || cell.trim() != cell {
        format!("\"{}\"", cell.replace('"', "\"\""))
    } else {
        cell.to_string()
    }
}

/// Encodes `th` as CSV text: a `time` column, then one column per channel (`name [unit]`),
/// every number in Rust's shortest round-trip form. `file` names the file in errors.
pub fn encode_csv(th: &TimeHistory, file: &str) -> Result<String, FormatError> {
    th.validate(file)?;
    let mut out = String::from("time");
    for (c, info) in th.channels.iter().enumerate() {
        if info.name.contains(['\n', '\r']) || info.unit.contains(['\n', '\r', '[', ']']) {
            return Err(FormatError::invalid(
                file,
                format!("channel {} name or unit holds a line break or bracket", c + 1),
            ));
        }
        if info.name.trim().is_empty() {
            return Err(FormatError::invalid(file, format!("channel {} has an empty name", c + 1)));
        }
        out.push(',');
        if info.unit.is_empty() {
            out.push_str(&quote(&info.name));
        } else {
            out.push_str(&quote(&format!("{} [{}]", info.name, info.unit)));
        }
    }
    out.push('\n');
    for i in 0..th.samples() {
        out.push_str(&format!("{}", i as f64 * th.dt));
        for ch in &th.data {
            out.push_str(&format!(",{}", ch.get(i).copied().unwrap_or(0.0)));
        }
        out.push('\n');
    }
    Ok(out)
}

/// Writes `th` as CSV at `path` (see [`encode_csv`]), atomically (temporary file, then rename).
pub fn write_csv(path: &Path, th: &TimeHistory) -> Result<(), FormatError> {
    let name = path.display().to_string();
    let text = encode_csv(th, &name)?;
    write_atomic(path, text.as_bytes())
}
