//! TOML errors that say where: the file, the line and column, and the key path
//! (`actor[1].sway.amplitude_deg`) of the value at fault, for every TOML file the program
//! reads (scenes, shows, retargets, test patterns).
//!
//! `toml` reports a byte span; the key is found by parsing the text again into toml's
//! spanned tree (recovering past a syntax error, so a broken value still gets its key) and
//! taking the innermost key or value whose span holds the error's start.

use std::ops::Range;
use std::path::Path;

use toml::de::{DeTable, DeValue};

use crate::error::InputError;

/// The error for `err` from parsing `text` (the contents of `path`): a key error naming the
/// key path when one holds the error, else a file error; both give the line and column.
/// `what` says what kind of file it should have been ("scene TOML").
pub fn input_error(path: &Path, text: &str, err: &toml::de::Error, what: &str) -> InputError {
    let message = plain_types(err.message());
    let Some(span) = err.span() else {
        return InputError::file(path, format!("invalid {what}: {message}"));
    };
    let (line, column) = line_and_column(text, span.start);
    let at = format!("line {line}, column {column}");
    match key_path_at(text, span.start) {
        Some(key) => InputError::key(path, key, format!("{at}: {message}")),
        None => InputError::file(path, format!("invalid {what}: {at}: {message}")),
    }
}

/// The 1-based line and column (in characters) of byte `offset` of `text`.
pub fn line_and_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..floor_char_boundary(text, offset)];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

fn floor_char_boundary(text: &str, offset: usize) -> usize {
    let mut i = offset.min(text.len());
    while !text.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// The dotted key path of the innermost key or value of `text` that holds byte `offset`
/// (array elements as `[i]`, from 0), if any.
pub fn key_path_at(text: &str, offset: usize) -> Option<String> {
    let (tree, _) = DeTable::parse_recoverable(text);
    let mut spans = Vec::new();
    collect_table(tree.get_ref(), "", &mut spans);
    let innermost = |holds: &dyn Fn(&Range<usize>) -> bool| {
        spans
            .iter()
            .filter(|(_, s)| holds(s))
            .min_by_key(|(_, s)| s.len())
            .map(|(path, _)| path.clone())
    };
    // An error just past a value (a string cut off by the end of the file) belongs to it.
    innermost(&|s| s.start <= offset && offset < s.end.max(s.start + 1))
        .or_else(|| innermost(&|s| s.end == offset))
}

fn collect_table(table: &DeTable<'_>, prefix: &str, out: &mut Vec<(String, Range<usize>)>) {
    for (key, value) in table.iter() {
        let path = if prefix.is_empty() {
            key.get_ref().to_string()
        } else {
            format!("{prefix}.{}", key.get_ref())
        };
        out.push((path.clone(), key.span()));
        collect_value(value.get_ref(), value.span(), path, out);
    }
}

fn collect_value(
    value: &DeValue<'_>,
    span: Range<usize>,
    path: String,
    out: &mut Vec<(String, Range<usize>)>,
) {
    match value {
        DeValue::Table(t) => collect_table(t, &path, out),
        DeValue::Array(items) => {
            for (i, item) in items.iter().enumerate() {
                collect_value(item.get_ref(), item.span(), format!("{path}[{i}]"), out);
            }
        }
        _ => {}
    }
    out.push((path, span));
}

/// serde's Rust type names in words a scene author knows.
fn plain_types(message: &str) -> String {
    let mut m = message.to_string();
    for (rust, plain) in [
        ("expected f64", "expected a number"),
        ("expected f32", "expected a number"),
        ("expected u64", "expected a whole number"),
        ("expected u32", "expected a whole number"),
        ("expected u16", "expected a whole number"),
        ("expected u8", "expected a whole number"),
        ("expected i64", "expected a whole number"),
        ("expected i32", "expected a whole number"),
        ("expected usize", "expected a whole number"),
    ] {
        m = m.replace(rust, plain);
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(serde::Deserialize, Debug)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Sway {
        amplitude_deg: f64,
    }

    #[derive(serde::Deserialize, Debug)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Actor {
        name: String,
        sway: Option<Sway>,
    }

    #[derive(serde::Deserialize, Debug)]
    #[allow(dead_code)]
    struct Doc {
        actor: Vec<Actor>,
    }

    fn error_for(text: &str) -> String {
        let err = toml::from_str::<Doc>(text).unwrap_err();
        input_error(Path::new("s.toml"), text, &err, "scene TOML").to_string()
    }

    #[test]
    fn a_wrongly_typed_value_is_named_by_its_key_path_and_line() {
        let text = "[[actor]]\nname = \"a\"\n\n[[actor]]\nname = \"b\"\n[actor.sway]\namplitude_deg = \"fast\"\n";
        assert_eq!(
            error_for(text),
            "s.toml: key `actor[1].sway.amplitude_deg`: line 7, column 17: invalid type: string \"fast\", expected a number"
        );
        let inline = "[[actor]]\nname = \"a\"\nsway = { amplitude_deg = \"fast\" }\n";
        assert!(error_for(inline).contains("key `actor[0].sway.amplitude_deg`: line 3"));
    }

    #[test]
    fn unknown_keys_and_syntax_errors_are_named_too() {
        let unknown = "[[actor]]\nname = \"a\"\nspeed = 3\n";
        assert!(
            error_for(unknown)
                .contains("key `actor[0].speed`: line 3, column 1: unknown field `speed`")
        );
        // A syntax error: the recovering parse still finds the key.
        let unquoted = "[[actor]]\nname = \"a\"\n[actor.sway]\namplitude_deg = fast\n";
        let e = error_for(unquoted);
        assert!(
            e.contains("key `actor[0].sway.amplitude_deg`: line 4, column 17"),
            "{e}"
        );
        let cut_off = "[[actor]]\nname = \"a";
        let e = error_for(cut_off);
        assert!(e.contains("key `actor[0].name`: line 2"), "{e}");
    }

    #[test]
    fn lines_and_columns_count_characters_from_one() {
        assert_eq!(line_and_column("ab\ncdé\nf", 0), (1, 1));
        assert_eq!(line_and_column("ab\ncdé\nf", 4), (2, 2));
        assert_eq!(line_and_column("ab\ncdé\nf", 8), (3, 1));
    }
}
