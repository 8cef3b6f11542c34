//! `so demo`: the main job of the README on generated data (no download needed).
//!
//! `so demo tilt` runs the Kalman-filter demo of docs/theory.md §8 (so-kf). `so demo` (or
//! `so demo gyro`) simulates four hours of a MEMS gyro at 100 Hz in deg/s (ARW 0.3 deg/√h, bias
//! instability 5 deg/h, RRW 10 deg/h/√h), shows its Allan deviation against the model, and runs
//! the `so analyze` workflow on it (WIC selection, GMWM fit, figures, report).

use anyhow::Result;
use clap::{Args, ValueEnum};
use serde_json::{Map, Value, json};
use so_core::{Model, simulate};
use so_wavelet::allan::{AllanParams, allan};
use so_wavelet::theory::model_av;

use std::path::Path;

use crate::commands::analyze::{Candidates, DEFAULT_MAX_MODEL, Physical, write_analysis};
use crate::commands::fit::GmwmOptions;
use crate::commands::stats::Moments;
use crate::input::{Loaded, Series};
use crate::output::{self, number};

/// Which demo to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Default)]
pub enum DemoKind {
    /// A simulated MEMS gyro: model, simulation and its summary.
    #[default]
    Gyro,
    /// The 1-D accelerometer-on-Earth Kalman filter (Schuler loop, docs/theory.md §8).
    Tilt,
}

/// Arguments of `so demo`.
#[derive(Args, Debug)]
pub struct DemoArgs {
    /// The demo to run.
    #[arg(value_enum, default_value_t = DemoKind::Gyro)]
    kind: DemoKind,
    /// Seed of the simulation.
    #[arg(long, default_value_t = 42)]
    seed: u64,
    /// Length of the simulated gyro record in hours.
    #[arg(long, default_value_t = 4.0)]
    hours: f64,
    /// Tilt demo: also write the estimation errors of δp, δv, ψ with their ±3σ band to this SVG.
    #[arg(long)]
    plot: Option<String>,
    /// Directory for the gyro demo's analysis report (figures, report.md, imu.yaml).
    #[arg(short = 'o', long, default_value = "so-demo-report")]
    output: String,
}

const FS: f64 = 100.0;
/// deg/√h, deg/h, deg/h/√h: a tactical-grade MEMS gyro whose three terms each dominate a
/// decade of τ within a few hours (WN below ~30 s, BI to ~1000 s, RRW above).
const ARW: f64 = 0.3;
const BIAS_INSTABILITY: f64 = 5.0;
const RRW: f64 = 10.0;

/// The demo gyro in per-sample units of deg/s (docs/theory.md §0.5, §0.6): `σ² = N²/Δt`,
/// `γ² = K²Δt`, B as the flicker coefficient over 1..1000 s.
pub fn demo_gyro_model() -> Model {
    let dt = 1.0 / FS;
    let n = ARW / 60.0;
    let b = BIAS_INSTABILITY / 3600.0;
    let k = RRW / 216_000.0;
    format!("WN({})+BI({},1,3000)+RW({})", n * n / dt, b, k * k * dt)
        .parse()
        .expect("the demo model is valid")
}

/// Runs `so demo`.
pub fn run(args: &DemoArgs, json: bool) -> Result<()> {
    match args.kind {
        DemoKind::Gyro => gyro(args.seed, args.hours, &args.output, json),
        DemoKind::Tilt => tilt(args.seed, args.plot.as_deref(), json),
    }
}

/// Length of the simulated static sensor records the tilt demo identifies its models from \[s\].
const STATIC_RECORD_S: f64 = 48.0 * 3600.0;

fn tilt(seed: u64, plot: Option<&str>, json: bool) -> Result<()> {
    let mut config = so_kf::tilt::TiltDemoConfig::reference()?;
    config.seed = seed;
    // The identified-model filter: record each sensor at rest, fit the WN+GM structure by
    // GMWM, and build the filter from the fits. The record is 48 h (48 correlation times):
    // with the 8 h of the demo run the 1-h Gauss-Markov bias is not identifiable (the fit runs
    // to a random-walk-like T_c ~ 1e10 s and does not converge).
    let samples = (STATIC_RECORD_S / config.dt) as usize;
    let fitted = |model: &Model, stream: u64| -> Result<Model> {
        let x = simulate(model, samples, config.dt, seed ^ (0x5eed_0000 + stream))?;
        let moments = so_gmwm::WvMoments::from_series(&x, config.dt, None, None)?;
        let fit = so_gmwm::fit(&"WN+GM".parse()?, &moments, &so_gmwm::GmwmConfig::default())?;
        if !fit.converged {
            return Err(anyhow::anyhow!(
                "the GMWM fit of the demo sensor did not converge"
            ));
        }
        Ok(fit.model)
    };
    let (accel_fit, gyro_fit) = (fitted(&config.accel, 1)?, fitted(&config.gyro, 2)?);
    let candidates = [(
        format!("GMWM fit: accel {accel_fit}; gyro {gyro_fit}"),
        accel_fit,
        gyro_fit,
    )];
    let report = so_kf::tilt::tilt_demo_with(&config, &candidates)?;
    if let Some(path) = plot {
        write_tilt_plot(&report.series, path)?;
    }
    let aided = &report.aided;
    let unaided = &report.unaided;
    if json {
        let mut fields = Map::new();
        fields.insert("schuler_period_s".into(), json!(report.schuler_period_s));
        fields.insert(
            "unaided".into(),
            json!({
                "max_dv": unaided.max_dv, "t_max_dv": unaided.t_max_dv,
                "dp_half_period": unaided.dp_half_period, "dp_gyro_1h": unaided.dp_gyro_1h,
            }),
        );
        fields.insert(
            "aided".into(),
            json!({
                "states": aided.states, "sigma_prior": aided.sigma_prior, "sigma_post": aided.sigma_post,
                "nis_mean": aided.nis_mean, "nis_band": aided.nis_band, "corr_psi_ba": aided.corr_psi_ba,
            }),
        );
        let models: Vec<_> = report
            .models
            .iter()
            .map(|m| json!({"model": m.model, "nis_mean": m.nis_mean, "nis_band": m.nis_band, "consistent": m.consistent}))
            .collect();
        fields.insert("models".into(), json!(models));
        return output::print_json(config.steps as u64, 1.0 / config.dt, &[], fields);
    }
    println!("1-D accelerometer on Earth (Schuler loop), docs/theory.md §8");
    println!(
        "  Schuler period          {:.1} s ({:.2} min)",
        report.schuler_period_s,
        report.schuler_period_s / 60.0
    );
    println!("Unaided, 1 mg accelerometer bias:");
    println!(
        "  max |dv|                {:.4} m/s at t = {:.1} s",
        unaided.max_dv, unaided.t_max_dv
    );
    println!("  dp(T_s/2)               {:.1} m", unaided.dp_half_period);
    println!(
        "Unaided, 0.01 deg/h gyro bias: dp(1 h) = {:.1} m",
        unaided.dp_gyro_1h
    );
    println!(
        "GPS-aided 5-state filter (fix every {} s, sigma {} m), 1-sigma:",
        config.fix_every as f64 * config.dt,
        config.fix_sigma
    );
    println!("  {:<8} {:>14} {:>14}", "state", "prior", "posterior");
    for ((name, prior), post) in aided
        .states
        .iter()
        .zip(&aided.sigma_prior)
        .zip(&aided.sigma_post)
    {
        println!("  {name:<8} {prior:>14.5e} {post:>14.5e}");
    }
    println!("  corr(psi, b_a)          {:.3}", aided.corr_psi_ba);
    println!(
        "  NIS mean                {:.3} (95 % band [{:.3}, {:.3}])",
        aided.nis_mean, aided.nis_band[0], aided.nis_band[1]
    );
    println!("Filters built from different noise models (truth, white noise only, GMWM fits of");
    println!(
        "{} h static records), on the same data:",
        STATIC_RECORD_S / 3600.0
    );
    for m in &report.models {
        println!("  {}", m.model);
        println!(
            "      NIS mean {:.3}, band [{:.3}, {:.3}]: {}",
            m.nis_mean,
            m.nis_band[0],
            m.nis_band[1],
            if m.consistent {
                "consistent"
            } else {
                "INCONSISTENT"
            }
        );
    }
    Ok(())
}

fn gyro(seed: u64, hours: f64, output_dir: &str, json: bool) -> Result<()> {
    if !(hours.is_finite() && hours * 3600.0 * FS >= 1000.0) {
        return Err(crate::failure::bad_input(format!(
            "--hours must give at least 1000 samples at {FS} Hz, got {hours}"
        )));
    }
    let model = demo_gyro_model();
    let dt = 1.0 / FS;
    let n = (hours * 3600.0 * FS) as usize;
    let x = simulate(&model, n, dt, seed)?;
    let mut moments = Moments::default();
    moments.add(&x);
    let augmented = model.state_space(dt)?;
    let av = allan(
        &x,
        &AllanParams {
            dt,
            ci_level: 0.95,
            ..AllanParams::default()
        },
    )?;
    let theory: Vec<f64> = av
        .points
        .iter()
        .map(|p| model_av(&model, p.m, dt))
        .collect::<Result<_, _>>()?;
    let inside = av
        .points
        .iter()
        .zip(&theory)
        .filter(|(p, t)| p.ci_low <= **t && **t <= p.ci_high)
        .count();
    let record = Loaded {
        channels: vec![Series {
            name: "gyro".into(),
            values: x,
            unit: None,
        }],
        fs: FS,
        warnings: Vec::new(),
        time: None,
        topic: None,
    };
    let analysis = write_analysis(
        &record,
        &Candidates::default_set()?,
        &GmwmOptions {
            robust: false,
            efficiency: 0.6,
            levels: None,
            seed,
            alpha: 0.05,
        },
        Physical {
            units: &["deg/s".to_string()],
            datasheet: None,
        },
        Path::new(output_dir),
        true,
    )?;
    if json {
        let mut fields = Map::new();
        fields.insert("model".into(), json!(model.to_string()));
        fields.insert("units".into(), json!("deg/s"));
        fields.insert("analysis".into(), Value::Object(analysis.fields));
        fields.insert(
            "ieee".into(),
            json!({"N_deg_per_sqrt_h": ARW, "B_deg_per_h": BIAS_INSTABILITY, "K_deg_per_h_per_sqrt_h": RRW}),
        );
        fields.insert("stats".into(), moments.to_json(FS));
        fields.insert("noise_states".into(), json!(augmented.state_names));
        let points: Vec<_> = av
            .points
            .iter()
            .zip(&theory)
            .map(|(p, t)| json!({"m": p.m, "tau": p.tau, "adev": p.adev, "ci_low": p.ci_low, "ci_high": p.ci_high, "theory_adev": t.sqrt()}))
            .collect();
        fields.insert("allan".into(), json!({"kind": "overlapping", "ci_level": 0.95, "points": points, "theory_inside_ci": inside}));
        return output::print_json(n as u64, FS, &av.warnings, fields);
    }
    println!("Simulated MEMS gyro: {hours} h at {FS} Hz, seed {seed}, units deg/s");
    println!(
        "  ARW N = {ARW} deg/sqrt(h), bias instability B = {BIAS_INSTABILITY} deg/h, RRW K = {RRW} deg/h/sqrt(h)"
    );
    println!("  model: {model}");
    println!(
        "  Kalman-filter noise states: {} ({}), white measurement variance {:.4e} (deg/s)^2",
        augmented.state_names.len(),
        augmented.state_names.join(", "),
        augmented.measurement_variance
    );
    println!();
    output::print_table(&moments.rows("gyro", FS), &[])?;
    println!();
    println!(
        "Overlapping Allan deviation (95 % chi-square intervals, Greenhall-Riley EDF) vs the model:"
    );
    let mut rows = vec![
        [
            "tau [s]",
            "adev [deg/h]",
            "ci_low",
            "ci_high",
            "model",
            "alpha",
        ]
        .map(String::from)
        .to_vec(),
    ];
    let per_hour = |v: f64| number(v.sqrt() * 3600.0);
    for (p, t) in av.points.iter().zip(&theory) {
        rows.push(vec![
            number(p.tau),
            number(p.adev * 3600.0),
            per_hour(p.ci_low),
            per_hour(p.ci_high),
            per_hour(*t),
            p.alpha.to_string(),
        ]);
    }
    output::print_rows(&rows, &av.warnings)?;
    println!(
        "  the model's deviation lies inside {inside} of {} intervals",
        av.points.len()
    );
    println!();
    println!("GMWM model selection (WIC over every sub-model of {DEFAULT_MAX_MODEL}):");
    for (_, best) in &analysis.best_models {
        println!("  best converged model: {best}");
    }
    for w in &analysis.warnings {
        println!("  warning: {w}");
    }
    println!("  report with figures: {output_dir}/report.md");
    Ok(())
}

/// Three panels (δp, δv, ψ): the estimation error truth − estimate of the aided filter with the
/// filter's ±3σ band, every [`PLOT_STRIDE`]-th step.
fn write_tilt_plot(series: &so_kf::tilt::TiltSeries, path: &str) -> Result<()> {
    use crate::plot::axis::Scale;
    use crate::plot::figure::{Band, Points};
    if !path.ends_with(".svg") {
        return Err(crate::failure::bad_input(format!(
            "--plot writes SVG: give a .svg path, not {path}"
        )));
    }
    let pick = |f: &dyn Fn(usize) -> f64| -> Vec<f64> {
        (0..series.time_s.len())
            .step_by(PLOT_STRIDE)
            .map(f)
            .collect()
    };
    let time = pick(&|i| series.time_s[i]);
    let quantities: [(&str, &str, ErrorComponent); 3] = [
        ("δp: position error", "δp [m]", |c| c.dp),
        ("δv: velocity error", "δv [m/s]", |c| c.dv),
        ("ψ: tilt error", "ψ [rad]", |c| c.psi),
    ];
    let panels: Vec<crate::plot::Panel> = quantities
        .iter()
        .map(|(title, unit, get)| {
            let error = pick(&|i| get(&series.truth[i]) - get(&series.estimate[i]));
            let sigma = pick(&|i| 3.0 * get(&series.sigma[i]));
            crate::plot::Panel {
                title: format!("{title}, GPS-aided filter"),
                x_label: "time [s]".into(),
                y_label: format!("truth − estimate {unit}"),
                x_scale: Scale::Linear,
                y_scale: Scale::Linear,
                band: Some(Band {
                    label: "±3σ of the filter".into(),
                    x: time.clone(),
                    low: sigma.iter().map(|s| -s).collect(),
                    high: sigma,
                }),
                zero_band: None,
                points: Points {
                    label: "estimation error".into(),
                    x: time.clone(),
                    y: error,
                },
                curves: Vec::new(),
                guides: Vec::new(),
                guide_legend: String::new(),
            }
        })
        .collect();
    crate::atomic::write(
        std::path::Path::new(path),
        crate::plot::render_svg(&panels)?.as_bytes(),
    )
}

/// Picks δp, δv or ψ out of the navigation errors.
type ErrorComponent = fn(&so_kf::tilt::ChannelErrors) -> f64;

/// One plotted point per minute of the 1-Hz demo.
const PLOT_STRIDE: usize = 60;
