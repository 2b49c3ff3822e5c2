//! Reading the measurement tables of `docs/*.md` and comparing them with figures a test
//! computes now, so a page cannot drift from the code (included by the tests that check
//! a page: `#[path = "support/docs_table.rs"] mod docs_table;`).

use std::path::Path;

/// A Markdown table of a page: its header cells and its rows' cells, trimmed.
#[derive(Debug)]
pub struct Table {
    /// The page it is on, for messages.
    pub page: String,
    /// The header row's cells.
    pub header: Vec<String>,
    /// Every row below the separator.
    pub rows: Vec<Vec<String>>,
    /// The first non-empty line after the table: where its provenance and tolerance are
    /// stated.
    pub note: String,
}

/// The text of `docs/NAME` in this repository.
pub fn page(name: &str) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("docs")
        .join(name);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn cells(line: &str) -> Vec<String> {
    line.trim()
        .trim_matches('|')
        .split('|')
        .map(|c| c.trim().to_string())
        .collect()
}

/// Every table of the page `name` (its `text`), in order.
pub fn tables(name: &str, text: &str) -> Vec<Table> {
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < lines.len() {
        let is_table = lines[i].trim_start().starts_with('|')
            && lines
                .get(i + 1)
                .is_some_and(|l| l.trim_start().starts_with("|-") || l.contains("| ---"));
        if !is_table {
            i += 1;
            continue;
        }
        let header = cells(lines[i]);
        let mut rows = Vec::new();
        i += 2;
        while i < lines.len() && lines[i].trim_start().starts_with('|') {
            rows.push(cells(lines[i]));
            i += 1;
        }
        let note = lines[i..]
            .iter()
            .find(|l| !l.trim().is_empty())
            .map_or(String::new(), |l| l.trim().to_string());
        out.push(Table {
            page: name.to_string(),
            header,
            rows,
            note,
        });
    }
    out
}

/// The table of `docs/NAME` whose header row is `header` (cells joined by `|`, as written
/// between the outer bars).
pub fn table(name: &str, header: &[&str]) -> Table {
    tables(name, &page(name))
        .into_iter()
        .find(|t| t.header == header)
        .unwrap_or_else(|| panic!("docs/{name} has no table with the header {header:?}"))
}

/// Every number written in `cell`, in order (`0.8031 / 20.94 (1.694)` gives three).
pub fn numbers(cell: &str) -> Vec<f64> {
    let mut out = Vec::new();
    let mut current = String::new();
    for c in cell.chars().chain(std::iter::once(' ')) {
        if c.is_ascii_digit() || c == '.' || (c == '-' && current.is_empty()) {
            current.push(c);
        } else {
            if current.chars().any(|c| c.is_ascii_digit()) {
                out.push(current.trim_end_matches('.').parse().unwrap());
            }
            current.clear();
        }
    }
    out
}

/// Compares tables with what the code gives now and gathers every difference beyond the
/// stated tolerance, so one run names all of them.
#[derive(Default)]
pub struct Check {
    failures: Vec<String>,
}

impl Check {
    /// Checks the cell in the row whose first cell is `row` and the column headed `column`:
    /// its numbers must be `want`, each within the matching `tolerance`.
    pub fn cell(&mut self, t: &Table, row: &str, column: &str, want: &[f64], tolerance: &[f64]) {
        let Some(c) = t.header.iter().position(|h| h == column) else {
            self.failures
                .push(format!("docs/{}: no column {column:?}", t.page));
            return;
        };
        let Some(r) = t.rows.iter().find(|r| r[0] == row) else {
            self.failures
                .push(format!("docs/{}: no row {row:?}", t.page));
            return;
        };
        let got = numbers(r.get(c).map_or("", |s| s.as_str()));
        let ok = got.len() == want.len()
            && got
                .iter()
                .zip(want)
                .zip(tolerance)
                .all(|((g, w), tol)| (g - w).abs() <= tol + 1e-9);
        if !ok {
            self.failures.push(format!(
                "docs/{} row {row:?}, column {column:?}: the page says {got:?}, the code gives {want:?} (tolerance {tolerance:?})",
                t.page
            ));
        }
    }

    /// Checks that the line after the table says how it is checked: `note` exactly.
    pub fn note(&mut self, t: &Table, note: &str) {
        if t.note != note {
            self.failures.push(format!(
                "docs/{}: the line after the table {:?} should read\n  {note}\nbut reads\n  {}",
                t.page, t.header, t.note
            ));
        }
    }

    /// Fails the test naming every difference found, after printing `generated` (the
    /// tables as the code gives them now, ready to paste).
    pub fn finish(self, generated: &str) {
        if !self.failures.is_empty() {
            println!("The tables as the code gives them now:\n{generated}");
            panic!(
                "{} difference(s) between docs/ and the code:\n{}",
                self.failures.len(),
                self.failures.join("\n")
            );
        }
    }
}
