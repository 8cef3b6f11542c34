//! Spike removal keeps the robust WV unbiased at every level (module `wv::despike`).

use so_core::{Contamination, Model, simulate};
use so_wavelet::wv::{RobustConfig, ScaleInfluence, WvConfig, wavelet_variance};

/// sd of the robust ν̂²_j of unit white noise from `count` coefficients (linearised, the
/// influence-function covariance of `wv::influence`): ν_j·sqrt(Σ_τ g(ρ_τ)/M), with the Haar
/// coefficients' correlation ρ_τ = (2m − 3τ)/(2m) for τ ≤ m and −(2m − τ)/(2m) for
/// m ≤ τ < 2m, m = 2^(j−1). For the kept coefficients of a spiked record (holes where a window
/// held a spike) the contiguous formula with their count overstates the sd a little: fewer
/// correlated pairs.
fn white_noise_sd(j: usize, count: usize, influence: &ScaleInfluence) -> f64 {
    let m = (1usize << (j - 1)) as f64;
    let rho = |tau: f64| {
        if tau <= m {
            (2.0 * m - 3.0 * tau) / (2.0 * m)
        } else {
            -(2.0 * m - tau) / (2.0 * m)
        }
    };
    let sum = influence.g(1.0)
        + 2.0
            * (1..(2.0 * m) as usize)
                .map(|tau| influence.g(rho(tau as f64)))
                .sum::<f64>();
    (sum / count as f64).sqrt() / (2.0 * m)
}

/// WN(1), N = 2^18, 5 % spikes of ±10σ (seeded): every robust ν̂²_j, j = 1..7, within 3 sd of
/// the truth 2^−j. Levels 1–3 keep the coefficients whose window holds no spike; from level 4
/// on (where fewer than half do) the spikes are interpolated, which by itself adds about
/// 1.5·p·(1 − 2/m) to ν_j (more with the clean samples flagged between close spikes): without
/// the correction this record's j = 4 is +6.6 % (z = +9.4, the sd being 0.7 %). Beyond the
/// correction (exact for the mean square) the M-scale of the interpolated levels is ≈ −0.9 %
/// at j = 4, 5 (second order: windows with more interpolated samples have a larger variance
/// and the biweight weighs them less; 8 records against their clean versions), about 1.3 sd;
/// this record: z = −2.6 at j = 4, within ±1.6 elsewhere.
#[test]
fn the_robust_wv_of_spiked_white_noise_is_unbiased_at_every_level() {
    let n = 1usize << 18;
    let model: Model = "WN(1)".parse().unwrap();
    let mut x = simulate(&model, n, 1.0, 1818).unwrap();
    let spikes: Contamination = "spikes(0.05,10)".parse().unwrap();
    let events = spikes.contaminator(n as u64, 18).apply(&mut x);
    assert!(events.len() > n / 25, "{} spikes", events.len());
    let robust = RobustConfig::default();
    let influence = ScaleInfluence::new(&robust).unwrap();
    let config = WvConfig {
        levels: Some(7),
        robust: Some(robust),
        ..WvConfig::default()
    };
    let est = wavelet_variance(&x, &config).unwrap();
    for level in &est.levels {
        let truth = 0.5f64.powi(level.j as i32);
        let sd = white_noise_sd(level.j, level.coefficient_count, &influence);
        let z = (level.wv - truth) / sd;
        eprintln!(
            "j = {}: ν̂ {:.5e}, truth {truth:.5e}, M {}, z {z:+.2}",
            level.j, level.wv, level.coefficient_count
        );
        assert!(z.abs() < 3.0, "level {}: z = {z:.2}", level.j);
    }
}
