//! A series from one column of a CSV file: a header row naming the columns, then one row
//! per frame. Read by the `csv` crate, so fields may be quoted (a header name holding a
//! comma, a quoted number), lines may end in CRLF, and `#` comment lines and blank lines are
//! skipped; spaces around a field are trimmed. Every value is within [`VALUE`]'s range (the
//! one check every CSV source, sway or path, gets). Every problem names the file, and the
//! line when there is one.

use std::path::Path;

use crate::csv_input::{csv_records, field, record_line};
use crate::error::InputError;
use crate::input_range::VALUE;

/// The largest series accepted (a day at 30 fps): a CSV source is a loop, not a film.
pub const MAX_ROWS: usize = 30 * 86_400;

/// Reads the numbers of column `column` (by header name) from the CSV file at `path`.
pub fn read_csv_column(path: &Path, column: &str) -> Result<Vec<f64>, InputError> {
    let text = crate::input_file::read_text(path)?;
    parse_csv_column(path, &text, column)
}

/// Parses `text` as [`read_csv_column`] does; `path` names the file in errors.
pub fn parse_csv_column(path: &Path, text: &str, column: &str) -> Result<Vec<f64>, InputError> {
    let bad = |what: String| InputError::file(path, what);
    let mut reader = csv_records(text, true);
    let header = reader
        .headers()
        .map_err(|e| bad(format!("cannot read the header row: {e}")))?;
    let names: Vec<String> = (0..header.len())
        .map(|i| field(header, i).to_owned())
        .collect();
    if names.iter().all(String::is_empty) {
        return Err(bad("empty: needs a header row and rows of numbers".into()));
    }
    let index = names.iter().position(|n| n == column).ok_or_else(|| {
        bad(format!(
            "no column `{column}` in the header (columns: {})",
            names.join(", ")
        ))
    })?;
    let mut values = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|e| bad(format!("cannot read a row: {e}")))?;
        let line = record_line(&record);
        if record.len() != names.len() {
            return Err(bad(format!(
                "line {line}: {} cells, the header has {}",
                record.len(),
                names.len()
            )));
        }
        let cell = field(&record, index);
        let value: f64 = cell
            .parse()
            .ok()
            .filter(|v: &f64| v.is_finite())
            .ok_or_else(|| {
                bad(format!(
                    "line {line}: `{cell}` in column `{column}` is not a number"
                ))
            })?;
        let value = VALUE
            .check(value)
            .map_err(|what| bad(format!("line {line}, column `{column}`: {what}")))?;
        if values.len() == MAX_ROWS {
            return Err(bad(format!(
                "more than {MAX_ROWS} rows; a CSV sway is a loop of at most a day"
            )));
        }
        values.push(value);
    }
    if values.is_empty() {
        return Err(bad("no rows after the header".into()));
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
    fn quoted_fields_and_crlf_lines_are_read() {
        // A header name holding a comma and a quote, quoted numbers, CRLF line ends, a
        // comment and a blank line between rows: the column is found by its whole name and
        // the line numbers in messages still count every line; a quote after a space still
        // quotes.
        let text = "# recorded\r\nt,\"bend, \"\"deg\"\"\",note\r\n0,\"1.5\",\"a, b\"\r\n\r\n\
                    0.033, -2 ,plain\r\n0.067,\"3e-1\",\"\"\r\n0.1, \"4\" ,x\r\n";
        let v = parse_csv_column(Path::new("s.csv"), text, "bend, \"deg\"").unwrap();
        assert_eq!(v, vec![1.5, -2.0, 0.3, 4.0]);
        let bad = "t,x\r\n0,1\r\n1,\"oops\"\r\n";
        let err = parse_csv_column(Path::new("s.csv"), bad, "x").unwrap_err();
        assert!(
            err.to_string().contains("line 3: `oops` in column `x`"),
            "{err}"
        );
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
