//! `so psd`: periodogram or Welch PSD equal to scipy.signal's for the same arguments
//! (docs/theory.md §4.3), optionally with its chi-square band and a model's theoretical PSD on the
//! same grid.

use anyhow::Result;
use clap::{Args, ValueEnum};
use serde_json::{Map, json};
use so_core::Model;
use so_spectral::{
    Detrend, PeriodogramParams, Scaling, Sides, SpectralLine, Spectrum, WelchParams, WelchPlan,
    WindowKind, WindowSpec, periodogram, significant_lines,
};

use crate::commands::channels::{self, ChannelReport};
use crate::failure::bad_input;
use crate::input::InputArgs;
use crate::output::number;

/// PSD estimators.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Method {
    /// One windowed segment (scipy.signal.periodogram; default window boxcar).
    Periodogram,
    /// Averaged overlapping segments (scipy.signal.welch; default window hann).
    Welch,
}

/// Arguments of `so psd`.
#[derive(Args, Debug)]
pub struct PsdArgs {
    #[command(flatten)]
    input: InputArgs,
    /// Estimator.
    #[arg(long, value_enum, default_value_t = Method::Welch)]
    method: Method,
    /// Window (periodic, as scipy get_window): boxcar, hann, hamming, blackman, bartlett, welch,
    /// kaiser:BETA, tukey:ALPHA, …
    #[arg(long)]
    window: Option<String>,
    /// Segment length (Welch; default 256, as scipy).
    #[arg(long)]
    nperseg: Option<usize>,
    /// Overlap in samples (Welch; default nperseg/2).
    #[arg(long)]
    noverlap: Option<usize>,
    /// FFT length (default: the segment length).
    #[arg(long)]
    nfft: Option<usize>,
    /// Detrending of each segment: none, constant, linear.
    #[arg(long, default_value = "constant")]
    detrend: String,
    /// density (u²/Hz) or spectrum (u²).
    #[arg(long, default_value = "density")]
    scaling: String,
    /// Two-sided spectrum (fftfreq order, as scipy with return_onesided=False).
    #[arg(long)]
    two_sided: bool,
    /// Add the chi-square confidence band at this level (Welch, density or spectrum).
    #[arg(long, allow_hyphen_values = true)]
    ci: Option<f64>,
    /// Add this model's theoretical PSD on the same grid (`theory` key).
    #[arg(long)]
    model: Option<String>,
}

fn estimate(args: &PsdArgs, x: &[f64], fs: f64) -> Result<(Spectrum, WelchPlan)> {
    let detrend: Detrend = args.detrend.parse()?;
    let scaling: Scaling = args.scaling.parse()?;
    let sides = if args.two_sided {
        Sides::TwoSided
    } else {
        Sides::OneSided
    };
    let default_window = match args.method {
        Method::Welch => WindowKind::Hann,
        Method::Periodogram => WindowKind::Boxcar,
    };
    let kind = match &args.window {
        Some(name) => name.parse::<WindowKind>()?,
        None => default_window,
    };
    let window = WindowSpec::periodic(kind);
    let params = match args.method {
        Method::Welch => {
            let params = WelchParams {
                window,
                nperseg: args.nperseg,
                noverlap: args.noverlap,
                nfft: args.nfft,
                detrend,
                scaling,
                sides,
                fs,
                ..WelchParams::default()
            };
            let nperseg = params.nperseg.unwrap_or(256);
            if nperseg > x.len() {
                return Err(bad_input(format!(
                    "--nperseg {nperseg} is larger than the {} samples of the input",
                    x.len()
                )));
            }
            params
        }
        Method::Periodogram => {
            if args.nperseg.is_some() || args.noverlap.is_some() {
                return Err(bad_input(
                    "--nperseg and --noverlap apply to --method welch only",
                ));
            }
            let params = PeriodogramParams {
                window,
                nfft: args.nfft,
                detrend,
                scaling,
                sides,
                fs,
            };
            let plan = WelchPlan::new(&params.welch_params(x.len()))?;
            return Ok((periodogram(x, &params)?, plan));
        }
    };
    let mut plan = WelchPlan::new(&params)?;
    let spectrum = plan.process(x)?;
    Ok((spectrum, plan))
}

/// Runs `so psd`.
pub fn run(args: &PsdArgs, json: bool) -> Result<()> {
    let model: Option<Model> = args.model.as_deref().map(str::parse).transpose()?;
    channels::run(&args.input, json, |series, fs| {
        let (spectrum, plan) = estimate(args, &series.values, fs)?;
        let mut warnings = Vec::new();
        let band = args
            .ci
            .map(|level| spectrum.confidence_interval(level))
            .transpose()?;
        let theory = match &model {
            Some(model) => {
                let dt = 1.0 / fs;
                // Non-stationary components and spectral lines fail here, with their own message.
                model.psd(0.0, dt)?;
                let mut values = vec![0.0; spectrum.psd.len()];
                plan.theoretical_into(|f| model.psd(f, dt).unwrap_or(f64::NAN), &mut values)?;
                Some(values)
            }
            None => None,
        };
        let mut fields = Map::new();
        fields.insert(
            "method".into(),
            json!(match args.method {
                Method::Welch => "welch",
                Method::Periodogram => "periodogram",
            }),
        );
        fields.insert("window".into(), json!(spectrum.window));
        fields.insert("scaling".into(), json!(spectrum.scaling.to_string()));
        fields.insert("two_sided".into(), json!(spectrum.sides == Sides::TwoSided));
        fields.insert("segments".into(), json!(spectrum.n_segments));
        fields.insert("edf".into(), json!(spectrum.edf));
        fields.insert("freq".into(), json!(spectrum.freq));
        fields.insert("psd".into(), json!(spectrum.psd));
        let mut header = vec!["freq [Hz]".to_string(), "psd".to_string()];
        if let Some((lo, hi)) = &band {
            fields.insert("ci_low".into(), json!(lo));
            fields.insert("ci_high".into(), json!(hi));
            header.extend(["ci_low".into(), "ci_high".into()]);
        }
        if let Some(values) = &theory {
            fields.insert("theory".into(), json!(values));
            header.push("theory".into());
        }
        if spectrum.n_segments == 0 {
            warnings.push("no complete segment: the PSD is empty".into());
        }
        let mut table = vec![header];
        for i in 0..spectrum.freq.len() {
            let mut row = vec![number(spectrum.freq[i]), number(spectrum.psd[i])];
            if let Some((lo, hi)) = &band {
                row.extend([number(lo[i]), number(hi[i])]);
            }
            if let Some(values) = &theory {
                row.push(number(values[i]));
            }
            table.push(row);
        }
        Ok(ChannelReport {
            fields,
            table,
            warnings,
        })
    })
}

/// Warnings for `lines` ([`significant_lines`]): no broadband noise model represents a periodic
/// component, so a fit without a resonator compromises over the scales the line touches.
/// The strongest [`SHOWN_LINES`] get one each; a last one counts the rest.
pub(crate) fn warnings_for_lines(lines: &[SpectralLine]) -> Vec<String> {
    let mut warnings: Vec<String> = lines
        .iter()
        .take(SHOWN_LINES)
        .map(|line| {
            format!(
                "spectral line at {} Hz ({}–{} Hz, PSD {:.1}× its neighbourhood, {:.2} % of the variance): a periodic component (vibration, resonance, interference) that no broadband noise term represents; a fit without a resonator compromises over the scales near τ = {} s, so noise density and random walk may be off there (see so psd; notch it out, or model it with an AR(2) term, which so analyze adds to its candidates)",
                number(line.peak),
                number(line.band.0),
                number(line.band.1),
                line.ratio,
                100.0 * line.fraction,
                number(0.5 / line.peak),
            )
        })
        .collect();
    if lines.len() > SHOWN_LINES {
        warnings.push(format!(
            "{} weaker spectral lines not listed (so psd shows them)",
            lines.len() - SHOWN_LINES
        ));
    }
    warnings
}

/// [`warnings_for_lines`] of the significant lines of `x` sampled every `dt` s.
pub(crate) fn line_warnings(x: &[f64], dt: f64) -> Result<Vec<String>> {
    Ok(warnings_for_lines(&significant_lines(x, 1.0 / dt)?))
}

/// Lines warned about one by one.
const SHOWN_LINES: usize = 3;
