//! Which column of a measured target file becomes the target of which model output.
//!
//! The rule cannot pick the wrong actuator's response silently: by name when the file names
//! every output (case-insensitive, surrounding blanks ignored); by order only when no column
//! names any output and the counts agree; anything else (some outputs named and some not, a
//! name given twice, a count mismatch) is bad input naming the columns and the outputs.

use rigloop_rundir::TargetChannels;

/// Why the file's columns cannot be matched to the model's outputs: one sentence.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct MappingError(pub String);

fn quoted(names: &[&str]) -> String {
    names.iter().map(|n| format!("'{n}'")).collect::<Vec<_>>().join(", ")
}

/// The file column (index into `columns`) for each of `outputs`, and how it was chosen.
/// `file` names the file in errors.
pub fn map_channels(
    outputs: &[&str],
    columns: &[&str],
    file: &str,
) -> Result<(Vec<usize>, TargetChannels), MappingError> {
    let same = |a: &str, b: &str| a.trim().eq_ignore_ascii_case(b.trim());
    let describe = || format!("its columns are {} and the model's outputs are {}", quoted(columns), quoted(outputs));
    let mut by_name = Vec::with_capacity(outputs.len());
    let mut unnamed = Vec::new();
    for o in outputs {
        let hits: Vec<usize> = (0..columns.len()).filter(|&c| same(columns[c], o)).collect();
        match hits.as_slice() {
            [] => unnamed.push(*o),
            [c] => by_name.push(*c),
            _ => {
                return Err(MappingError(format!(
                    "{file}: {} columns are named '{o}', so the target of output '{o}' is ambiguous ({})",
                    hits.len(),
                    describe()
                )))
            }
        }
    }
    let (order, mapped_by) = if unnamed.is_empty() {
        (by_name, "name")
    } else if unnamed.len() == outputs.len() {
        if columns.len() != outputs.len() {
            return Err(MappingError(format!(
                "{file}: holds {} channels for {} model outputs and no column names an output, so they cannot be matched by order ({})",
                columns.len(),
                outputs.len(),
                describe()
            )));
        }
        ((0..outputs.len()).collect(), "order")
    } else {
        return Err(MappingError(format!(
            "{file}: no column is named {} while others match outputs by name; rename the columns so every output is named, or none is ({})",
            quoted(&unnamed),
            describe()
        )));
    };
    let unused: Vec<String> =
        (0..columns.len()).filter(|c| !order.contains(c)).map(|c| columns[c].trim().to_string()).collect();
    let map = TargetChannels {
        mapped_by: mapped_by.to_string(),
        columns: order.iter().map(|&c| columns[c].trim().to_string()).collect(),
        unused,
    };
    Ok((order, map))
}

/// One line saying which column feeds which output (printed before a campaign runs).
pub fn describe_mapping(file: &str, outputs: &[&str], map: &TargetChannels) -> String {
    let pairs: Vec<String> = outputs.iter().zip(&map.columns).map(|(o, c)| format!("{o} <- '{c}'")).collect();
    let mut line = format!("{file}: target channels by {}: {}", map.mapped_by, pairs.join(", "));
    if !map.unused.is_empty() {
        line += &format!(" (columns not used: {})", map.unused.join(", "));
    }
    line
}

/// Refuses a file channel whose unit is given and is not the rig channel's: a target in `mm`
/// matched to an output in `m` would be replicated a thousand times too large. Units compare
/// exactly after trimming (`N` and `kN` differ); an empty unit on either side is not checked.
pub fn check_unit(
    file: &str,
    column: &rigloop_formats::ChannelInfo,
    channel: &str,
    unit: &str,
) -> Result<(), MappingError> {
    let got = column.unit.trim();
    if got.is_empty() || unit.trim().is_empty() || got == unit.trim() {
        return Ok(());
    }
    Err(MappingError(format!(
        "{file}: channel '{}' is in {got}, but the rig's channel '{channel}' is in {}; convert the file to {} (rigloop does not convert units)",
        column.name.trim(),
        unit.trim(),
        unit.trim()
    )))
}

/// Samples `range` of a file's columns `order` (one column per rig channel, in the rig's order),
/// interleaved as the campaign holds them; a non-finite sample is refused naming the file, the
/// column and the sample.
pub fn interleave(
    th: &rigloop_formats::TimeHistory,
    order: &[usize],
    range: std::ops::Range<usize>,
    file: &str,
) -> Result<Vec<f64>, MappingError> {
    let mut out = Vec::with_capacity(range.len() * order.len());
    for i in range {
        for &c in order {
            let v = th.data[c][i];
            if !v.is_finite() {
                return Err(MappingError(format!(
                    "{file}: channel '{}' sample {i} is not a finite number",
                    th.channels[c].name
                )));
            }
            out.push(v);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_output_named_maps_by_name_in_any_order() {
        let (order, map) = map_channels(&["z", "zu"], &["ZU", " z "], "t.csv").unwrap();
        assert_eq!(order, vec![1, 0]);
        assert_eq!(map.mapped_by, "name");
        assert_eq!(map.columns, vec!["z", "ZU"]);
        // Extra columns are allowed and listed.
        let (order, map) = map_channels(&["z"], &["speed", "z"], "t.csv").unwrap();
        assert_eq!((order, map.unused), (vec![1], vec!["speed".to_string()]));
    }

    #[test]
    fn no_output_named_maps_by_order_only_when_counts_agree() {
        let (order, map) = map_channels(&["z", "zu"], &["a", "b"], "t.csv").unwrap();
        assert_eq!((order, map.mapped_by.as_str()), (vec![0, 1], "order"));
        let e = map_channels(&["z", "zu"], &["a", "b", "c"], "t.csv").unwrap_err().0;
        assert!(e.contains("t.csv") && e.contains("3 channels for 2") && e.contains("'a', 'b', 'c'"), "{e}");
    }

    #[test]
    fn a_partial_match_is_refused_naming_columns_and_outputs() {
        // The case: one column names another output, one names none.
        let e = map_channels(&["z", "zu"], &["zu", "z_body"], "road.csv").unwrap_err().0;
        assert!(e.starts_with("road.csv: no column is named 'z'"), "{e}");
        assert!(e.contains("'zu', 'z_body'") && e.contains("outputs are 'z', 'zu'"), "{e}");
    }

    #[test]
    fn a_name_given_twice_is_ambiguous() {
        let e = map_channels(&["z"], &["z", "Z"], "t.csv").unwrap_err().0;
        assert!(e.contains("2 columns are named 'z'"), "{e}");
    }
}
