//! Delimited text: comma, tab, semicolon or whitespace (detected from the first data line), an
//! optional header (detected: a first line with a non-numeric field, or the `#timestamp [ns],…`
//! comment of EuRoC / TUM-VI files, whose channels and units come from its column names), `#`
//! comment lines and blank lines skipped, columns chosen by name or 0-based index, time stamps
//! checked by [`crate::time`].

use std::io::{BufRead, BufReader, Read};

use crate::header::{self, Field};
use crate::stream::Rows;
use crate::time::Verdict;
use crate::{IoError, Options};

#[derive(Debug, Clone, Copy, PartialEq)]
enum Delimiter {
    Char(char),
    Whitespace,
}

fn split(line: &str, delimiter: Delimiter) -> Vec<&str> {
    fn unquote(s: &str) -> &str {
        s.trim().trim_matches('"')
    }
    match delimiter {
        Delimiter::Char(c) => line.split(c).map(unquote).collect(),
        Delimiter::Whitespace => line.split_whitespace().map(unquote).collect(),
    }
}

fn detect_delimiter(line: &str) -> Delimiter {
    ['\t', ',', ';']
        .into_iter()
        .find(|c| line.contains(*c))
        .map_or(Delimiter::Whitespace, Delimiter::Char)
}

/// The time column: where it is, its unit, and the check of its stamps.
struct TimeColumn {
    column: usize,
    /// Units of the stamps per second (1e9 for EuRoC's nanoseconds): a division, so that
    /// a whole number of units is the correctly rounded number of seconds.
    per_second: f64,
    /// The first stamp of an integer column in a unit other than seconds: later stamps are
    /// taken relative to it in integer arithmetic, since a 19-digit nanosecond stamp has no
    /// exact f64 (its steps would carry errors of 256 ns).
    origin: Option<i64>,
    verdict: Verdict,
}

/// A time field as read, before the origin of an integer column is known.
#[derive(Debug, Clone, Copy)]
enum Stamp {
    /// A whole number of units other than seconds.
    Integer(i64),
    /// Seconds or a fraction of a unit.
    Real(f64),
}

impl TimeColumn {
    /// The field's value, independent of the other lines (parsed off the reading thread).
    fn parse(per_second: f64, raw: &str) -> Option<Stamp> {
        if per_second != 1.0
            && let Ok(stamp) = raw.parse::<i64>()
        {
            return Some(Stamp::Integer(stamp));
        }
        raw.parse::<f64>().ok().map(Stamp::Real)
    }

    /// Seconds of a stamp; the first integer stamp sets the origin.
    fn seconds(&mut self, stamp: Stamp) -> Option<f64> {
        match stamp {
            Stamp::Integer(stamp) => {
                let origin = *self.origin.get_or_insert(stamp);
                Some(stamp.checked_sub(origin)? as f64 / self.per_second)
            }
            Stamp::Real(t) => Some(t / self.per_second),
        }
    }
}

/// Bytes read per block: the block is read and cut at its last line end on the caller's
/// thread, its lines split and parsed on all cores (a 1 GB six-column CSV took 4 s of one core
/// line by line), and the rows then served, with their time checks, in order.
const BLOCK_BYTES: usize = 1 << 24;

/// The parsed rows of one part of a block; a line that does not parse ends it with its error,
/// returned when the rows before it have been served (the error a line-by-line read gives).
#[derive(Default)]
struct Batch {
    /// Row-major values, one per selected column.
    values: Vec<f64>,
    stamps: Vec<Stamp>,
    /// Each row's line number.
    lines: Vec<u64>,
    error: Option<IoError>,
    /// Lines of the part (data, comment and blank).
    line_count: u64,
    next: usize,
}

/// How a line is split and which fields are read: shared by the parsing threads.
struct Layout<'a> {
    delimiter: Delimiter,
    columns: &'a [usize],
    /// The time column and its units per second.
    time: Option<(usize, f64)>,
    path: &'a str,
}

impl Layout<'_> {
    /// Parses the whole lines of `part`, the first numbered `first_line` (local numbers when
    /// the part's place is not known yet; see [`Layout::parse_parallel`]).
    fn parse(&self, part: &[u8], first_line: u64) -> Batch {
        let mut batch = Batch::default();
        let text = match std::str::from_utf8(part) {
            Ok(text) => text,
            Err(e) => {
                batch.error = Some(IoError::Read {
                    path: self.path.to_string(),
                    cause: std::io::Error::new(std::io::ErrorKind::InvalidData, e),
                });
                return batch;
            }
        };
        for (i, line) in text.split_terminator('\n').enumerate() {
            let line_number = first_line + i as u64;
            batch.line_count += 1;
            let line = line.strip_suffix('\r').unwrap_or(line);
            let trimmed = line.trim();
            if trimmed.is_empty() || trimmed.starts_with('#') {
                continue;
            }
            if let Err(e) = self.parse_line(line_number, line, &mut batch) {
                batch.error = Some(e);
                break;
            }
            batch.lines.push(line_number);
        }
        batch
    }

    fn parse_line(&self, line_number: u64, text: &str, batch: &mut Batch) -> Result<(), IoError> {
        let fields = split(text, self.delimiter);
        let field = |i: usize| -> Result<&str, IoError> {
            fields.get(i).copied().ok_or(IoError::MissingField {
                line: line_number,
                fields: fields.len(),
                column: i,
            })
        };
        let not_a_number = |i: usize, raw: &str| IoError::NotANumber {
            line: line_number,
            column: i,
            text: raw.to_string(),
        };
        let start = batch.values.len();
        let parsed = (|| {
            for &c in self.columns {
                let raw = field(c)?;
                batch
                    .values
                    .push(raw.parse::<f64>().map_err(|_| not_a_number(c, raw))?);
            }
            if let Some((column, per_second)) = self.time {
                let raw = field(column)?;
                let stamp =
                    TimeColumn::parse(per_second, raw).ok_or_else(|| not_a_number(column, raw))?;
                batch.stamps.push(stamp);
            }
            Ok(())
        })();
        if parsed.is_err() {
            batch.values.truncate(start);
        }
        parsed
    }

    /// [`Layout::parse`] of `block` (whole lines, the first numbered `first_line`) cut at line
    /// ends into one part per core; each part numbers its lines from 0 and the numbers are
    /// shifted by the lines of the parts before it when the parts are joined in order.
    fn parse_parallel(&self, block: &[u8], first_line: u64) -> Batch {
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
        if threads < 2 || block.len() < 1 << 16 {
            return self.parse(block, first_line);
        }
        let mut parts = Vec::with_capacity(threads);
        let mut rest = block;
        for t in (1..=threads).rev() {
            let target = rest.len() / t;
            let cut = match rest[target..].iter().position(|&b| b == b'\n') {
                Some(i) if t > 1 => target + i + 1,
                _ => rest.len(),
            };
            parts.push(&rest[..cut]);
            rest = &rest[cut..];
        }
        let batches: Vec<Batch> = std::thread::scope(|scope| {
            let handles: Vec<_> = parts
                .iter()
                .map(|part| scope.spawn(move || self.parse(part, 0)))
                .collect();
            handles
                .into_iter()
                .map(|h| {
                    h.join()
                        .unwrap_or_else(|panic| std::panic::resume_unwind(panic))
                })
                .collect()
        });
        let mut joined = Batch::default();
        let mut base = first_line;
        for mut part in batches {
            joined.values.append(&mut part.values);
            joined.stamps.append(&mut part.stamps);
            joined.lines.extend(part.lines.iter().map(|l| l + base));
            joined.line_count += part.line_count;
            if let Some(error) = part.error {
                joined.error = Some(shift_line(error, base));
                break;
            }
            base += part.line_count;
        }
        joined
    }
}

/// `error` with its line number moved by `base` lines.
fn shift_line(error: IoError, base: u64) -> IoError {
    match error {
        IoError::MissingField {
            line,
            fields,
            column,
        } => IoError::MissingField {
            line: line + base,
            fields,
            column,
        },
        IoError::NotANumber { line, column, text } => IoError::NotANumber {
            line: line + base,
            column,
            text,
        },
        other => other,
    }
}

/// A text reader positioned after the header, with resolved columns.
pub(crate) struct TextReader {
    reader: BufReader<Box<dyn Read>>,
    /// The start of a line the last block cut off (its first line when nothing was read yet).
    carry: Vec<u8>,
    delimiter: Delimiter,
    columns: Vec<usize>,
    names: Vec<String>,
    units: Vec<Option<String>>,
    time: Option<TimeColumn>,
    /// Lines read before `carry`.
    line: u64,
    path: String,
    batch: Batch,
    /// No data line is left to read (the batch may still hold rows).
    exhausted: bool,
}

fn resolve(
    spec: &str,
    header: Option<&[Field]>,
    count: usize,
    what: &'static str,
) -> Result<usize, IoError> {
    let named = |f: &Field| f.name == spec || f.written == spec;
    if let Some(i) = header.and_then(|fields| fields.iter().position(named)) {
        return Ok(i);
    }
    match spec.parse::<usize>() {
        Ok(i) if i < count => Ok(i),
        _ => {
            let available = match header {
                Some(fields) => {
                    let names: Vec<&str> = fields.iter().map(|f| f.name.as_str()).collect();
                    names.join(", ")
                }
                None => format!("indices 0..{}", count - 1),
            };
            Err(IoError::UnknownColumn {
                what,
                spec: spec.to_string(),
                available,
            })
        }
    }
}

/// The first data line, and the comment line just before it.
struct Start {
    line_number: u64,
    first: String,
    comment: Option<String>,
}

fn start(reader: &mut impl BufRead, path: &str) -> Result<Start, IoError> {
    let mut line_number = 0u64;
    let mut comment = None;
    loop {
        let mut text = String::new();
        match reader.read_line(&mut text) {
            Ok(0) => {
                return Err(IoError::NoSamples {
                    name: path.to_string(),
                });
            }
            Err(cause) => {
                return Err(IoError::Read {
                    path: path.to_string(),
                    cause,
                });
            }
            Ok(_) => {
                if text.ends_with('\n') {
                    text.pop();
                    if text.ends_with('\r') {
                        text.pop();
                    }
                }
                line_number += 1;
                let trimmed = text.trim();
                if trimmed.starts_with('#') {
                    comment = Some(trimmed.to_string());
                } else if !trimmed.is_empty() {
                    return Ok(Start {
                        line_number,
                        first: text,
                        comment,
                    });
                }
            }
        }
    }
}

impl TextReader {
    pub(crate) fn open(reader: Box<dyn Read>, path: &str, args: &Options) -> Result<Self, IoError> {
        let mut reader = BufReader::with_capacity(1 << 20, reader);
        let Start {
            line_number,
            first,
            comment,
        } = start(&mut reader, path)?;
        let delimiter = detect_delimiter(&first);
        let fields: Vec<String> = split(&first, delimiter)
            .into_iter()
            .map(String::from)
            .collect();
        let euroc = comment.filter(|c| header::is_euroc_header(c));
        let is_header = euroc.is_none()
            && fields
                .iter()
                .any(|f| !f.is_empty() && f.parse::<f64>().is_err());
        let parsed: Option<Vec<Field>> = match &euroc {
            Some(line) => Some(
                split(line, delimiter)
                    .into_iter()
                    .map(header::parse_field)
                    .collect(),
            ),
            None => is_header.then(|| {
                fields
                    .iter()
                    .map(|f| Field {
                        name: f.clone(),
                        written: f.clone(),
                        unit: None,
                    })
                    .collect()
            }),
        };
        let header = parsed.as_deref();
        let count = fields.len();
        let time_column = match args.time_column.as_deref() {
            Some(spec) => Some(resolve(spec, header, count, "time column")?),
            // A EuRoC file says which column holds the stamps.
            None if euroc.is_some() => Some(0),
            None => None,
        };
        let columns: Vec<usize> = if args.all_columns {
            (0..count).filter(|&i| Some(i) != time_column).collect()
        } else if args.columns.is_empty() {
            let numeric_first = |i: usize| is_header || fields[i].parse::<f64>().is_ok();
            let default = (0..count)
                .find(|&i| Some(i) != time_column && numeric_first(i))
                .ok_or_else(|| IoError::NoDataColumn {
                    path: path.to_string(),
                })?;
            vec![default]
        } else {
            args.columns
                .iter()
                .map(|spec| resolve(spec, header, count, "column"))
                .collect::<Result<_, _>>()?
        };
        if columns.is_empty() {
            return Err(IoError::NoDataColumn {
                path: path.to_string(),
            });
        }
        let field = |i: usize| header.and_then(|h| h.get(i));
        let names = columns
            .iter()
            .map(|&i| field(i).map_or(format!("column {i}"), |f| f.name.clone()))
            .collect();
        let units = columns
            .iter()
            .map(|&i| field(i).and_then(|f| f.unit.clone()))
            .collect();
        let time = match time_column {
            Some(column) => {
                let per_second = match field(column).and_then(|f| f.unit.as_deref()) {
                    Some(unit) => header::per_second(unit).ok_or_else(|| IoError::TimeUnit {
                        unit: unit.to_string(),
                    })?,
                    None => 1.0,
                };
                Some(TimeColumn {
                    column,
                    per_second,
                    origin: None,
                    verdict: Verdict::new("line", args.allow_gaps),
                })
            }
            None => None,
        };
        let (carry, line) = if is_header {
            (Vec::new(), line_number)
        } else {
            (format!("{first}\n").into_bytes(), line_number - 1)
        };
        Ok(Self {
            reader,
            carry,
            delimiter,
            columns,
            names,
            units,
            time,
            line,
            path: path.to_string(),
            batch: Batch::default(),
            exhausted: false,
        })
    }

    pub(crate) fn channel_names(&self) -> &[String] {
        &self.names
    }

    /// The units the header gives the selected channels.
    pub(crate) fn channel_units(&self) -> &[Option<String>] {
        &self.units
    }

    /// Reads the next block (whole lines) and parses it (an empty batch at the end).
    fn refill(&mut self) -> Result<(), IoError> {
        let mut block = std::mem::take(&mut self.carry);
        // Until the block ends a line: one line longer than a block reads on.
        loop {
            let want = BLOCK_BYTES.saturating_sub(block.len()).max(1 << 16) as u64;
            let read = (&mut self.reader)
                .take(want)
                .read_to_end(&mut block)
                .map_err(|cause| IoError::Read {
                    path: self.path.clone(),
                    cause,
                })?;
            if (read as u64) < want {
                self.exhausted = true;
                break;
            }
            if let Some(end) = block.iter().rposition(|&b| b == b'\n') {
                self.carry = block.split_off(end + 1);
                break;
            }
        }
        let layout = Layout {
            delimiter: self.delimiter,
            columns: &self.columns,
            time: self.time.as_ref().map(|t| (t.column, t.per_second)),
            path: &self.path,
        };
        self.batch = layout.parse_parallel(&block, self.line + 1);
        self.line += self.batch.line_count;
        Ok(())
    }

    /// Parses the next data row into `values` (one per selected column); false at the end.
    fn next_row(&mut self, values: &mut Vec<f64>) -> Result<bool, IoError> {
        while self.batch.next == self.batch.lines.len() {
            if let Some(e) = self.batch.error.take() {
                return Err(e);
            }
            if self.exhausted {
                if let Some(time) = &mut self.time {
                    time.verdict.finish()?;
                }
                return Ok(false);
            }
            self.refill()?;
        }
        let row = self.batch.next;
        self.batch.next += 1;
        let width = self.columns.len();
        values.clear();
        values.extend_from_slice(&self.batch.values[row * width..(row + 1) * width]);
        if let Some(time) = &mut self.time {
            let (line_number, stamp) = (self.batch.lines[row], self.batch.stamps[row]);
            // Only an integer stamp whose offset from the first overflows i64 fails here.
            let t = time.seconds(stamp).ok_or_else(|| IoError::NotANumber {
                line: line_number,
                column: time.column,
                text: match stamp {
                    Stamp::Integer(i) => i.to_string(),
                    Stamp::Real(t) => t.to_string(),
                },
            })?;
            time.verdict.check.observe(t, line_number)?;
        }
        Ok(true)
    }
}

impl Rows for TextReader {
    fn channels(&self) -> usize {
        self.columns.len()
    }

    fn next_row(&mut self, row: &mut Vec<f64>) -> Result<bool, IoError> {
        TextReader::next_row(self, row)
    }

    fn verdict(&self) -> Option<&Verdict> {
        self.time.as_ref().map(|t| &t.verdict)
    }

    fn verdict_mut(&mut self) -> Option<&mut Verdict> {
        self.time.as_mut().map(|t| &mut t.verdict)
    }
}
