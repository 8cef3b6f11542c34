//! Running an analysis on every requested channel of an input (in parallel) and printing the
//! docs/cli.md shapes: one object for one channel, `{"channels": {"NAME": {...}}}` for several.

use anyhow::Result;
use rayon::prelude::*;
use serde_json::{Map, Value};

use crate::input::{self, InputArgs, Series};
use crate::output;

/// What an analysis returns for one channel.
pub struct ChannelReport {
    /// The command's JSON keys (besides n, fs, warnings).
    pub fields: Map<String, Value>,
    /// The readable table: a header row, then data rows.
    pub table: Vec<Vec<String>>,
    /// Warnings about this channel.
    pub warnings: Vec<String>,
}

/// Loads the input and runs `analyse(series, fs)` on each channel.
pub fn run(
    input: &InputArgs,
    json: bool,
    analyse: impl Fn(&Series, f64) -> Result<ChannelReport> + Sync,
) -> Result<()> {
    let loaded = input::load(input)?;
    let reports: Vec<ChannelReport> = loaded
        .channels
        .par_iter()
        .map(|series| analyse(series, loaded.fs))
        .collect::<Result<_>>()?;
    let n = loaded.channels[0].values.len() as u64;
    if loaded.channels.len() == 1 {
        let report = reports.into_iter().next().expect("one channel");
        return print_one(n, loaded.fs, loaded.warnings, report, json);
    }
    if json {
        let mut channels = Map::new();
        let mut warnings = loaded.warnings;
        for (series, report) in loaded.channels.iter().zip(reports) {
            let mut fields = report.fields;
            fields.insert("n".into(), Value::from(series.values.len()));
            fields.insert("warnings".into(), Value::from(report.warnings.clone()));
            warnings.extend(
                report
                    .warnings
                    .iter()
                    .map(|w| format!("{}: {w}", series.name)),
            );
            channels.insert(series.name.clone(), Value::Object(fields));
        }
        let mut fields = Map::new();
        fields.insert("channels".into(), Value::Object(channels));
        return output::print_json(n, loaded.fs, &warnings, fields);
    }
    for (series, report) in loaded.channels.iter().zip(reports) {
        println!("# {}", series.name);
        output::print_rows(&report.table, &report.warnings)?;
        println!();
    }
    output::print_rows(&[], &loaded.warnings)
}

/// Prints the report of a single-channel input of `n` samples at `fs`, after the input's
/// own `warnings`.
pub fn print_one(
    n: u64,
    fs: f64,
    mut warnings: Vec<String>,
    report: ChannelReport,
    json: bool,
) -> Result<()> {
    warnings.extend(report.warnings);
    if json {
        output::print_json(n, fs, &warnings, report.fields)
    } else {
        output::print_rows(&report.table, &warnings)
    }
}
