//! `so analyze`: the whole static-IMU workflow, per channel (in parallel): wavelet and Allan
//! variances with intervals, the IEEE 952 read-out, WIC model selection over every sub-model of
//! a largest model (the default one gains an AR(2) resonator on a channel with a spectral line),
//! the best GMWM fit with its intervals and J-test, its noise state space, the
//! figures, a Kalibr `imu.yaml` and a Markdown report.
//!
//! Writes `DIR/report.md`, `DIR/summary.json`, `DIR/imu.yaml`, and `DIR/<channel>_wv.svg`,
//! `DIR/<channel>_av.svg` per channel. On a terminal (and without `--quiet`) stderr shows one
//! progress bar per channel with its stage: WV, AV and the IEEE read-out, the WIC candidates
//! fitted so far (k/n), the plots.

use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;
use serde_json::{Map, Value, json};
use so_core::ModelSpec;
use so_gmwm::{
    GmwmFit, KalibrFigures, Selection, Weighting, kalibr_figures, select_with, sub_models,
    with_resonator,
};
use so_kf::model_validation::ModelValidation;
use so_spectral::{SpectralLine, significant_lines};
use so_wavelet::allan::{IeeeCoefficients, IeeeTerm, identify_series};

use crate::atomic::Staging;
use crate::commands::datasheet::{self, DatasheetLine};
use crate::commands::fit::{
    GmwmOptions, best_json, config, moments, ranking_json, reference_text, selected_fit,
};
use crate::commands::psd::warnings_for_lines;
use crate::commands::validate;
use crate::commands::wv::contamination_warnings;
use crate::failure::bad_input;
use crate::input::{self, InputArgs, Loaded, Series};
use crate::output::{self, number};
use crate::plot::figure::{Curve, CurveRole};
use crate::plot::{render_svg, variance};
use crate::units::{ChannelUnit, Quantity, channel_units, group_of};

/// The default largest model: what static MEMS and tactical IMUs show (2^6 − 1 = 63 candidates).
pub const DEFAULT_MAX_MODEL: &str = "QN+WN+RW+DR+2*GM";

/// Arguments of `so analyze`.
#[derive(Args, Debug)]
pub struct AnalyzeArgs {
    #[command(flatten)]
    input: InputArgs,
    /// Output directory (created if needed).
    #[arg(short = 'o', long)]
    output: String,
    /// Largest model whose every sub-model is a WIC candidate. Without it, the default, plus
    /// an AR(2) resonator on every channel with a spectral line.
    #[arg(long)]
    max_model: Option<String>,
    #[command(flatten)]
    options: GmwmOptions,
    /// Input units, for an imu.yaml in Kalibr's SI units: `U` for every channel, or
    /// `gyro=U`, `accel=U`, `CHANNEL=U` (repeatable or comma-separated), e.g.
    /// `--units gyro=deg/s,accel=g`. Units: rad/s, mrad/s, rad/h, deg/s, deg/h, m/s^2, g, mg, ug.
    #[arg(long)]
    units: Vec<String>,
    /// A datasheet (one `FLAG: QUANTITY` per line, the figure flags of `so datasheet`, e.g.
    /// `gyro-arw: 0.66deg/sqrt(h)`): its AV on each figure and measured ÷ datasheet per term in
    /// the report. Needs --units.
    #[arg(long, value_name = "FILE.yaml")]
    datasheet: Option<String>,
}

/// Where the WIC candidates of a channel come from.
pub struct Candidates {
    /// Every sub-model of this one is a candidate.
    pub largest: ModelSpec,
    /// On a channel with a spectral line worth a warning, add an AR(2) resonator to `largest`
    /// (unless it has an AR(p) term already).
    pub resonator: bool,
}

impl Candidates {
    /// The default largest model, with the resonator rule.
    pub fn default_set() -> Result<Self> {
        Ok(Self {
            largest: DEFAULT_MAX_MODEL.parse()?,
            resonator: true,
        })
    }

    /// The largest model for a channel with these significant `lines`
    /// ([`so_spectral::significant_lines`]), and the line that made it gain a resonator
    /// ([`with_resonator`]).
    fn for_channel<'a>(&self, lines: &'a [SpectralLine]) -> (ModelSpec, Option<&'a SpectralLine>) {
        let line = lines.first().filter(|_| self.resonator);
        match line.and_then(|line| Some((with_resonator(&self.largest)?, line))) {
            Some((largest, line)) => (largest, Some(line)),
            None => (self.largest.clone(), None),
        }
    }
}

struct ChannelAnalysis {
    name: String,
    n: usize,
    /// Every sub-model of this one was a candidate.
    largest: ModelSpec,
    /// The spectral line for which `largest` gained an AR(2) resonator.
    resonance: Option<SpectralLine>,
    ieee: IeeeCoefficients,
    selection: Selection,
    /// The reported fit (see `selected_fit`): the ranking's first row refitted as `so fit`.
    best: GmwmFit,
    /// WIC and objective of the first row (the ranking's common Ω).
    row_wic: f64,
    row_objective: f64,
    kalibr: KalibrFigures,
    figures: [String; 2],
    /// The best fit checked in a Kalman filter on the same record (docs/theory.md §7.6).
    filter_check: std::result::Result<ModelValidation, String>,
    /// The `--datasheet` figures of the channel's group, in its units.
    datasheet: Option<DatasheetLine>,
    warnings: Vec<String>,
}

fn file_stem(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Steps of a channel's bar besides one per candidate: WV, AV with the read-out, plots.
const FIXED_STEPS: u64 = 3;

/// One bar per channel, `name [=====>    ] stage`, drawn on stderr only when `visible`.
fn channel_bars(
    channels: &[Series],
    candidates: usize,
    visible: bool,
) -> (MultiProgress, Vec<ProgressBar>) {
    let target = if visible {
        ProgressDrawTarget::stderr()
    } else {
        ProgressDrawTarget::hidden()
    };
    let multi = MultiProgress::with_draw_target(target);
    let width = channels
        .iter()
        .map(|s| s.name.chars().count())
        .max()
        .unwrap_or(0);
    let style = ProgressStyle::with_template(&format!("{{prefix:<{width}}} [{{bar:30}}] {{msg}}"))
        .expect("static template")
        .progress_chars("=> ");
    let bars = channels
        .iter()
        .map(|series| {
            let bar = multi.add(ProgressBar::new(candidates as u64 + FIXED_STEPS));
            bar.set_style(style.clone());
            bar.set_prefix(series.name.clone());
            bar.set_message("waiting");
            bar
        })
        .collect();
    (multi, bars)
}

fn analyse(
    series: &Series,
    fs: f64,
    candidates: &Candidates,
    options: &GmwmOptions,
    dir: &Path,
    bar: &ProgressBar,
    sheet: Option<&DatasheetLine>,
) -> Result<ChannelAnalysis> {
    let dt = 1.0 / fs;
    let x = &series.values;
    bar.set_message("WV");
    let moments = moments(x, fs, options)?;
    bar.inc(1);
    bar.set_message("AV, IEEE 952 read-out");
    let ieee = identify_series(x, dt)?;
    let lines = significant_lines(x, fs)?;
    let (largest, resonance) = candidates.for_channel(&lines);
    let candidates = sub_models(&largest)?;
    bar.set_length(candidates.len() as u64 + FIXED_STEPS);
    bar.inc(1);
    let n = candidates.len();
    bar.set_message(format!("select 0/{n} candidates"));
    let selection = select_with(
        &candidates,
        &moments,
        &config(options, Weighting::Diagonal),
        |k| {
            bar.inc(1);
            bar.set_message(format!("select {k}/{n} candidates"));
        },
    )?;
    bar.set_message("plots");
    let chosen = selected_fit(&selection, &moments, options).ok_or_else(|| {
        bad_input(format!(
            "{}: no candidate model could be fitted",
            series.name
        ))
    })?;
    let (row_wic, row_objective) = (chosen.row.wic, chosen.row.objective);
    let (best, fit_notes) = (chosen.fit, chosen.warnings);
    let kalibr = kalibr_figures(&best, &ieee, number);
    let filter_check = validate::check_fit(&best.model, x, dt);
    let stem = file_stem(&series.name);
    let figures = [format!("{stem}_wv.svg"), format!("{stem}_av.svg")];
    let mut panels = [
        variance::wv_panel(&series.name, x, dt, options.alpha, Some(&best.model))?,
        variance::av_panel(&series.name, x, dt, options.alpha, Some(&best.model))?,
    ];
    if let Some(line) = sheet {
        let tau = panels[1].points.x.clone();
        panels[1].curves.push(Curve {
            label: "datasheet (N, B, K)".into(),
            role: CurveRole::Reference,
            y: tau.iter().map(|&t| line.avar(t)).collect(),
            x: tau,
        });
    }
    for (file, panel) in figures.iter().zip(panels) {
        let path = dir.join(file);
        std::fs::write(&path, render_svg(&[panel])?)
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    let mut warnings = ieee.warnings.clone();
    warnings.extend(fit_notes);
    warnings.extend(contamination_warnings(x, dt, options.robust)?);
    warnings.extend(warnings_for_lines(&lines));
    if !best.converged {
        warnings.push("the best model's fit did not converge: treat its values with care".into());
    }
    bar.inc(1);
    // The structure only: valued models are too long for one line.
    bar.finish_with_message(format!("done: {}", best.model.spec().structure()));
    Ok(ChannelAnalysis {
        name: series.name.clone(),
        n: x.len(),
        largest,
        resonance: resonance.cloned(),
        ieee,
        selection,
        best,
        row_wic,
        row_objective,
        kalibr,
        figures,
        filter_check,
        datasheet: sheet.cloned(),
        warnings,
    })
}

fn ieee_json(ieee: &IeeeCoefficients) -> Value {
    let mut out = Map::new();
    for term in IeeeTerm::ALL {
        let key = term.letter();
        out.insert(
            key.into(),
            ieee.get(term).map_or(Value::Null, |v| {
                json!({"value": v.value, "ci_low": v.interval.0, "ci_high": v.interval.1, "tau_range": [v.tau_range.0, v.tau_range.1]})
            }),
        );
    }
    Value::Object(out)
}

fn state_space_json(fit: &GmwmFit) -> Value {
    match fit.model.state_space(fit.dt) {
        Ok(ss) => {
            let rows = |m: &nalgebra::DMatrix<f64>| -> Vec<Vec<f64>> {
                (0..m.nrows())
                    .map(|i| m.row(i).iter().copied().collect())
                    .collect()
            };
            json!({
                "dt": fit.dt, "states": ss.state_names, "phi": rows(&ss.phi), "q": rows(&ss.q),
                "h": rows(&ss.h), "p0": rows(&ss.p0), "measurement_variance": ss.measurement_variance,
            })
        }
        Err(e) => json!({"error": e.to_string()}),
    }
}

/// Kalibr's imu.yaml (docs/theory.md §6.5): per group (gyro / accel channels, by name), the largest
/// noise density and random walk over its channels, in SI where `--units` gave the channels'
/// units; each channel's figures and their source as comments. From a bag, `rostopic` too, as
/// allan_variance_ros writes it.
fn kalibr_yaml(
    channels: &[ChannelAnalysis],
    units: &[Option<ChannelUnit>],
    fs: f64,
    rostopic: Option<&str>,
) -> String {
    let grouped: Vec<usize> = (0..channels.len())
        .filter(|&i| group_of(&channels[i].name).is_some())
        .collect();
    let si = !grouped.is_empty() && grouped.iter().all(|&i| units[i].is_some());
    let mut yaml = String::from(
        "# Kalibr IMU noise model from `so analyze` (GMWM fits selected by WIC; docs/theory.md §6.5).\n",
    );
    yaml.push_str(if si {
        "# Units: SI. noise_density in rad/s/sqrt(Hz) or m/s^2/sqrt(Hz), random_walk in rad/s^2/sqrt(Hz) or m/s^3/sqrt(Hz) (continuous time).\n"
    } else {
        "# Units: those of the input for every channel without --units (Kalibr expects rad/s and m/s^2: give --units, e.g. --units gyro=deg/s,accel=g).\n"
    });
    // Per group: whether it has channels, and the largest density and random walk among them.
    let mut groups = [
        (
            Quantity::AngularRate,
            "gyroscope",
            false,
            None::<f64>,
            None::<f64>,
        ),
        (Quantity::Acceleration, "accelerometer", false, None, None),
    ];
    let show = |v: Option<f64>| v.map_or("null".to_string(), |v| format!("{v:e}"));
    let larger = |a: Option<f64>, b: Option<f64>| match (a, b) {
        (Some(a), Some(b)) => Some(a.max(b)),
        (a, b) => a.or(b),
    };
    for (c, unit) in channels.iter().zip(units) {
        let factor = unit.as_ref().map_or(1.0, |u| u.to_si);
        let (d, w) = (
            c.kalibr.noise_density.map(|v| v * factor),
            c.kalibr.random_walk.map(|v| v * factor),
        );
        let unit_text = unit
            .as_ref()
            .map_or("input units".to_string(), |u| format!("from {}", u.name));
        let _ = writeln!(
            yaml,
            "# {}: noise_density {}, random_walk {} ({unit_text})",
            c.name,
            show(d),
            show(w)
        );
        for note in c.kalibr.density_note.iter().chain(&c.kalibr.walk_note) {
            let _ = writeln!(yaml, "#   {note}");
        }
        if let Some(g) = groups.iter_mut().find(|g| Some(g.0) == group_of(&c.name)) {
            g.2 = true;
            g.3 = larger(g.3, d);
            g.4 = larger(g.4, w);
        }
    }
    for (_, sensor, present, density, walk) in groups {
        if present {
            let _ = writeln!(yaml, "{sensor}_noise_density: {}", show(density));
            let _ = writeln!(yaml, "{sensor}_random_walk: {}", show(walk));
        }
    }
    if let Some(topic) = rostopic {
        let _ = writeln!(yaml, "rostopic: '{}'", topic.replace('\'', "''"));
    }
    let _ = writeln!(yaml, "update_rate: {}", output::nominal(fs));
    yaml
}

fn report_md(channels: &[ChannelAnalysis], fs: f64, candidates: &Candidates) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "# Static IMU analysis\n");
    let _ = writeln!(
        md,
        "Sample rate {} Hz; candidates: every sub-model of `{}`{}, each replaced by its smallest equivalent model, ranked by WIC; intervals at 95 %.\n",
        output::nominal(fs),
        candidates.largest,
        if candidates.resonator {
            " (with an AR(2) resonator added on a channel with a spectral line)"
        } else {
            ""
        }
    );
    for c in channels {
        let _ = writeln!(md, "## {}\n", c.name);
        let _ = writeln!(md, "{} samples ({} s).\n", c.n, number(c.n as f64 / fs));
        if let Some(line) = &c.resonance {
            let _ = writeln!(
                md,
                "Candidates: every sub-model of `{}`: AR(2) added for the spectral line at {} Hz ({:.2} % of the variance).\n",
                c.largest,
                number(line.peak),
                100.0 * line.fraction
            );
        }
        let _ = writeln!(
            md,
            "![wavelet variance]({})\n\n![Allan variance]({})\n",
            c.figures[0], c.figures[1]
        );
        let _ = writeln!(
            md,
            "### IEEE Std 952 read-out (input units, per second)\n\n| term | value | interval | τ range [s] |\n|---|---|---|---|"
        );
        for term in IeeeTerm::ALL {
            let key = term.letter();
            match c.ieee.get(term) {
                Some(v) => {
                    let _ = writeln!(
                        md,
                        "| {key} | {} | [{}, {}] | {}..{} |",
                        number(v.value),
                        number(v.interval.0),
                        number(v.interval.1),
                        number(v.tau_range.0),
                        number(v.tau_range.1)
                    );
                }
                None => {
                    let _ = writeln!(md, "| {key} | not seen | | |");
                }
            }
        }
        let _ = writeln!(
            md,
            "\n### WIC ranking (best 10 distinct models; {})\n\n| rank | model | WIC | objective | equivalent candidates |\n|---|---|---|---|---|",
            reference_text(&c.selection)
        );
        for (i, cand) in c.selection.ranking.iter().enumerate().take(10) {
            let also: Vec<String> = cand
                .equivalent
                .iter()
                .map(|r| format!("`{}`", r.from))
                .collect();
            match &cand.fit {
                Ok(f) => {
                    let _ = writeln!(
                        md,
                        "| {} | `{}` | {} | {} | {} |",
                        i + 1,
                        cand.spec,
                        number(f.wic),
                        number(f.objective),
                        also.join(", ")
                    );
                }
                Err(e) => {
                    let _ = writeln!(md, "| {} | `{}` | – | {e} | |", i + 1, cand.spec);
                }
            }
        }
        {
            let best = &c.best;
            let _ = writeln!(
                md,
                "\n### Best fit: `{}` (rank 1: WIC {}, objective {})\n\nFitted as `so fit --model {}` does (its own two-step Ω; objective {} there), intervals and J-test from its model-implied V(θ̂).\n\n| component | parameter | value | 95 % interval |\n|---|---|---|---|",
                best.model.spec().structure(),
                number(c.row_wic),
                number(c.row_objective),
                best.model.spec().structure(),
                number(best.objective)
            );
            let _ = writeln!(md, "| model | | `{}` | |", best.model);
            for (i, comp) in best.components.iter().enumerate() {
                for p in comp.params.iter().chain(&comp.derived) {
                    let _ = writeln!(
                        md,
                        "| {}[{i}] | {} | {} | [{}, {}] |",
                        comp.name,
                        p.name,
                        number(p.value),
                        number(p.ci_low),
                        number(p.ci_high)
                    );
                }
            }
            match best.j_test {
                Some(t) => {
                    let _ = writeln!(
                        md,
                        "\nJ-test: T = {}, df = {}, p = {}; converged: {} ({} iterations).",
                        number(t.stat),
                        t.df,
                        number(t.p_value),
                        best.converged,
                        best.iterations
                    );
                }
                None => {
                    let _ = writeln!(
                        md,
                        "\nNo J-test (no degrees of freedom); converged: {}.",
                        best.converged
                    );
                }
            }
        }
        if let Some(line) = &c.datasheet {
            md.push_str(&line.markdown(&c.ieee));
        }
        let _ = writeln!(
            md,
            "\nIn a Kalman filter on this record (docs/theory.md §7.6, `so validate`): {}.",
            validate::check_text(&c.filter_check)
        );
        if !c.warnings.is_empty() {
            let _ = writeln!(md, "\nWarnings:\n");
            for w in &c.warnings {
                let _ = writeln!(md, "- {w}");
            }
        }
        let _ = writeln!(md);
    }
    md
}

/// What [`write_analysis`] found, for the caller's output.
pub struct AnalysisOutput {
    /// The JSON fields (besides n, fs, warnings) also written to summary.json.
    pub fields: Map<String, Value>,
    /// Warnings, prefixed by channel name.
    pub warnings: Vec<String>,
    /// One `(channel, best converged model)` row per channel.
    pub best_models: Vec<(String, String)>,
}

/// What ties the record to physical units: `--units` and the `--datasheet` file.
pub struct Physical<'a> {
    /// The `--units` values.
    pub units: &'a [String],
    /// The `--datasheet` file.
    pub datasheet: Option<&'a str>,
}

/// Analyses the channels of `record` at its rate and writes the report files into `dir`.
pub fn write_analysis(
    record: &Loaded,
    candidates: &Candidates,
    options: &GmwmOptions,
    physical: Physical<'_>,
    dir: &Path,
    quiet: bool,
) -> Result<AnalysisOutput> {
    let (channels, fs) = (&record.channels[..], record.fs);
    let names: Vec<String> = channels.iter().map(|s| s.name.clone()).collect();
    // Without --units, the units the record gives its channels (a EuRoC header, a bag's
    // message type).
    let recorded: Vec<String> = channels
        .iter()
        .filter_map(|s| Some(format!("{}={}", s.name, s.unit.as_ref()?)))
        .collect();
    let specs = if physical.units.is_empty() {
        &recorded
    } else {
        physical.units
    };
    let units = channel_units(specs, &names).map_err(|e| bad_input(e.to_string()))?;
    let (sheets, sheet_warnings) = match physical.datasheet {
        Some(path) => {
            let to_si: Vec<Option<f64>> =
                units.iter().map(|u| u.as_ref().map(|u| u.to_si)).collect();
            datasheet::channel_lines(path, &names, &to_si)?
        }
        None => (vec![None; channels.len()], Vec::new()),
    };
    // Everything is written into a staging directory and moved in at the end: a run that fails
    // or is killed leaves the previous report whole.
    let staging = Staging::new(dir)?;
    let visible = !quiet && std::io::stderr().is_terminal();
    let (multi, bars) = channel_bars(channels, sub_models(&candidates.largest)?.len(), visible);
    let analyses: Result<Vec<ChannelAnalysis>> = channels
        .par_iter()
        .zip(&bars)
        .zip(&sheets)
        .map(|((series, bar), sheet)| {
            analyse(
                series,
                fs,
                candidates,
                options,
                staging.path(),
                bar,
                sheet.as_ref(),
            )
        })
        .collect();
    // Finished bars stay up while the other channels run; all go before the output (or error).
    let _ = multi.clear();
    let analyses = analyses?;
    let mut summary = Map::new();
    let mut warnings = sheet_warnings;
    let mut best_models = Vec::new();
    for c in &analyses {
        let best = &c.best;
        let best_fields = best_json(&c.selection, best, (c.row_wic, c.row_objective));
        let k = &c.kalibr;
        summary.insert(
            c.name.clone(),
            json!({
                "n": c.n, "max_model": c.largest.to_string(), "warnings": c.warnings,
                "ieee": ieee_json(&c.ieee),
                "ranking": ranking_json(&c.selection),
                "best": Value::Object(best_fields), "state_space": state_space_json(best),
                "kalibr": {"noise_density": k.noise_density, "random_walk": k.random_walk,
                    "random_walk_is_bound": k.walk_is_bound,
                    "notes": k.density_note.iter().chain(&k.walk_note).collect::<Vec<_>>()},
                "figures": c.figures, "validation": validate::check_json(&c.filter_check),
                "datasheet": c.datasheet.as_ref().map(|l| l.json(&c.ieee)),
            }),
        );
        warnings.extend(c.warnings.iter().map(|w| format!("{}: {w}", c.name)));
        best_models.push((
            c.name.clone(),
            format!(
                "{} (WIC {}); filter: {}",
                best.model,
                number(c.row_wic),
                validate::check_text(&c.filter_check)
            ),
        ));
    }
    let n = channels[0].values.len() as u64;
    let mut fields = Map::new();
    fields.insert("output".into(), json!(dir.display().to_string()));
    fields.insert("max_model".into(), json!(candidates.largest.to_string()));
    fields.insert("channels".into(), Value::Object(summary));
    let mut document = Map::new();
    document.insert("n".into(), json!(n));
    document.insert("fs".into(), json!(fs));
    document.insert("warnings".into(), json!(warnings));
    document.extend(fields.clone());
    let write = |file: &str, text: String| -> Result<()> {
        let path = staging.path().join(file);
        std::fs::write(&path, text).with_context(|| format!("cannot write {}", path.display()))
    };
    write(
        "summary.json",
        serde_json::to_string_pretty(&Value::Object(document))?,
    )?;
    let yaml = kalibr_yaml(&analyses, &units, fs, record.topic.as_deref());
    write("imu.yaml", yaml)?;
    write("report.md", report_md(&analyses, fs, candidates))?;
    staging.commit("summary.json")?;
    Ok(AnalysisOutput {
        fields,
        warnings,
        best_models,
    })
}

/// Runs `so analyze`.
pub fn run(args: &AnalyzeArgs, json: bool, quiet: bool) -> Result<()> {
    let candidates = match &args.max_model {
        Some(spec) => Candidates {
            largest: spec.parse()?,
            resonator: false,
        },
        None => Candidates::default_set()?,
    };
    let loaded = input::load(&args.input)?;
    let dir = PathBuf::from(&args.output);
    let analysis = write_analysis(
        &loaded,
        &candidates,
        &args.options,
        Physical {
            units: &args.units,
            datasheet: args.datasheet.as_deref(),
        },
        &dir,
        quiet,
    )?;
    let mut warnings = loaded.warnings.clone();
    warnings.extend(analysis.warnings);
    let n = loaded.channels[0].values.len() as u64;
    if json {
        return output::print_json(n, loaded.fs, &warnings, analysis.fields);
    }
    let mut rows = vec![(
        "wrote".to_string(),
        format!(
            "{}/report.md, summary.json, imu.yaml and {} figures",
            args.output,
            2 * loaded.channels.len()
        ),
    )];
    rows.extend(
        analysis
            .best_models
            .into_iter()
            .map(|(name, best)| (name, format!("best model {best}"))),
    );
    output::print_table(&rows, &warnings)
}
