//! A series from one column of a CSV file: a header row naming the columns, then one row
//! per frame. Kept small on purpose: plain comma-separated numbers, optional quotes around
//! header names, `#` comment lines and blank lines skipped. Every value is within
//! [`VALUE`]'s range (the one check every CSV source, sway or path, gets). Every problem
//! names the file, and the line when there is one.

use std::path::Path;

use crate::error::InputError;
use crate::input_range::VALUE;

/// The largest series accepted (a day at 30 fps): a CSV source is a loop, not a film.
pub const MAX_ROWS: usize = 30 * 86_400;

/// Reads the numbers of column `column` (by header name) from the CSV file at `path`.
pub fn read_csv_column(path: &Path, column: &str) -> Result<Vec<f64>, InputError> {
    let text = crate::input_file::read_text(path)?;
    parse_csv_column(path, &text, column)
}

fn unquote(cell: &str) -> &str {
    let c = cell.trim();
    c.strip_prefix('"')
        .and_then(|c| c.strip_suffix('"'))
        .unwrap_or(c)
}

/// Parses `text` as [`read_csv_column`] does; `path` names the file in errors.
pub fn parse_csv_column(path: &Path, text: &str, column: &str) -> Result<Vec<f64>, InputError> {
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let (_, header) = lines
        .next()
        .ok_or_else(|| InputError::file(path, "empty: needs a header row and rows of numbers"))?;
    let names: Vec<&str> = header.split(',').map(unquote).collect();
    let index = names.iter().position(|n| *n == column).ok_or_else(|| {
        InputError::file(
            path,
            format!(
                "no column `{column}` in the header (columns: {})",
                names.join(", ")
            ),
        )
    })?;
    let mut values = Vec::new();
    for (line, row) in lines {
        let cells: Vec<&str> = row.split(',').collect();
        if cells.len() != names.len() {
            return Err(InputError::file(
                path,
                format!(
                    "line {line}: {} cells, the header has {}",
                    cells.len(),
                    names.len()
                ),
            ));
        }
        let cell = unquote(cells[index]);
        let value: f64 = cell
            .parse()
            .ok()
            .filter(|v: &f64| v.is_finite())
            .ok_or_else(|| {
                InputError::file(
                    path,
                    format!("line {line}: `{cell}` in column `{column}` is not a number"),
                )
            })?;
        let value = VALUE.check(value).map_err(|what| {
            InputError::file(path, format!("line {line}, column `{column}`: {what}"))
        })?;
        if values.len() == MAX_ROWS {
            return Err(InputError::file(
                path,
                format!("more than {MAX_ROWS} rows; a CSV sway is a loop of at most a day"),
            ));
        }
        values.push(value);
    }
    if values.is_empty() {
        return Err(InputError::file(path, "no rows after the header"));
    }
    Ok(values)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_the_named_column() {
        let text = "# a sway\n\"t\", theta_deg\n0, 1.5\n\n0.033,-2\n0.067,3e-1\n";
        let v = parse_csv_column(Path::new("s.csv"), text, "theta_deg").unwrap();
        assert_eq!(v, vec![1.5, -2.0, 0.3]);
        let t = parse_csv_column(Path::new("s.csv"), text, "t").unwrap();
        assert_eq!(t, vec![0.0, 0.033, 0.067]);
    }

    #[test]
    fn problems_name_the_file_and_line() {
        let path = Path::new("sway.csv");
        for (text, column, needle) in [
            ("", "a", "empty"),
            (
                "a,b\n1,2\n",
                "c",
                "no column `c` in the header (columns: a, b)",
            ),
            ("a,b\n1,2\n3\n", "a", "line 3: 1 cells"),
            ("a,b\n1,x\n", "b", "line 2: `x` in column `b`"),
            ("a,b\n1,nan\n", "b", "not a number"),
            (
                "a,b\n1,2\n1,9e307\n",
                "b",
                "line 3, column `b`: `9e307` is outside -1000000..=1000000",
            ),
            ("a,b\n", "a", "no rows"),
        ] {
            let err = parse_csv_column(path, text, column)
                .unwrap_err()
                .to_string();
            assert!(
                err.contains("sway.csv") && err.contains(needle),
                "{needle}: {err}"
            );
        }
    }
}
