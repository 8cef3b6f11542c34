//! The reading entry points: the format by extension, [`Options`], a chunked [`Stream`] of one
//! channel and [`load`] of every requested channel, with the checks every sample passes
//! (finite, unless the caller treats NaN as a gap) and the rate checks.

use std::fs::File;
use std::io::{self, Read};
use std::path::Path;

use so_core::process::DT_RANGE;

use crate::bag::{self, BagReader, Stamp};
use crate::time::Verdict;
use crate::{IoError, TimeReport, raw, text};

/// Samples read per chunk by the streaming commands.
pub const CHUNK: usize = 1 << 16;

/// The largest |unit scale|, and the smallest non-zero one.
///
/// Why: the wavelet and Allan variances square the samples and their intervals' variances
/// take the fourth power, so the scale enters as s⁴; within 10^±30 that is 10^±120, which
/// leaves the samples themselves most of f64's range. No unit conversion needs more.
pub const UNIT_SCALE_RANGE: (f64, f64) = (1e-30, 1e30);

/// Input file formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Raw little-endian f64, one channel.
    F64,
    /// Raw little-endian f32, one channel.
    F32,
    /// Delimited text (comma, tab, semicolon or whitespace, detected).
    Csv,
    /// A ROS 2 bag in MCAP.
    Mcap,
    /// A ROS 2 bag in sqlite3.
    Db3,
    /// A ROS 1 bag (format 2.0).
    Ros1,
}

/// Whole-file compression of a raw or text input, by the last extension (`.gz`, `.zst`); the
/// format is then the extension before it (`x.f64.gz`, `imu.csv.zst`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Compression {
    /// Not compressed.
    None,
    /// gzip (RFC 1952), multi-member files included.
    Gzip,
    /// Zstandard frames.
    Zstd,
}

impl Compression {
    /// The compression of `path` and the path without its compression extension.
    pub fn of_path(path: &str) -> (Self, &str) {
        let lower = path.to_ascii_lowercase();
        if lower.ends_with(".gz") {
            (Self::Gzip, &path[..path.len() - 3])
        } else if lower.ends_with(".zst") {
            (Self::Zstd, &path[..path.len() - 4])
        } else {
            (Self::None, path)
        }
    }

    /// `reader` decompressed, read as it arrives (no temporary file).
    ///
    /// # Errors
    /// [`IoError::Read`] when a Zstandard decoder cannot be set up.
    fn decode<R: Read + 'static>(self, reader: R, path: &str) -> Result<Box<dyn Read>, IoError> {
        Ok(match self {
            Self::None => Box::new(reader),
            Self::Gzip => Box::new(flate2::read::MultiGzDecoder::new(io::BufReader::new(
                reader,
            ))),
            Self::Zstd => Box::new(zstd::stream::read::Decoder::new(reader).map_err(|cause| {
                IoError::Read {
                    path: path.to_string(),
                    cause,
                }
            })?),
        })
    }
}

impl Format {
    /// The format of `path` by its extension (the one before `.gz` / `.zst`); standard input
    /// `-` is text.
    ///
    /// # Errors
    /// [`IoError::UnknownFormat`] for any other extension, [`IoError::CompressedBag`] for a
    /// compressed bag.
    pub fn of_path(path: &str) -> Result<Self, IoError> {
        if path == "-" {
            return Ok(Self::Csv);
        }
        let (compression, inner) = Compression::of_path(path);
        let format = Self::of_uncompressed(inner, path)?;
        if compression != Compression::None && format.is_bag() {
            return Err(IoError::CompressedBag {
                path: path.to_string(),
            });
        }
        Ok(format)
    }

    fn of_uncompressed(inner: &str, path: &str) -> Result<Self, IoError> {
        let extension = Path::new(inner)
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase());
        match extension.as_deref() {
            Some("f64") => Ok(Self::F64),
            Some("f32") => Ok(Self::F32),
            Some("csv" | "tsv" | "txt" | "dat") => Ok(Self::Csv),
            Some("mcap") => Ok(Self::Mcap),
            Some("db3") => Ok(Self::Db3),
            Some("bag") => Ok(Self::Ros1),
            other => Err(IoError::UnknownFormat {
                path: path.to_string(),
                extension: other.unwrap_or("").to_string(),
            }),
        }
    }

    /// True for raw samples (streamable without parsing).
    pub fn is_raw(self) -> bool {
        matches!(self, Self::F64 | Self::F32)
    }

    /// True for a bag.
    pub fn is_bag(self) -> bool {
        matches!(self, Self::Mcap | Self::Db3 | Self::Ros1)
    }
}

/// What to read and how.
#[derive(Debug, Clone)]
pub struct Options {
    /// The format; `None`: by [`Format::of_path`].
    pub format: Option<Format>,
    /// Channels: header names or 0-based column indices, in the order wanted; empty: the
    /// first numeric column that is not the time column.
    pub columns: Vec<String>,
    /// Every numeric column except the time column.
    pub all_columns: bool,
    /// The column of time stamps in seconds (name or index); the rate is inferred from it.
    pub time_column: Option<String>,
    /// Accept irregular time steps or gaps (with a warning) instead of failing.
    pub allow_gaps: bool,
    /// Pass NaN samples through (a caller that handles missing samples itself).
    pub nan_is_gap: bool,
    /// The sample rate \[Hz\]; wins over time stamps (with a warning when they disagree).
    pub fs: Option<f64>,
    /// Every sample is multiplied by it (within [`UNIT_SCALE_RANGE`]).
    pub unit_scale: f64,
    /// The topic of a bag; `None`: its only `sensor_msgs/Imu` topic.
    pub topic: Option<String>,
    /// The time stamps of a bag's messages.
    pub stamp: Stamp,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            format: None,
            columns: Vec::new(),
            all_columns: false,
            time_column: None,
            allow_gaps: false,
            nan_is_gap: false,
            fs: None,
            unit_scale: 1.0,
            topic: None,
            stamp: Stamp::Header,
        }
    }
}

/// One channel, fully loaded.
#[derive(Debug, Clone)]
pub struct Series {
    /// Column name (header name, `column N`, or the file stem for raw files).
    pub name: String,
    /// Samples, unit-scaled.
    pub values: Vec<f64>,
    /// The unit the record gives them, in `--units` form (`rad/s`, `m/s^2`), when it does.
    pub unit: Option<String>,
}

/// Every requested channel of an input.
#[derive(Debug)]
pub struct Loaded {
    /// Channels in the requested order.
    pub channels: Vec<Series>,
    /// Sample rate \[Hz\].
    pub fs: f64,
    /// Non-fatal remarks (irregular steps accepted, a rate overridden).
    pub warnings: Vec<String>,
    /// What the time stamps say, when there are any.
    pub time: Option<TimeReport>,
    /// The bag topic read, for a bag.
    pub topic: Option<String>,
}

/// A chunked reader of one channel.
pub struct Stream {
    /// Channel name.
    pub name: String,
    /// Sample rate \[Hz\] (for text with a time column, known after the first two rows).
    pub fs: f64,
    /// Non-fatal remarks.
    pub warnings: Vec<String>,
    /// The unit the record gives the samples (`--units` form), when it does.
    pub unit: Option<String>,
    source: Box<dyn ChunkSource>,
    scale: f64,
    index: u64,
    nan_is_gap: bool,
}

/// A source of raw samples, in chunks.
pub(crate) trait ChunkSource {
    /// Appends up to `max` samples to `out`; returns how many were appended (0 at the end).
    fn read_chunk(&mut self, out: &mut Vec<f64>, max: usize) -> Result<usize, IoError>;
    /// The sample rate inferred from time stamps, once known.
    fn inferred_fs(&self) -> Option<f64> {
        None
    }
    /// What the time stamps read so far say.
    fn time_report(&self) -> Option<TimeReport> {
        None
    }
    /// Warnings collected while reading.
    fn take_warnings(&mut self) -> Vec<String> {
        Vec::new()
    }
    /// The total number of samples, when known before reading (a raw file).
    fn len_hint(&self) -> Option<u64> {
        None
    }
}

/// A reader of rows, one value per selected channel, with the verdict on its time stamps.
pub(crate) trait Rows {
    /// Values per row.
    fn channels(&self) -> usize;
    /// The next row into `row`; false at the end (after the stamps' verdict).
    fn next_row(&mut self, row: &mut Vec<f64>) -> Result<bool, IoError>;
    /// The time check, when the record has stamps.
    fn verdict(&self) -> Option<&Verdict>;
    /// The same, to take its warnings.
    fn verdict_mut(&mut self) -> Option<&mut Verdict>;

    /// Every remaining row; one vector per channel.
    fn read_all(&mut self) -> Result<Vec<Vec<f64>>, IoError> {
        let mut columns = vec![Vec::new(); self.channels()];
        let mut row = Vec::with_capacity(self.channels());
        while self.next_row(&mut row)? {
            for (column, value) in columns.iter_mut().zip(&row) {
                column.push(*value);
            }
        }
        Ok(columns)
    }
}

/// A [`Rows`] reader streamed by its first channel.
struct FirstChannel<R>(R);

impl<R: Rows> ChunkSource for FirstChannel<R> {
    fn read_chunk(&mut self, out: &mut Vec<f64>, max: usize) -> Result<usize, IoError> {
        let mut row = Vec::with_capacity(self.0.channels());
        let mut read = 0;
        while read < max && self.0.next_row(&mut row)? {
            out.push(row[0]);
            read += 1;
        }
        Ok(read)
    }

    fn inferred_fs(&self) -> Option<f64> {
        self.time_report().map(|r| r.fs())
    }

    fn time_report(&self) -> Option<TimeReport> {
        self.0.verdict()?.report()
    }

    fn take_warnings(&mut self) -> Vec<String> {
        self.0
            .verdict_mut()
            .map_or_else(Vec::new, Verdict::take_warnings)
    }
}

/// Whether a sample is accepted: finite, or NaN where the caller treats it as a gap.
fn accepted(v: f64, nan_is_gap: bool) -> bool {
    v.is_finite() || (nan_is_gap && v.is_nan())
}

/// Refuses the first sample that is not [`accepted`], then scales them all.
fn check_and_scale(
    values: &mut [f64],
    first_index: u64,
    name: &str,
    options: (f64, bool),
) -> Result<(), IoError> {
    let (scale, nan_is_gap) = options;
    if let Some((i, &value)) = values
        .iter()
        .enumerate()
        .find(|(_, v)| !accepted(**v, nan_is_gap))
    {
        return Err(IoError::NonFinite {
            index: first_index + i as u64,
            name: name.to_string(),
            value,
        });
    }
    values.iter_mut().for_each(|v| *v *= scale);
    Ok(())
}

impl Stream {
    /// Replaces `out` with the next chunk of at most [`CHUNK`] samples; returns false at the end.
    /// Every sample is checked finite and multiplied by the unit scale.
    ///
    /// # Errors
    /// A read or parse error, a non-finite sample, a rate from the time stamps out of range.
    pub fn next_chunk(&mut self, out: &mut Vec<f64>) -> Result<bool, IoError> {
        out.clear();
        let read = self.source.read_chunk(out, CHUNK)?;
        check_and_scale(out, self.index, &self.name, (self.scale, self.nan_is_gap))?;
        self.index += read as u64;
        if let Some(fs) = self.source.inferred_fs() {
            self.fs = check_fs(fs, "the time column")?;
        }
        self.warnings.extend(self.source.take_warnings());
        Ok(read > 0)
    }

    /// The number of samples, when known before reading (raw files).
    pub fn len_hint(&self) -> Option<u64> {
        self.source.len_hint()
    }

    /// What the time stamps read so far say (all of them once [`Stream::next_chunk`] returned
    /// false).
    pub fn time(&self) -> Option<TimeReport> {
        self.source.time_report()
    }
}

/// Rejects a sample rate outside the reciprocal of so-core's `DT_RANGE` (why those bounds:
/// there); `source` says where it came from (`--fs 1e-300`, `the time column`).
///
/// # Errors
/// [`IoError::SampleRate`].
pub fn check_fs(fs: f64, source: &str) -> Result<f64, IoError> {
    if (1.0 / DT_RANGE.1..=1.0 / DT_RANGE.0).contains(&fs) {
        return Ok(fs);
    }
    Err(IoError::SampleRate {
        source_name: source.to_string(),
        fs,
    })
}

/// The file and format to read (a ROS 2 bag folder's storage file), after the checks of the
/// rate and scale options.
pub fn resolve(path: &str, options: &Options) -> Result<(String, Format), IoError> {
    if let Some(fs) = options.fs {
        check_fs(fs, "the sample rate")?;
    }
    let (low, high) = UNIT_SCALE_RANGE;
    if !(low..=high).contains(&options.unit_scale.abs()) {
        return Err(IoError::UnitScale {
            scale: options.unit_scale,
        });
    }
    if let Some(storage) = bag::storage_of(path)? {
        return Ok(storage);
    }
    let format = options.format.map_or_else(|| Format::of_path(path), Ok)?;
    if !format.is_bag() && (options.topic.is_some() || options.stamp == Stamp::Receive) {
        return Err(IoError::NotABag {
            path: path.to_string(),
        });
    }
    Ok((path.to_string(), format))
}

/// The bytes of `path` (`-`: standard input), decompressed when its name says so.
pub(crate) fn open_reader(path: &str) -> Result<Box<dyn Read>, IoError> {
    if path == "-" {
        return Ok(Box::new(io::stdin().lock()));
    }
    let file = File::open(path).map_err(|cause| IoError::Open {
        path: path.to_string(),
        cause,
    })?;
    Compression::of_path(path).0.decode(file, path)
}

fn raw_name(path: &str) -> String {
    if path == "-" {
        return "stdin".into();
    }
    Path::new(Compression::of_path(path).1)
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or(path)
        .to_string()
}

/// Opens the one channel of `path` (`-`: standard input) as a chunked stream.
///
/// # Errors
/// The option checks, an unreadable file, a column that does not exist, several channels
/// asked of text, column options for a raw file.
pub fn stream(path: &str, options: &Options) -> Result<Stream, IoError> {
    let (path, format) = resolve(path, options)?;
    let path = path.as_str();
    let (name, unit, source): (String, Option<String>, Box<dyn ChunkSource>) = match format {
        Format::F64 | Format::F32 => {
            reject_text_options(options)?;
            let width = if format == Format::F64 { 8 } else { 4 };
            (raw_name(path), None, raw::open(path, width)?)
        }
        Format::Csv => {
            if options.all_columns || options.columns.len() > 1 {
                return Err(IoError::OneChannel);
            }
            let reader = text::TextReader::open(open_reader(path)?, path, options)?;
            let name = reader.channel_names()[0].clone();
            (
                name,
                reader.channel_units()[0].clone(),
                Box::new(FirstChannel(reader)),
            )
        }
        Format::Mcap | Format::Db3 | Format::Ros1 => {
            if options.all_columns || options.columns.len() > 1 {
                return Err(IoError::OneChannel);
            }
            let reader = BagReader::open(path, format, options)?;
            let name = reader.channel_names()[0].clone();
            let unit = reader.channel_units()[0].clone();
            (name, unit, Box::new(FirstChannel(reader)))
        }
    };
    let source = match options.fs {
        // An explicit rate wins over time stamps; remember to compare once they are read.
        Some(fs) => Box::new(ExplicitRate {
            inner: source,
            fs,
            checked: false,
            warnings: Vec::new(),
        }),
        None => source,
    };
    Ok(Stream {
        name,
        fs: options.fs.unwrap_or(1.0),
        warnings: Vec::new(),
        unit,
        source,
        scale: options.unit_scale,
        index: 0,
        nan_is_gap: options.nan_is_gap,
    })
}

/// The warning when an explicit rate differs from the time stamps' by more than 0.1 %.
fn override_warning(fs: f64, inferred: f64) -> Option<String> {
    ((inferred / fs - 1.0).abs() > 1e-3)
        .then(|| format!("--fs {fs} Hz overrides the rate {inferred} Hz of the time column"))
}

/// Wraps a source whose rate was given explicitly, warning if time stamps disagree.
struct ExplicitRate {
    inner: Box<dyn ChunkSource>,
    fs: f64,
    checked: bool,
    warnings: Vec<String>,
}

impl ChunkSource for ExplicitRate {
    fn read_chunk(&mut self, out: &mut Vec<f64>, max: usize) -> Result<usize, IoError> {
        let read = self.inner.read_chunk(out, max)?;
        if let (false, Some(inferred)) = (self.checked, self.inner.inferred_fs()) {
            self.checked = true;
            self.warnings.extend(override_warning(self.fs, inferred));
        }
        self.warnings.extend(self.inner.take_warnings());
        Ok(read)
    }
    fn inferred_fs(&self) -> Option<f64> {
        Some(self.fs)
    }
    fn time_report(&self) -> Option<TimeReport> {
        self.inner.time_report()
    }
    fn take_warnings(&mut self) -> Vec<String> {
        std::mem::take(&mut self.warnings)
    }
    fn len_hint(&self) -> Option<u64> {
        self.inner.len_hint()
    }
}

fn reject_text_options(options: &Options) -> Result<(), IoError> {
    if !options.columns.is_empty() || options.all_columns || options.time_column.is_some() {
        return Err(IoError::RawHasOneChannel);
    }
    Ok(())
}

/// `path` read in place when it is a plain raw f64 file — not standard input, not
/// compressed, no unit scale, no column options, at least two samples — so that a caller
/// reading the record once needs no copy of it. The samples are not checked: a caller that
/// meets a non-finite one (or any other refusal) loads the input with [`load`], which reports
/// it as every command does. `None` in every other case, errors included, for the same reason.
pub fn map_f64(path: &str, options: &Options) -> Option<raw::MappedF64> {
    let (path, format) = resolve(path, options).ok()?;
    let plain = format == Format::F64
        && path != "-"
        && Compression::of_path(&path).0 == Compression::None
        && options.unit_scale == 1.0
        && reject_text_options(options).is_ok();
    if !plain {
        return None;
    }
    let map = raw::mapped(&path, raw_name(&path))?;
    check_length(map.name(), map.samples().len()).ok()?;
    Some(map)
}

/// Loads every requested channel of `path` into memory (raw files through a memory map).
///
/// # Errors
/// As [`stream`], and any sample or time-stamp error of the whole record; fewer than two
/// samples.
pub fn load(path: &str, options: &Options) -> Result<Loaded, IoError> {
    let (path, format) = resolve(path, options)?;
    let path = path.as_str();
    let mut topic = None;
    let (channels, (time, mut warnings)) = match format {
        Format::F64 | Format::F32 => {
            let mut stream = stream(path, options)?;
            // Sized from the file: growing by doubling held up to twice the record (134 MB
            // for 10⁷ samples).
            let hint = stream.len_hint().and_then(|n| usize::try_from(n).ok());
            let mut values = Vec::with_capacity(hint.unwrap_or(0));
            let mut chunk = Vec::with_capacity(CHUNK);
            while stream.next_chunk(&mut chunk)? {
                values.extend_from_slice(&chunk);
            }
            let name = stream.name.clone();
            let series = Series {
                name,
                values,
                unit: None,
            };
            (vec![series], (None, stream.warnings))
        }
        Format::Csv => {
            let mut reader = text::TextReader::open(open_reader(path)?, path, options)?;
            let names = reader.channel_names().to_vec();
            let units = reader.channel_units().to_vec();
            let columns = reader.read_all()?;
            let channels = scaled_channels(names, units, columns, options)?;
            (channels, time_of(&mut reader))
        }
        Format::Mcap | Format::Db3 | Format::Ros1 => {
            let mut reader = BagReader::open(path, format, options)?;
            let names = reader.channel_names();
            let units = reader.channel_units();
            let columns = reader.read_all()?;
            topic = Some(reader.topic().to_string());
            let channels = scaled_channels(names, units, columns, options)?;
            (channels, time_of(&mut reader))
        }
    };
    let fs = match (options.fs, time.as_ref().map(TimeReport::fs)) {
        (Some(fs), Some(inferred)) => {
            warnings.extend(override_warning(fs, inferred));
            fs
        }
        (Some(fs), None) => fs,
        (None, Some(inferred)) => check_fs(inferred, "the time column")?,
        (None, None) => 1.0,
    };
    for channel in &channels {
        check_length(&channel.name, channel.values.len())?;
    }
    Ok(Loaded {
        channels,
        fs,
        warnings,
        time,
        topic,
    })
}

/// What a reader read to its end says about its stamps: the report and the warnings.
fn time_of(reader: &mut impl Rows) -> (Option<TimeReport>, Vec<String>) {
    let report = reader.verdict().and_then(Verdict::report);
    let warnings = reader
        .verdict_mut()
        .map_or_else(Vec::new, Verdict::take_warnings);
    (report, warnings)
}

/// The channels read in memory, each checked and scaled.
fn scaled_channels(
    names: Vec<String>,
    units: Vec<Option<String>>,
    columns: Vec<Vec<f64>>,
    options: &Options,
) -> Result<Vec<Series>, IoError> {
    let mut channels = Vec::new();
    for ((name, unit), mut values) in names.into_iter().zip(units).zip(columns) {
        check_and_scale(
            &mut values,
            0,
            &name,
            (options.unit_scale, options.nan_is_gap),
        )?;
        channels.push(Series { name, values, unit });
    }
    Ok(channels)
}

/// Rejects a channel with fewer than two samples.
///
/// # Errors
/// [`IoError::NoSamples`], [`IoError::SingleSample`].
pub fn check_length(name: &str, n: usize) -> Result<(), IoError> {
    match n {
        0 => Err(IoError::NoSamples {
            name: name.to_string(),
        }),
        1 => Err(IoError::SingleSample {
            name: name.to_string(),
        }),
        _ => Ok(()),
    }
}
