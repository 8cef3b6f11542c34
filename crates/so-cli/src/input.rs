//! The input options every command shares (docs/cli.md "Input") and their translation to
//! so-io's [`so_io::Options`]; the readers and their checks are so-io's.

use anyhow::Result;
use clap::{Args, ValueEnum};

pub use so_io::{CHUNK, Loaded, Series, Stream, check_fs, check_length};

use crate::output::number;

/// Input file formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum InputFormat {
    /// Raw little-endian f64, one channel.
    F64,
    /// Raw little-endian f32, one channel.
    F32,
    /// Delimited text (comma, tab, semicolon or whitespace, detected).
    Csv,
    /// ROS 2 bag in MCAP.
    Mcap,
    /// ROS 2 bag in sqlite3.
    Db3,
    /// ROS 1 bag (format 2.0).
    Bag,
}

impl From<InputFormat> for so_io::Format {
    fn from(format: InputFormat) -> Self {
        match format {
            InputFormat::F64 => Self::F64,
            InputFormat::F32 => Self::F32,
            InputFormat::Csv => Self::Csv,
            InputFormat::Mcap => Self::Mcap,
            InputFormat::Db3 => Self::Db3,
            InputFormat::Bag => Self::Ros1,
        }
    }
}

/// Which time stamps of a bag's messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum StampArg {
    /// header.stamp: when the sensor sampled.
    Header,
    /// When the recorder received the message.
    Receive,
}

/// Input options shared by every analysis command.
#[derive(Args, Debug, Clone)]
pub struct InputArgs {
    /// Input file (`.f64`, `.f32`, `.csv`, `.tsv`, `.txt`, a bag: `.mcap`, `.db3`, a ROS 2 bag
    /// folder, a ROS 1 `.bag`), or `-` for standard input (text unless --format).
    pub input: String,
    /// The sensor_msgs/Imu topic of a bag (default: its only one).
    #[arg(long)]
    pub topic: Option<String>,
    /// The time stamps of a bag's messages.
    #[arg(long, value_enum, default_value = "header")]
    pub stamp: StampArg,
    /// Input format; by default chosen from the file extension.
    #[arg(long, value_enum)]
    pub format: Option<InputFormat>,
    /// Channel to analyse: a header name or a 0-based column index; repeat for several.
    #[arg(long)]
    pub column: Vec<String>,
    /// Analyse every numeric column except the time column.
    #[arg(long, conflicts_with = "column")]
    pub all_columns: bool,
    /// Column with time stamps in seconds (name or 0-based index); the sample rate is inferred.
    #[arg(long)]
    pub time_column: Option<String>,
    /// Accept irregular time steps or gaps (with a warning) instead of failing.
    #[arg(long)]
    pub allow_gaps: bool,
    /// Set by a command that handles missing samples (NaN) itself (`so av --phase
    /// --allow-gaps`): NaN samples are then passed through instead of refused.
    #[arg(skip)]
    pub nan_is_gap: bool,
    /// Sample rate in Hz (default 1, or inferred from --time-column).
    #[arg(long, allow_hyphen_values = true)]
    pub fs: Option<f64>,
    /// Sampling interval in seconds (the same as 1/fs).
    #[arg(long, conflicts_with = "fs", allow_hyphen_values = true)]
    pub dt: Option<f64>,
    /// Multiply every sample by this factor (e.g. 0.017453292519943295 for deg/s to rad/s).
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
    pub unit_scale: f64,
}

/// The reader options of `args`, the rate checked under the option that gave it.
fn options(args: &InputArgs) -> Result<so_io::Options> {
    let fs = match (args.fs, args.dt) {
        (Some(fs), _) => Some(check_fs(fs, &format!("--fs {}", number(fs)))?),
        (None, Some(dt)) => Some(check_fs(1.0 / dt, &format!("--dt {}", number(dt)))?),
        (None, None) => None,
    };
    Ok(so_io::Options {
        format: args.format.map(Into::into),
        columns: args.column.clone(),
        all_columns: args.all_columns,
        time_column: args.time_column.clone(),
        allow_gaps: args.allow_gaps,
        nan_is_gap: args.nan_is_gap,
        fs,
        unit_scale: args.unit_scale,
        topic: args.topic.clone(),
        stamp: match args.stamp {
            StampArg::Header => so_io::bag::Stamp::Header,
            StampArg::Receive => so_io::bag::Stamp::Receive,
        },
    })
}

/// The file and format the input names (a ROS 2 bag folder: its storage file).
pub fn resolve(args: &InputArgs) -> Result<(String, so_io::Format)> {
    Ok(so_io::resolve(&args.input, &options(args)?)?)
}

/// True when the input is raw samples or a bag (read in one pass without a text parser), by
/// `--format` or extension.
pub fn is_raw_or_bag(args: &InputArgs) -> bool {
    resolve(args).is_ok_and(|(_, format)| format.is_raw() || format.is_bag())
}

/// The one channel of the input, in chunks.
pub fn stream(args: &InputArgs) -> Result<Stream> {
    Ok(so_io::stream(&args.input, &options(args)?)?)
}

/// The input read in place when it is a plain raw f64 file ([`so_io::map_f64`]: its samples
/// unchecked), with its sample rate; `None` otherwise, and then [`load`] it.
pub fn map_f64(args: &InputArgs) -> Option<(so_io::MappedF64, f64)> {
    let options = options(args).ok()?;
    let map = so_io::map_f64(&args.input, &options)?;
    Some((map, options.fs.unwrap_or(1.0)))
}

/// Every requested channel of the input, in memory.
pub fn load(args: &InputArgs) -> Result<Loaded> {
    Ok(so_io::load(&args.input, &options(args)?)?)
}
