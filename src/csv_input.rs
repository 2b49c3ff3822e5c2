//! CSV input in the one dialect every CSV file given to the program is read in (a sway or
//! retarget series, a scripted style curve): comma-separated, fields optionally quoted (a
//! quoted field may hold commas and doubled quotes), LF or CRLF line ends, `#` comment lines
//! and blank lines skipped, spaces around fields trimmed. The `csv` crate does the reading;
//! each reader checks the shape and range of its own rows.

/// The records of a CSV file's `text`, read in this project's dialect. Rows may have any
/// length: each reader says what it expects of a row, by line. With `headers`, the first
/// record is the header row (`Reader::headers`).
///
/// CRLF line ends become LF first: the reader's line count then matches an editor's (after
/// a CRLF it would otherwise start the next record on the line before).
pub fn csv_records(text: &str, headers: bool) -> csv::Reader<std::io::Cursor<Vec<u8>>> {
    csv::ReaderBuilder::new()
        .has_headers(headers)
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .flexible(true)
        .from_reader(std::io::Cursor::new(
            text.replace("\r\n", "\n").into_bytes(),
        ))
}

/// The line a record starts on (1-based), for messages.
pub fn record_line(record: &csv::StringRecord) -> u64 {
    record.position().map_or(0, csv::Position::line)
}

/// Field `i` of `record` without the quotes a field keeps when a space stands before its
/// opening quote (`1, "2"`: the `csv` crate reads ` "2"` as written, then trims it).
pub fn field(record: &csv::StringRecord, i: usize) -> &str {
    let f = &record[i];
    f.strip_prefix('"')
        .and_then(|f| f.strip_suffix('"'))
        .unwrap_or(f)
}
