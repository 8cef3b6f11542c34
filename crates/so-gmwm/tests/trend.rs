//! The mean-slope test of a drift's sign: the O(N) variance of the least-squares slope against
//! the brute-force quadratic form c'Γc, a seeded Monte Carlo of z = b̂/se under the true noise
//! (fast) and under the fitted noise of the whole `fit` (heavy, `#[ignore]`d, run by
//! `cargo xtask verify --full`), and what `fit` reports for a drift it can and cannot sign.

use rayon::prelude::*;
use so_core::{Model, Process, simulate};
use so_gmwm::trend::slope_variance;
use so_gmwm::{FitWarning, GmwmConfig, GmwmFit, Trend, WvMoments, fit};

fn model(s: &str) -> Model {
    s.parse().unwrap()
}

/// c_k = (k − k̄)/Σ(k − k̄)², k = 0..N−1.
fn weights(n: usize) -> Vec<f64> {
    let m = 0.5 * (n as f64 - 1.0);
    let s: f64 = (0..n).map(|k| (k as f64 - m).powi(2)).sum();
    (0..n).map(|k| (k as f64 - m) / s).collect()
}

/// Cov(x_i, x_j) of one component, from its definition (the simulator's conventions).
fn covariance(p: &Process, n: usize, dt: f64) -> Vec<Vec<f64>> {
    let entry: Box<dyn Fn(usize, usize) -> f64> = match p {
        Process::RandomWalk(rw) => {
            let g = rw.gamma2();
            Box::new(move |i, j| g * (i.min(j) + 1) as f64)
        }
        Process::RandomRamp(rr) => {
            let s = rr.sigma2();
            Box::new(move |i, j| s * ((i + 1) * (j + 1)) as f64)
        }
        Process::RandomConstant(rc) => {
            let s = rc.sigma2();
            Box::new(move |_, _| s)
        }
        Process::Drift(_) => Box::new(|_, _| 0.0),
        stationary => {
            let gamma = stationary.autocovariances(n - 1, dt).unwrap();
            Box::new(move |i, j| gamma[i.abs_diff(j)])
        }
    };
    (0..n)
        .map(|i| (0..n).map(|j| entry(i, j)).collect())
        .collect()
}

/// c'Γc, O(N²), and Σ|c_i·Γ_ij·c_j|, the size of its terms (the scale of its rounding).
fn brute_force(model: &Model, n: usize, dt: f64) -> (f64, f64) {
    let c = weights(n);
    let (mut total, mut scale) = (0.0, 0.0);
    for p in model.components() {
        let g = covariance(p, n, dt);
        for i in 0..n {
            for j in 0..n {
                total += c[i] * g[i][j] * c[j];
                scale += (c[i] * g[i][j] * c[j]).abs();
            }
        }
    }
    (total, scale)
}

#[test]
fn the_slope_variance_is_the_quadratic_form() {
    let dt = 0.5;
    let cases = [
        "WN(2)",
        "QN(0.3)",
        "RW(1e-3)",
        "DR(0.2)",
        "RC(4)",
        "RR(1e-4)",
        "AR1(0.9,1)",
        "AR1(-0.6,2)",
        "GM(0.05,2)",
        "MA1(0.4,1)",
        "ARMA11(0.7,0.3,2)",
        "AR(0.5,-0.3,1)",
        "ARMA(2,1,0.5,0.2,-0.4,1.5)",
        "SIN(1.5,0.07)",
        "BI(0.5,1,20)",
        "QN(0.1)+WN(1)+RW(1e-4)+DR(1e-4)+GM(0.01,2)+AR1(0.99,0.1)",
    ];
    let mut worst = 0.0f64;
    for spec in cases {
        let m = model(spec);
        for n in [2, 3, 17, 256, 500] {
            let fast = Trend {
                slope: 0.0,
                lengths: vec![n],
            }
            .variance(m.components(), dt)
            .unwrap()
            .unwrap();
            let (exact, scale) = brute_force(&m, n, dt);
            if exact.abs() <= 1e-12 * scale {
                // RC, DR: Var = 0 exactly (Σc_k = 0); c'Γc is its rounding error.
                assert_eq!(fast, 0.0, "{spec}, N = {n}: {fast:e} vs {exact:e}");
                continue;
            }
            let rel = (fast - exact).abs() / exact;
            assert!(rel < 1e-10, "{spec}, N = {n}: {fast:e} vs {exact:e}");
            worst = worst.max(rel);
        }
    }
    println!("O(N) slope variance against c'Γc: worst relative difference {worst:.2e}");
}

#[test]
fn white_noise_and_random_walk_have_the_closed_forms() {
    let n = 100_000usize;
    let nf = n as f64;
    let wn = slope_variance(&model("WN(3)").components()[0], n, 1.0).unwrap();
    let rw = slope_variance(&model("RW(2)").components()[0], n, 1.0).unwrap();
    let wn_exact = 12.0 * 3.0 / (nf * nf * nf - nf);
    let rw_exact = 1.2 * 2.0 * (nf * nf + 1.0) / (nf * (nf * nf - 1.0));
    assert!((wn.unwrap() / wn_exact - 1.0).abs() < 1e-12, "{wn:?}");
    assert!((rw.unwrap() / rw_exact - 1.0).abs() < 1e-15, "{rw:?}");
    assert_eq!(
        slope_variance(&model("WN(1)").components()[0], 1, 1.0),
        Ok(None)
    );
}

#[test]
fn replicates_combine_with_cubic_weights() {
    let line =
        |n: usize, omega: f64| -> Vec<f64> { (0..n).map(|k| 3.0 + omega * k as f64).collect() };
    let a = Trend::from_series(&line(100, 2e-3)).unwrap();
    let b = Trend::from_series(&line(200, -1e-3)).unwrap();
    assert!((a.slope - 2e-3).abs() < 1e-15 && (b.slope + 1e-3).abs() < 1e-15);
    let both = Trend::combine([Some(&a), Some(&b)]).unwrap();
    let (wa, wb) = (1e6, 8e6);
    assert!((both.slope - (wa * 2e-3 - wb * 1e-3) / (wa + wb)).abs() < 1e-15);
    assert_eq!(both.lengths, vec![100, 200]);
    assert_eq!(Trend::combine([Some(&a), None]), None);
    let noise = model("WN(1)");
    let v = both.variance(noise.components(), 1.0).unwrap().unwrap();
    let single = |n: f64| 12.0 / (n * n * n - n);
    let exact = (wa * wa * single(100.0) + wb * wb * single(200.0)) / ((wa + wb) * (wa + wb));
    assert!((v / exact - 1.0).abs() < 1e-12, "{v} vs {exact}");
    assert_eq!(Trend::from_series(&[1.0]), None);
}

/// The sample variance Σz²/R (the mean of z is 0 under H₀) and its sd: z is a linear function
/// of a Gaussian record, so Σz² ~ Var(z)·χ²_R and sd(Σz²/R) = Var(z)·sqrt(2/R).
fn unit_variance(zs: &[f64]) -> (f64, f64) {
    let r = zs.len() as f64;
    (zs.iter().map(|z| z * z).sum::<f64>() / r, (2.0 / r).sqrt())
}

#[test]
fn z_has_unit_variance_under_the_true_noise() {
    // 1000 records of 4096 samples each, ≈ 1 s in debug. 4 sd of the sample variance
    // (0.18): a false failure has probability 6e−5.
    let (n, replicates) = (4096, 1000u64);
    for spec in ["WN(1)+RW(1e-4)", "GM(0.01,2)+WN(1)"] {
        let truth = model(spec);
        let zs: Vec<f64> = (0..replicates)
            .into_par_iter()
            .map(|r| {
                let x = simulate(&truth, n, 1.0, 40_000 + r).unwrap();
                let t = Trend::from_series(&x).unwrap();
                t.test(truth.components(), 1.0).unwrap().unwrap().z
            })
            .collect();
        let (var, sd) = unit_variance(&zs);
        println!("{spec}: Var(z) = {var:.4} over {replicates} records (sd {sd:.4})");
        assert!((var - 1.0).abs() < 4.0 * sd, "{spec}: Var(z) = {var}");
    }
}

/// The signed slope `fit` reports, or its z when it reports none.
fn drift_outcome(f: &GmwmFit) -> Result<(f64, f64), f64> {
    let dr = f.components.iter().position(|c| c.name == "DR").unwrap();
    assert!(f.model.components()[dr].params()[0] >= 0.0, "ω is |ω|");
    if let Some(s) = f.param(dr, "slope") {
        return Ok((s.value, s.se));
    }
    let z = f.warnings.iter().find_map(|w| match w {
        FitWarning::DriftSignUndetermined { component, z, .. } if *component == dr => Some(*z),
        _ => None,
    });
    Err(z.expect("no slope without a warning"))
}

#[test]
fn fit_signs_a_clear_drift_and_says_when_the_record_cannot() {
    let cfg = GmwmConfig::default();
    let spec = "WN+RW+DR".parse().unwrap();
    // b̂'s sd under WN(1)+RW(1e-2) at N = 2^14 is sqrt(12/N³ + 1.2e−2/N) = 8.6e−4: ω = −5e−3 is
    // 5.8 sd below 0, and the RW stands above the WN (from 2^5 samples) and below the drift
    // (up to 2^9) on 4 levels, so the fitted noise has it.
    let truth = -5e-3;
    let x = simulate(
        &model(&format!("WN(1)+RW(1e-2)+DR({truth})")),
        1 << 14,
        1.0,
        3,
    )
    .unwrap();
    let m = WvMoments::from_series(&x, 1.0, None, None).unwrap();
    let f = fit(&spec, &m, &cfg).unwrap();
    let (slope, se) = drift_outcome(&f).unwrap();
    let omega = f.param(2, "omega").unwrap();
    assert!(omega.value > 0.0 && omega.ci_low > 0.0, "{omega:?}");
    // Fixed seed; 4 se (two-sided normal tail 6e−5).
    assert!(
        (slope - truth).abs() < 4.0 * se && slope + 1.96 * se < 0.0,
        "{slope} ± {se}"
    );
    let s = f.param(2, "slope").unwrap();
    assert!(
        s.ci_high < 0.0 && s.ci_low < truth && truth < s.ci_high,
        "{s:?}"
    );
    let noise: Vec<Process> = f.model.components()[..2].to_vec();
    let test = m
        .trend
        .as_ref()
        .unwrap()
        .test(&noise, 1.0)
        .unwrap()
        .unwrap();
    assert_eq!((test.slope, test.se), (slope, se));
    assert!(test.p_value < 1e-4, "{test:?}");

    // No drift: the test does not reject at 5 % (a 95 % event for any seed; this one gives
    // |z| < 1.96), so no slope and a warning, ω still ≥ 0.
    let x = simulate(&model("WN(1)+RW(1e-4)"), 1 << 14, 1.0, 5).unwrap();
    let m = WvMoments::from_series(&x, 1.0, None, None).unwrap();
    let f = fit(&spec, &m, &cfg).unwrap();
    let z = drift_outcome(&f).unwrap_err();
    assert!(z.abs() <= 1.96, "z = {z}");
    let text = f
        .warnings
        .iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>();
    assert!(
        text.iter()
            .any(|w| w.contains("does not determine the drift's sign")),
        "{text:?}"
    );

    // Moments without a series: no test, said so.
    let unsigned = WvMoments { trend: None, ..m };
    let f = fit(&spec, &unsigned, &cfg).unwrap();
    assert!(f.param(2, "slope").is_none());
    assert!(
        f.warnings
            .iter()
            .any(|w| matches!(w, FitWarning::NoSlopeTest { component: 2, .. })),
        "{:?}",
        f.warnings
    );
}

fn env(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// The whole `fit` on records without a drift, the structure with one: z under the fitted
/// noise has unit variance (the fitted noise's error adds O(1/N) to it), and it rejects at about
/// α. Then records with a drift 5 sd above 0: the slope is reported with its right sign in all
/// but ≈ Φ(1.96 − 5) = 0.12 % of them, with the wrong sign in none (Φ(−6.96) ≈ 2e−12).
/// `SO_GMWM_TREND_R` (default 400) records of N = 2^14 per case.
#[test]
#[ignore = "Monte Carlo of the fitted mean-slope test (1600 fits); run by cargo xtask verify --full"]
fn mean_slope_test_monte_carlo() {
    let replicates = env("SO_GMWM_TREND_R", 400);
    let n = 1usize << 14;
    let cfg = GmwmConfig::default();
    for (truth, structure) in [
        ("WN(1)+RW(1e-4)", "WN+RW+DR"),
        ("GM(0.01,2)+WN(1)", "GM+WN+DR"),
    ] {
        let noise = model(truth);
        let se = Trend {
            slope: 0.0,
            lengths: vec![n],
        }
        .variance(noise.components(), 1.0)
        .unwrap()
        .unwrap()
        .sqrt();
        let spec = structure.parse().unwrap();
        let run = |truth: &Model, seed: u64| -> Vec<Result<(f64, f64), f64>> {
            (0..replicates)
                .into_par_iter()
                .map(|r| {
                    let x = simulate(truth, n, 1.0, seed + r).unwrap();
                    let m = WvMoments::from_series(&x, 1.0, None, None).unwrap();
                    drift_outcome(&fit(&spec, &m, &cfg).unwrap())
                })
                .collect()
        };
        let null = run(&noise, 60_000);
        let zs: Vec<f64> = null
            .iter()
            .map(|o| match o {
                Ok((slope, se)) => slope / se,
                Err(z) => *z,
            })
            .collect();
        let (var, _) = unit_variance(&zs);
        // The fitted se makes z not exactly normal: sd of Σz²/R from the sample kurtosis κ,
        // sqrt((κ − 1)/R) for a mean-zero z (κ = 3 gives the normal sqrt(2/R)).
        let r = replicates as f64;
        let kurtosis = zs.iter().map(|z| z.powi(4)).sum::<f64>() / r / (var * var);
        let sd = ((kurtosis - 1.0) / r).sqrt();
        let rejected = null.iter().filter(|o| o.is_ok()).count();
        // Size: binomial(R, 0.05), sd sqrt(0.05·0.95/R).
        let size = rejected as f64 / r;
        let size_sd = (0.05f64 * 0.95 / r).sqrt();
        let drifting: Model = format!("{truth}+DR({})", 5.0 * se).parse().unwrap();
        let alternative = run(&drifting, 70_000);
        let right = alternative
            .iter()
            .filter(|o| matches!(o, Ok((s, _)) if *s > 0.0))
            .count();
        let wrong = alternative
            .iter()
            .filter(|o| matches!(o, Ok((s, _)) if *s < 0.0))
            .count();
        println!(
            "{truth} fitted as {structure}, N = {n}, R = {replicates}: Var(z) = {var:.4} (sd {sd:.4}, kurtosis {kurtosis:.2}), size {:.1} % (sd {:.1} %); drift at 5 sd: sign right {right}, wrong {wrong}, undetermined {}",
            100.0 * size,
            100.0 * size_sd,
            alternative.len() - right - wrong
        );
        assert!((var - 1.0).abs() < 4.0 * sd, "{truth}: Var(z) = {var}");
        assert!((size - 0.05).abs() < 4.0 * size_sd, "{truth}: size {size}");
        assert_eq!(wrong, 0, "{truth}: a wrong sign");
        // Undetermined: binomial(R, 0.0012); 6 is beyond its 99.99 % quantile for R = 400.
        assert!(
            alternative.len() - right <= 6,
            "{truth}: {right} of {replicates}"
        );
    }
}

#[test]
fn long_records_with_slow_exponentials_are_summed_in_pieces_as_term_by_term() {
    // N = 200 003 (above the pieces' threshold) and decay lengths of 10³–10⁴ lags: the pieced
    // sum against Σ_h γ(h)·L(L² − 1 − 3h²)/12 over every lag (i128 weights), which loses no
    // digit beyond the sum's own rounding (≈ 1e−16 per term).
    let n = 200_003usize;
    for spec in ["GM(1e-3,2)", "AR1(0.9999,1)", "ARMA11(0.999,0.3,2)"] {
        let process = model(spec).components()[0].clone();
        let gamma = process.autocovariances(n - 1, 1.0).unwrap();
        let s = (n as f64) * ((n * n) as f64 - 1.0) / 12.0;
        let tail: f64 = (1..n)
            .map(|h| {
                let (l, h2) = ((n - h) as i128, (h * h) as i128);
                gamma[h] * (l * (l * l - 1 - 3 * h2)) as f64 / 12.0
            })
            .sum();
        let direct = (gamma[0] * s + 2.0 * tail) / (s * s);
        let fast = slope_variance(&process, n, 1.0).unwrap().unwrap();
        assert!(
            (fast - direct).abs() <= 1e-10 * direct,
            "{spec}: {fast:e} vs {direct:e}"
        );
    }
}
