//! `so fit` and `so select`: GMWM identification of a composite model from the Haar wavelet
//! variance (docs/theory.md §5), with sandwich intervals, the J-test and the WIC ranking.

use anyhow::Result;
use clap::{Args, ValueEnum};
use serde_json::{Map, Value, json};
use so_core::ModelSpec;
use so_gmwm::{
    Chosen, FitWarning, GmwmConfig, GmwmFit, ReferenceCovariance, Selection, Weighting, WvMoments,
    fit, select, sub_models,
};
use so_wavelet::wv::RobustConfig;

use crate::commands::channels::{self, ChannelReport};
use crate::commands::psd::line_warnings;
use crate::commands::wv::contamination_warnings;
use crate::failure::bad_input;
use crate::input::InputArgs;
use crate::output::number;

/// Weighting matrices Ω.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Omega {
    /// Diagonal inverse variances of ν̂.
    Diagonal,
    /// Two-step efficient Ω = V̂⁻¹.
    Efficient,
}

/// Options shared by `so fit` and `so select`.
#[derive(Args, Debug)]
pub struct GmwmOptions {
    /// Fit the robust (biweight) wavelet variance with its own Ω.
    #[arg(long)]
    pub robust: bool,
    /// Target Gaussian efficiency of the robust estimator, in (0, 1) (docs/cli.md: the
    /// trade-off between variance on clean data and resistance).
    #[arg(long, default_value_t = 0.6, requires = "robust")]
    pub efficiency: f64,
    /// Number of wavelet levels J (default floor(log2 N)).
    #[arg(long)]
    pub levels: Option<usize>,
    /// Seed of the multi-start perturbations.
    #[arg(long, default_value_t = 0x5eed)]
    pub seed: u64,
    /// Interval significance level (0.05: 95 % intervals).
    #[arg(long, default_value_t = 0.05, allow_hyphen_values = true)]
    pub alpha: f64,
}

/// Arguments of `so fit`.
#[derive(Args, Debug)]
pub struct FitArgs {
    #[command(flatten)]
    input: InputArgs,
    /// Model structure to fit, e.g. "WN+RW+2*GM" (values, if given, are ignored).
    #[arg(long)]
    model: String,
    /// Weighting matrix.
    #[arg(long, value_enum, default_value_t = Omega::Diagonal)]
    omega: Omega,
    #[command(flatten)]
    options: GmwmOptions,
    /// Also print Kalibr's noise_density / random_walk from the fitted WN and RW.
    #[arg(long)]
    kalibr: bool,
}

/// Arguments of `so select`.
#[derive(Args, Debug)]
pub struct SelectArgs {
    #[command(flatten)]
    input: InputArgs,
    /// Candidate structures separated by `;`, e.g. "WN+RW;WN+GM+RW".
    #[arg(long, conflicts_with = "max_model")]
    candidates: Option<String>,
    /// Every sub-model of this largest structure is a candidate, e.g. "3*GM+WN+RW+QN+DR".
    #[arg(long)]
    max_model: Option<String>,
    #[command(flatten)]
    options: GmwmOptions,
}

/// ν̂ of a channel. The classical fit needs no data-based covariance beyond the η3 widths of
/// its first step (the inference uses the model-implied V, selection a reference model's), so
/// the O(N·J) spectral V̂ is computed for the robust WV only.
pub(crate) fn moments(x: &[f64], fs: f64, options: &GmwmOptions) -> Result<WvMoments> {
    Ok(if options.robust {
        let robust = RobustConfig {
            efficiency: options.efficiency,
            ..RobustConfig::default()
        };
        WvMoments::from_series(x, 1.0 / fs, options.levels, Some(robust))?
    } else {
        WvMoments::from_series_eta3(x, 1.0 / fs, options.levels)?
    })
}

pub(crate) fn config(options: &GmwmOptions, weighting: Weighting) -> GmwmConfig {
    GmwmConfig {
        weighting,
        alpha: options.alpha,
        seed: options.seed,
        ..GmwmConfig::default()
    }
}

/// The docs/cli.md `fit` object.
pub(crate) fn fit_json(fit: &GmwmFit) -> Map<String, Value> {
    let components: Vec<Value> = fit
        .components
        .iter()
        .map(|c| {
            let entry = |list: &[so_gmwm::ParamEstimate]| -> Map<String, Value> {
                list.iter()
                    .map(|p| {
                        (
                            p.name.clone(),
                            json!({"value": p.value, "se": p.se, "ci_low": p.ci_low, "ci_high": p.ci_high}),
                        )
                    })
                    .collect()
            };
            json!({"name": c.name, "params": entry(&c.params), "derived": entry(&c.derived)})
        })
        .collect();
    let mut components = components;
    for w in &fit.warnings {
        if let FitWarning::NotIdentified(e) = w
            && let Some(Value::Object(c)) = components.get_mut(e.component)
        {
            c.insert(
                "not_identified".into(),
                json!({"equivalent_to": e.limit.to_string(), "ratio": e.ratio, "level": e.level}),
            );
        }
    }
    let mut fields = Map::new();
    fields.insert("model".into(), json!(fit.model.to_string()));
    fields.insert("components".into(), Value::Array(components));
    fields.insert("objective".into(), json!(fit.objective));
    fields.insert(
        "j_test".into(),
        fit.j_test.map_or(
            Value::Null,
            |t| json!({"stat": t.stat, "df": t.df, "p_value": t.p_value}),
        ),
    );
    fields.insert("wic".into(), json!(fit.wic));
    fields.insert("converged".into(), json!(fit.converged));
    fields.insert("iterations".into(), json!(fit.iterations));
    fields.insert("gradient_norm".into(), json!(fit.gradient_norm));
    fields.insert("condition_number".into(), json!(fit.condition_number));
    fields.insert(
        "weighting".into(),
        json!(if fit.weighting == Weighting::Efficient {
            "efficient"
        } else {
            "diagonal"
        }),
    );
    fields.insert("empirical_wv".into(), json!(fit.empirical_wv));
    fields.insert("fitted_wv".into(), json!(fit.fitted_wv));
    fields
}

fn fit_table(fit: &GmwmFit) -> Vec<Vec<String>> {
    let mut table = vec![
        ["component", "parameter", "value", "ci_low", "ci_high"]
            .map(String::from)
            .to_vec(),
    ];
    for (i, c) in fit.components.iter().enumerate() {
        for p in c.params.iter().chain(&c.derived) {
            table.push(vec![
                format!("{}[{i}]", c.name),
                p.name.clone(),
                number(p.value),
                number(p.ci_low),
                number(p.ci_high),
            ]);
        }
    }
    table.push(vec!["model".into(), fit.model.to_string()]);
    table.push(vec!["objective".into(), number(fit.objective)]);
    table.push(vec!["wic".into(), number(fit.wic)]);
    if let Some(t) = fit.j_test {
        table.push(vec![
            "J-test".into(),
            format!(
                "T = {}, df = {}, p = {}",
                number(t.stat),
                t.df,
                number(t.p_value)
            ),
        ]);
    }
    table.push(vec![
        "converged".into(),
        format!("{} ({} iterations)", fit.converged, fit.iterations),
    ]);
    table
}

/// The common Ω's source, as the reports say it.
pub(crate) fn reference_text(selection: &Selection) -> String {
    match &selection.reference {
        ReferenceCovariance::Model(spec) => {
            format!(
                "diagonal Ω = diag(V(θ̂))⁻¹ of the reference model {spec}, the same for every candidate"
            )
        }
        ReferenceCovariance::Data(why) => {
            format!("diagonal Ω from the data's V̂ (the reference model could not be used: {why})")
        }
    }
}

/// The selected model of `so select` and `so analyze` ([`Selection::refit_best`] with the
/// options' diagonal-Ω configuration).
pub(crate) fn selected_fit<'a>(
    selection: &'a Selection,
    moments: &WvMoments,
    options: &GmwmOptions,
) -> Option<Chosen<'a>> {
    selection.refit_best(moments, &config(options, Weighting::Diagonal))
}

/// The ranking rows as JSON (docs/cli.md `ranking`, plus each row's equivalent candidates).
pub(crate) fn ranking_json(selection: &Selection) -> Value {
    Value::Array(
        selection
            .ranking
            .iter()
            .map(|c| {
                let equivalent: Vec<Value> = c
                    .equivalent
                    .iter()
                    .map(|r| json!({"model": r.from.to_string(), "steps": r.steps.iter().map(|s| s.to_string()).collect::<Vec<_>>()}))
                    .collect();
                match &c.fit {
                    Ok(f) => json!({"model": c.spec.to_string(), "wic": f.wic, "objective": f.objective, "converged": f.converged, "equivalent": equivalent}),
                    Err(e) => json!({"model": c.spec.to_string(), "wic": null, "objective": null, "error": e.to_string(), "equivalent": equivalent}),
                }
            })
            .collect(),
    )
}

/// The `best` object: the refit's `fit` fields, and under `selection` the ranking row's WIC
/// and objective with the Ω they were computed under.
pub(crate) fn best_json(
    selection: &Selection,
    fit: &GmwmFit,
    row: (f64, f64),
) -> Map<String, Value> {
    let mut best = fit_json(fit);
    best.insert(
        "selection".into(),
        json!({"rank": 1, "wic": row.0, "objective": row.1, "omega": reference_text(selection)}),
    );
    best
}

pub(crate) fn fit_warnings(fit: &GmwmFit) -> Vec<String> {
    fit.warnings.iter().map(|w| w.to_string()).collect()
}

/// Runs `so fit`.
pub fn run_fit(args: &FitArgs, json: bool) -> Result<()> {
    let spec: ModelSpec = args.model.parse()?;
    let weighting = match args.omega {
        Omega::Diagonal => Weighting::Diagonal,
        Omega::Efficient => Weighting::Efficient,
    };
    channels::run(&args.input, json, |series, fs| {
        // The contamination check after the fit, not beside it: each holds two series-long
        // buffers (the check's coefficients, the model covariance's variogram), and both at
        // once put N = 10⁷ at 405 MB instead of 365 MB; side by side saved no wall time at
        // 10⁶ on the loaded 2 cores (0.28–0.40 s against 0.29–0.34 s), and each uses both
        // cores on its own.
        let moments = moments(&series.values, fs, &args.options)?;
        let fit = fit(
            &spec.structure(),
            &moments,
            &config(&args.options, weighting),
        )?;
        let contamination = contamination_warnings(&series.values, 1.0 / fs, args.options.robust);
        let mut fields = fit_json(&fit);
        let mut table = fit_table(&fit);
        if args.kalibr {
            let k = fit.kalibr();
            fields.insert(
                "kalibr".into(),
                json!({"noise_density": k.noise_density, "random_walk": k.random_walk}),
            );
            let show = |v: Option<f64>| v.map_or("-".into(), number);
            table.push(vec!["kalibr noise_density".into(), show(k.noise_density)]);
            table.push(vec!["kalibr random_walk".into(), show(k.random_walk)]);
        }
        let mut warnings = fit_warnings(&fit);
        warnings.extend(contamination?);
        warnings.extend(line_warnings(&series.values, 1.0 / fs)?);
        Ok(ChannelReport {
            fields,
            table,
            warnings,
        })
    })
}

/// Runs `so select`.
pub fn run_select(args: &SelectArgs, json: bool) -> Result<()> {
    let candidates: Vec<ModelSpec> = match (&args.candidates, &args.max_model) {
        (Some(list), None) => list
            .split(';')
            .filter(|s| !s.trim().is_empty())
            .map(|s| s.parse::<ModelSpec>().map(|spec| spec.structure()))
            .collect::<Result<_, _>>()?,
        (None, Some(largest)) => sub_models(&largest.parse::<ModelSpec>()?)?,
        _ => {
            return Err(bad_input(
                "give --candidates \"SPEC;SPEC;...\" or --max-model SPEC",
            ));
        }
    };
    channels::run(&args.input, json, |series, fs| {
        let moments = moments(&series.values, fs, &args.options)?;
        let selection = select(
            &candidates,
            &moments,
            &config(&args.options, Weighting::Diagonal),
        )?;
        let chosen = selected_fit(&selection, &moments, &args.options)
            .ok_or_else(|| bad_input("no candidate could be fitted"))?;
        let mut warnings = chosen.warnings.clone();
        let mut fields = Map::new();
        fields.insert("ranking".into(), ranking_json(&selection));
        fields.insert(
            "best".into(),
            Value::Object(best_json(
                &selection,
                &chosen.fit,
                (chosen.row.wic, chosen.row.objective),
            )),
        );
        let mut table = vec![
            ["rank", "model", "wic", "objective", "equivalent candidates"]
                .map(String::from)
                .to_vec(),
        ];
        for (i, c) in selection.ranking.iter().enumerate().take(20) {
            let (wic, objective) = match &c.fit {
                Ok(f) => (number(f.wic), number(f.objective)),
                Err(e) => ("-".into(), e.to_string()),
            };
            let also = if c.equivalent.is_empty() {
                String::new()
            } else {
                format!(
                    "also: {}",
                    c.equivalent
                        .iter()
                        .map(|r| r.from.to_string())
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            };
            table.push(vec![
                (i + 1).to_string(),
                c.spec.to_string(),
                wic,
                objective,
                also,
            ]);
        }
        table.push(vec![]);
        table.push(vec![
            "selected".into(),
            format!(
                "{} (rank 1: WIC {}, objective {} under the {})",
                chosen.row.model.spec().structure(),
                number(chosen.row.wic),
                number(chosen.row.objective),
                reference_text(&selection)
            ),
        ]);
        table.push(vec![
            "its fit".into(),
            "as so fit --model: own two-step Ω, intervals and J-test from its V(θ̂)".into(),
        ]);
        table.extend(fit_table(&chosen.fit));
        if selection.ranking.len() > 20 {
            warnings.push(format!(
                "{} candidates: the table shows the best 20 (all in --json)",
                selection.ranking.len()
            ));
        }
        Ok(ChannelReport {
            fields,
            table,
            warnings,
        })
    })
}
