//! `so wv`: the Haar MODWT wavelet variance with intervals (docs/theory.md §4.6–4.8).
//!
//! Classical WV with η3 intervals on a raw single-channel input is computed by the streaming
//! estimator: memory ≈ 2^J values whatever N. A plain raw f64 file of at least
//! [`IN_PLACE_MIN`] samples is read in place instead (a memory map, no copy of the record)
//! by the in-memory engine ([`wavelet_variance_into`]: two passes on two threads whatever J,
//! ≈ 12 MB of buffers at 10⁸ samples); its ν̂² equal the streamed ones to rounding. On an
//! input of unknown length (stdin) J is capped at [`STREAM_LEVELS`] unless `--levels` says
//! otherwise (2^24 values = 128 MiB), with a warning when the default J of the record would
//! have been larger. Robust, Gaussian-interval and text inputs are computed in memory.

use anyhow::Result;
use clap::{Args, ValueEnum};
use serde_json::{Map, Value, json};
use so_core::Model;
use so_wavelet::theory::model_wv;
use so_wavelet::wv::robust::R_OPTIMIZE_TOL;
use so_wavelet::wv::{
    BiweightConstant, IntervalKind, LevelComparison, RobustConfig, RobustEstimator, WvAccumulator,
    WvConfig, WvEstimate, compare_classical_robust, default_levels, max_levels, wavelet_variance,
    wavelet_variance_into,
};

use crate::commands::channels::{self, ChannelReport};
use crate::input::{self, InputArgs};
use crate::output::{self, number};

/// Largest J of the streaming estimator on an input of unknown length.
pub const STREAM_LEVELS: usize = 24;

/// Fewest samples of a raw f64 file that is read in place (see the module doc). Below it the
/// streamed estimate takes milliseconds, and a small file keeps the bits of the same samples
/// streamed from a bag or standard input (the two engines sum in different orders: ≈ 1e-15
/// relative apart).
pub const IN_PLACE_MIN: usize = 1 << 18;

/// Interval kinds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Interval {
    /// Chi-square with η3 = max(M_j/2^j, 1) degrees of freedom (the reference behaviour);
    /// robust: chi-square with the robust estimator's own equivalent degrees of freedom.
    Eta3,
    /// Gaussian asymptotic from the coefficients' autocovariance (in memory).
    Gaussian,
    /// The peer tools' intervals (robust: gmwm's η3 widened by sqrt(1/efficiency)).
    Reference,
}

/// Robust estimators.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Estimator {
    /// Tukey's biweight with the reference (gmwm/wv) tuning convention.
    Biweight,
    /// Tukey's biweight with the corrected-efficiency tuning constant.
    BiweightCorrected,
    /// Huber's Proposal 2.
    Huber,
}

/// Arguments of `so wv`.
#[derive(Args, Debug)]
pub struct WvArgs {
    #[command(flatten)]
    input: InputArgs,
    /// Robust M-estimator of scale instead of the mean of squares.
    #[arg(long)]
    robust: bool,
    /// Target Gaussian efficiency of the robust estimator, in (0, 1).
    #[arg(long, default_value_t = 0.6, requires = "robust")]
    efficiency: f64,
    /// Robust estimator.
    #[arg(long, value_enum, default_value_t = Estimator::Biweight, requires = "robust")]
    estimator: Estimator,
    /// Interval level: 1 − alpha coverage (default 0.05, i.e. 95 %).
    #[arg(long, default_value_t = 0.05, allow_hyphen_values = true)]
    alpha: f64,
    /// Interval kind.
    #[arg(long, value_enum, default_value_t = Interval::Eta3)]
    interval: Interval,
    /// Number of levels J (default floor(log2 N) − 1).
    #[arg(long)]
    levels: Option<usize>,
    /// Add this model's theoretical WV at the same scales (`theory` key).
    #[arg(long)]
    model: Option<String>,
}

fn config(args: &WvArgs, dt: f64) -> WvConfig {
    let estimator = match args.estimator {
        Estimator::Biweight => RobustEstimator::Biweight {
            constant: BiweightConstant::Reference,
            tolerance: R_OPTIMIZE_TOL,
        },
        Estimator::BiweightCorrected => RobustEstimator::Biweight {
            constant: BiweightConstant::Corrected,
            tolerance: R_OPTIMIZE_TOL,
        },
        Estimator::Huber => RobustEstimator::Huber,
    };
    WvConfig {
        levels: args.levels,
        dt,
        alpha: args.alpha,
        interval: match args.interval {
            Interval::Eta3 => IntervalKind::Eta3,
            Interval::Gaussian => IntervalKind::Gaussian,
            Interval::Reference => IntervalKind::Reference,
        },
        robust: args.robust.then_some(RobustConfig {
            estimator,
            efficiency: args.efficiency,
            ..RobustConfig::default()
        }),
    }
}

fn report(
    estimate: &WvEstimate,
    theory: Option<Vec<f64>>,
    mut warnings: Vec<String>,
) -> ChannelReport {
    let scales: Vec<Value> = estimate
        .levels
        .iter()
        .enumerate()
        .map(|(i, l)| {
            let mut scale = json!({
                "j": l.j, "m": l.m, "width": l.width, "tau": l.tau, "wv": l.wv,
                "ci_low": l.ci_low, "ci_high": l.ci_high, "coefficients": l.coefficient_count,
            });
            if let Some(t) = &theory {
                scale["theory"] = json!(t[i]);
            }
            scale
        })
        .collect();
    if estimate
        .levels
        .iter()
        .any(|l| !(l.wv.is_finite() && l.ci_low.is_finite() && l.ci_high.is_finite()))
    {
        warnings.push("a level's value or interval could not be computed and is null".into());
    }
    let mut fields = Map::new();
    fields.insert("robust".into(), json!(estimate.robust));
    fields.insert("alpha".into(), json!(estimate.alpha));
    if let Some(c) = estimate.tuning_constant {
        fields.insert("tuning_constant".into(), json!(c));
    }
    fields.insert("scales".into(), Value::Array(scales));
    let mut header: Vec<String> = ["j", "m", "tau [s]", "wv", "ci_low", "ci_high"]
        .map(String::from)
        .to_vec();
    if theory.is_some() {
        header.push("theory".into());
    }
    let mut table = vec![header];
    for (i, l) in estimate.levels.iter().enumerate() {
        let mut row = vec![
            l.j.to_string(),
            l.m.to_string(),
            number(l.tau),
            number(l.wv),
            number(l.ci_low),
            number(l.ci_high),
        ];
        if let Some(t) = &theory {
            row.push(number(t[i]));
        }
        table.push(row);
    }
    ChannelReport {
        fields,
        table,
        warnings,
    }
}

/// The warning of a classical-against-robust comparison that flags a level
/// ([`compare_classical_robust`], default biweight, family-wise 5 %), empty for a record that
/// looks clean. `robust_in_use`: the command already uses the robust WV.
pub(crate) fn contamination_warnings(
    x: &[f64],
    dt: f64,
    robust_in_use: bool,
) -> Result<Vec<String>> {
    let levels = default_levels(x.len());
    if levels == 0 {
        return Ok(Vec::new());
    }
    let compared = compare_classical_robust(x, levels, &RobustConfig::default(), 0.05)?;
    let flagged: Vec<_> = compared.iter().filter(|l| l.flagged).collect();
    if flagged.is_empty() {
        return Ok(Vec::new());
    }
    // The first few levels say where; the count says how far it reaches.
    const SHOWN: usize = 4;
    let list = |f: &dyn Fn(&LevelComparison) -> String| {
        flagged
            .iter()
            .take(SHOWN)
            .map(|l| f(l))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut taus = list(&|l| format!("{} s", output::nominal((1u64 << (l.j - 1)) as f64 * dt)));
    if flagged.len() > SHOWN {
        taus += &format!(" and {} more levels", flagged.len() - SHOWN);
    }
    let ratios = list(&|l| format!("{:.2}", l.classical / l.robust));
    let zs = list(&|l| format!("{:.1}", l.z));
    let advice = if robust_in_use {
        "the robust WV is in use"
    } else {
        "consider --robust"
    };
    Ok(vec![format!(
        "contamination suspected at τ = {taus} (classical/robust WV {ratios}; z = {zs}, beyond their joint 95 % bound); {advice}"
    )])
}

fn theory(model: Option<&Model>, levels: usize, dt: f64) -> Result<Option<Vec<f64>>> {
    Ok(match model {
        Some(m) => Some(model_wv(m, levels, dt)?),
        None => None,
    })
}

/// Runs `so wv`.
pub fn run(args: &WvArgs, json: bool) -> Result<()> {
    let model: Option<Model> = args.model.as_deref().map(str::parse).transpose()?;
    let streamable = input::is_raw_or_bag(&args.input)
        && !args.robust
        && matches!(args.interval, Interval::Eta3 | Interval::Reference);
    if streamable && in_place(args, model.as_ref(), json)? {
        return Ok(());
    }
    if !streamable {
        return channels::run(&args.input, json, |series, fs| {
            let config = config(args, 1.0 / fs);
            // Independent passes over the record: the second core takes the contamination
            // check while the first runs the estimate's serial level passes.
            let (estimate, warnings) = rayon::join(
                || wavelet_variance(&series.values, &config),
                || contamination_warnings(&series.values, 1.0 / fs, args.robust),
            );
            let estimate = estimate?;
            let warnings = warnings?;
            let theory = theory(model.as_ref(), estimate.levels.len(), 1.0 / fs)?;
            Ok(report(&estimate, theory, warnings))
        });
    }
    let mut stream = input::stream(&args.input)?;
    let mut warnings = Vec::new();
    let capacity = match (args.levels, stream.len_hint()) {
        (Some(levels), _) => levels,
        (None, Some(n)) => default_levels(n as usize).max(1),
        (None, None) => STREAM_LEVELS,
    };
    let mut accumulator = WvAccumulator::new(capacity)?;
    let mut chunk = Vec::with_capacity(input::CHUNK);
    while stream.next_chunk(&mut chunk)? {
        accumulator.push(&chunk)?;
    }
    input::check_length(&stream.name, accumulator.len())?;
    let (n, all) = accumulator.finish_available()?;
    let levels = match args.levels {
        Some(levels) if levels > all.len() => {
            return Err(so_wavelet::WaveletError::TooManyLevels {
                levels,
                max: all.len(),
                n,
            }
            .into());
        }
        Some(levels) => levels,
        None => {
            let wanted = default_levels(n);
            if wanted > capacity {
                warnings.push(format!(
                    "streamed input of unknown length: {capacity} levels computed of the default {wanted}; pass --levels {wanted} for all (needs about {} MiB)",
                    (8u64 << wanted) >> 20
                ));
            }
            wanted.min(capacity)
        }
    };
    let dt = 1.0 / stream.fs;
    let estimate = WvEstimate::from_classical(&all[..levels], n, dt, args.alpha)?;
    let theory = theory(model.as_ref(), levels, dt)?;
    let mut all_warnings = std::mem::take(&mut stream.warnings);
    all_warnings.extend(warnings);
    let channel = report(&estimate, theory, all_warnings);
    emit(n, stream.fs, channel, json)
}

/// The classical estimate of a plain raw f64 file of at least [`IN_PLACE_MIN`] samples, read
/// in place (module doc); false, with nothing printed, for any other input and for a record
/// the estimator refuses (a NaN, J out of range), which the streamed path then reports as
/// before.
fn in_place(args: &WvArgs, model: Option<&Model>, json: bool) -> Result<bool> {
    let Some((map, fs)) = input::map_f64(&args.input) else {
        return Ok(false);
    };
    let x = map.samples();
    let n = x.len();
    let levels = args.levels.unwrap_or_else(|| default_levels(n));
    if n < IN_PLACE_MIN || levels == 0 || levels > max_levels(n) {
        return Ok(false);
    }
    let mut wv = vec![0.0; levels];
    if wavelet_variance_into(&mut WvAccumulator::new(levels)?, x, &mut wv).is_err() {
        return Ok(false);
    }
    let dt = 1.0 / fs;
    let estimate = WvEstimate::from_classical(&wv, n, dt, args.alpha)?;
    let theory = theory(model, levels, dt)?;
    emit(n, fs, report(&estimate, theory, Vec::new()), json)?;
    Ok(true)
}

fn emit(n: usize, fs: f64, channel: ChannelReport, json: bool) -> Result<()> {
    if json {
        output::print_json(n as u64, fs, &channel.warnings, channel.fields)
    } else {
        output::print_rows(&channel.table, &channel.warnings)
    }
}
