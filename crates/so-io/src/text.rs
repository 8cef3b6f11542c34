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

/// Data lines read and parsed per batch: the lines are read in order on the caller's thread,
/// their fields parsed on all cores (a 1 GB six-column CSV took 4 s on one), and the rows then
/// served, with their time checks, in order.
const BATCH_LINES: usize = 1 << 16;

/// The parsed rows of one batch; a line that did not parse ends it with its error, returned
/// when the rows before it have been served (the error a line-by-line read would give).
#[derive(Default)]
struct Batch {
    /// Row-major values, one per selected column.
    values: Vec<f64>,
    stamps: Vec<Stamp>,
    lines: Vec<u64>,
    error: Option<IoError>,
    next: usize,
}

/// How a line is split and which fields are read: shared by the parsing threads.
struct Layout<'a> {
    delimiter: Delimiter,
    columns: &'a [usize],
    /// The time column and its units per second.
    time: Option<(usize, f64)>,
}

impl Layout<'_> {
    /// Parses `lines` into a batch (stopping at the first line that does not parse).
    fn parse(&self, lines: &[(u64, String)]) -> Batch {
        let mut batch = Batch {
            values: Vec::with_capacity(lines.len() * self.columns.len()),
            ..Batch::default()
        };
        for (line_number, text) in lines {
            if let Err(e) = self.parse_line(*line_number, text, &mut batch) {
                batch.error = Some(e);
                break;
            }
            batch.lines.push(*line_number);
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
        for &c in self.columns {
            let raw = field(c)?;
            match raw.parse::<f64>() {
                Ok(v) => batch.values.push(v),
                Err(_) => {
                    batch.values.truncate(start);
                    return Err(not_a_number(c, raw));
                }
            }
        }
        if let Some((column, per_second)) = self.time {
            let raw = field(column).inspect_err(|_| batch.values.truncate(start))?;
            match TimeColumn::parse(per_second, raw) {
                Some(stamp) => batch.stamps.push(stamp),
                None => {
                    batch.values.truncate(start);
                    return Err(not_a_number(column, raw));
                }
            }
        }
        Ok(())
    }

    /// [`Layout::parse`] of `lines` split over the available cores, joined in order.
    fn parse_parallel(&self, lines: &[(u64, String)]) -> Batch {
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
        let chunk = lines.len().div_ceil(threads.max(1)).max(1);
        if threads < 2 || lines.len() < 2 * 1024 {
            return self.parse(lines);
        }
        let parts: Vec<Batch> = std::thread::scope(|scope| {
            let handles: Vec<_> = lines
                .chunks(chunk)
                .map(|part| scope.spawn(move || self.parse(part)))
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
        for part in parts {
            joined.values.extend(part.values);
            joined.stamps.extend(part.stamps);
            joined.lines.extend(part.lines);
            if part.error.is_some() {
                joined.error = part.error;
                break;
            }
        }
        joined
    }
}

/// A text reader positioned after the header, with resolved columns.
pub(crate) struct TextReader {
    lines: std::io::Lines<BufReader<Box<dyn Read>>>,
    delimiter: Delimiter,
    columns: Vec<usize>,
    names: Vec<String>,
    units: Vec<Option<String>>,
    time: Option<TimeColumn>,
    line: u64,
    pending_first: Option<(u64, String)>,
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

fn start<I>(lines: &mut I, path: &str) -> Result<Start, IoError>
where
    I: Iterator<Item = std::io::Result<String>>,
{
    let mut line_number = 0u64;
    let mut comment = None;
    loop {
        match lines.next() {
            None => {
                return Err(IoError::NoSamples {
                    name: path.to_string(),
                });
            }
            Some(Err(cause)) => {
                return Err(IoError::Read {
                    path: path.to_string(),
                    cause,
                });
            }
            Some(Ok(text)) => {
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
        let mut lines = BufReader::with_capacity(1 << 20, reader).lines();
        let Start {
            line_number,
            first,
            comment,
        } = start(&mut lines, path)?;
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
        Ok(Self {
            lines,
            delimiter,
            columns,
            names,
            units,
            time,
            line: line_number,
            pending_first: (!is_header).then_some((line_number, first)),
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

    /// The next data line, or `None` at the end.
    fn next_line(&mut self) -> Result<Option<(u64, String)>, IoError> {
        if let Some(first) = self.pending_first.take() {
            return Ok(Some(first));
        }
        loop {
            match self.lines.next() {
                None => return Ok(None),
                Some(Err(cause)) => {
                    return Err(IoError::Read {
                        path: self.path.clone(),
                        cause,
                    });
                }
                Some(Ok(text)) => {
                    self.line += 1;
                    let trimmed = text.trim();
                    if !trimmed.is_empty() && !trimmed.starts_with('#') {
                        return Ok(Some((self.line, text)));
                    }
                }
            }
        }
    }

    /// Reads and parses the next batch of data lines (an empty batch at the end).
    fn refill(&mut self) -> Result<(), IoError> {
        let mut lines = Vec::with_capacity(BATCH_LINES);
        while lines.len() < BATCH_LINES {
            match self.next_line()? {
                Some(line) => lines.push(line),
                None => {
                    self.exhausted = true;
                    break;
                }
            }
        }
        let layout = Layout {
            delimiter: self.delimiter,
            columns: &self.columns,
            time: self.time.as_ref().map(|t| (t.column, t.per_second)),
        };
        self.batch = layout.parse_parallel(&lines);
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
