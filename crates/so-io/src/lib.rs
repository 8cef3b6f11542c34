//! Readers of inertial-sensor records (docs/cli.md "Input"): raw little-endian `.f64`/`.f32`
//! (memory-mapped when a file), delimited text with or without a header (EuRoC / TUM-VI
//! headers with their units), standard input `-`, and ROS bags ([`bag`]: ROS 2 MCAP and
//! `.db3`, ROS 1 `.bag`, `sensor_msgs/Imu`); column and time-column selection, the sample
//! rate and the irregularities of the time stamps ([`time`]), unit scaling, and the checks
//! that turn bad input into an [`IoError`] instead of a NaN or a silent truncation.
//!
//! - [`stream`]: one channel in chunks of [`CHUNK`] samples, in bounded memory.
//! - [`load`]: every requested channel in memory.
//!
//! ```
//! use so_io::{Options, load};
//!
//! let dir = std::env::temp_dir().join(format!("so-io-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir)?;
//! let path = dir.join("rec.csv");
//! std::fs::write(&path, "t,gyro_x\n0.00,1.5\n0.01,2.5\n0.02,3.5\n")?;
//! let options = Options {
//!     time_column: Some("t".into()),
//!     ..Options::default()
//! };
//! let loaded = load(path.to_str().unwrap(), &options)?;
//! assert_eq!(loaded.channels[0].name, "gyro_x");
//! assert_eq!(loaded.channels[0].values, [1.5, 2.5, 3.5]);
//! assert!((loaded.fs - 100.0).abs() < 1e-9);
//! # std::fs::remove_dir_all(&dir)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod bag;
mod error;
mod header;
mod raw;
mod stream;
mod text;
pub mod time;

pub use error::IoError;
pub use raw::MappedF64;
pub use stream::{
    CHUNK, Compression, Format, Loaded, Options, Series, Stream, UNIT_SCALE_RANGE, check_fs,
    check_length, load, map_f64, resolve, stream,
};
pub use time::{TimeCheck, TimeReport};

/// A number for a message or a table cell: 6 significant digits (fixed between 10⁻³ and 10⁶,
/// scientific outside), so `1e-300 Hz` and `100.000 Hz` read as the user would write them.
pub fn number(value: f64) -> String {
    if value == 0.0 || !value.is_finite() {
        return format!("{value}");
    }
    let magnitude = value.abs().log10();
    if (-3.0..6.0).contains(&magnitude) {
        let decimals = (5 - magnitude.floor() as i32).max(0) as usize;
        format!("{value:.decimals$}")
    } else {
        format!("{value:.5e}")
    }
}
