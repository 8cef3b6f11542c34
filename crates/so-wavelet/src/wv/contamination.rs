//! Is the record contaminated? The classical and the robust WV compared level by level
//! (docs/theory.md §4.8).
//!
//! Under a clean Gaussian record both estimate ν²_j; their difference d_j = ν̂²_j − ν̂²_rob,j has
//! (influence functions, module `influence`: the classical IF is the n = 2 Hermite term of the
//! robust one, so Cov(ν̂²_j, ν̂²_rob,j) = Var(ν̂²_j), the efficient estimator's variance, as in
//! Hausman's test)
//!
//! ```text
//! Var(d_j) = Var(ν̂²_rob,j) − Var(ν̂²_j) ≈ (ν̂²_rob,j)²·(1/M_j)·Σ_τ h(ρ̂_τ),   h(ρ) = g(ρ) − 2ρ²
//! ```
//!
//! with the lag sum of the robust interval (module `interval`). A level is flagged when
//! |d_j|/sd(d_j) exceeds z_{1−α/(2K)} over the K compared levels (Bonferroni: a clean record
//! raises a flag with probability ≤ α). Only levels with η3 = M_j/2^j ≥ `MIN_ETA3` (60) are
//! compared: there d_j is close to normal and the formula holds; spikes and bursts show at the
//! fine levels anyway.
//!
//! Both estimates of a level come from the same coefficients, without the spike removal of the
//! robust WV (module `despike`): the formula above needs the robust estimate of the very
//! coefficients the classical one averages. A clean Gaussian record has ≈ 7e−6 falsely
//! flagged samples per sample (7 in 10⁶), and dropping their windows (2^j samples each) from
//! the robust estimate alone added the dropped share's variance to d_j: at N = 2^20 of
//! AR1(0.999)+WN the clean z of the levels with η3 ≈ 63 and 127 had sd 1.56 and 1.29, and 11 %
//! of the records were flagged at α = 5 % (without: 0.97, 1.04 and 6 %; Monte Carlo below).
//! Isolated spikes still show: the biweight rejects a coefficient beyond c ≈ 5 sd, a 10σ
//! spike is 7.1 sd at level 1.
//!
//! The coefficients of level j are every s_j-th one, s_j = max(1, 2^j/`PER_WIDTH`) (module
//! `coefficients`, decimated): the formula above holds for any stationary subsample, with M_j
//! the subsample's size and ρ̂ its own lags (s_j apart).
//! Why: the level is oversampled 2^j-fold, so the subsample loses little (the Riemann sum
//! s·Σ_k h(ρ_{sk}) of the exact white-noise ρ exceeds Σ_τ h(ρ_τ) by 1.7 %, sd(d_j) by 0.8 %,
//! test below), while the full levels cost one pass of N and an FFT of length ≥ N + 2^(j+1) each
//! (2^24 points for N = 10⁷). The subsampled lags up to the support 2^(j+1) are 2·PER_WIDTH,
//! summed directly. The lag sum Σ_τ h(ρ̂_τ), which scales d_j and is not d_j, is estimated from
//! the first `LAG_SAMPLE` = 2^18 compared coefficients: a level's lags then cost O(2^18),
//! and an FFT over all lags (when the correlation outlasts the support) 2^19 points, whatever
//! N (at N = 10⁷ the check's peak memory fell from 2^20 by a third). Its sampling error enters
//! z through a square root: the Monte Carlo below, with 64 times fewer coefficients, found
//! the clean z's sd of every level unchanged within 0.01.

use super::coefficients::for_each_level_decimated;
use super::eta3;
use super::influence::ScaleInfluence;
use super::interval::{AhatPlan, normal_quantile};
use super::robust::{ResolvedRobust, RobustConfig, lane_sum};
use crate::WaveletError;

/// Smallest η3 of a compared level. Why not 16: on clean records (Monte Carlo below, 400
/// records each of WN(1)+RW(1e−4) and AR1(0.99)+WN(1), N = 80 000) the z of the levels with
/// η3 = 18.5 had sd 1.30 and 1.06, with η3 = 38 1.12 and 1.10, and 7–8 % of the records
/// were flagged at α = 5 %; with η3 ≥ 63 (there and at N = 2^16, 2^20) the sd were 0.90–1.06.
/// The first-order variance of d_j misses that much at a few tens of equivalent degrees of
/// freedom. From 60 on: 4.5–4.75 % of the same records flagged.
const MIN_ETA3: f64 = 60.0;

/// Coefficients kept per filter width 2^j at the coarse levels (module doc).
pub(crate) const PER_WIDTH: usize = 32;

/// Coefficients of a level whose lags estimate Σ_τ h(ρ_τ) (module doc).
const LAG_SAMPLE: usize = 1 << 18;

/// How many of a level's coefficients enter the comparison.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Density {
    /// Coefficients per filter width (usize::MAX: every one).
    pub per_width: usize,
    /// Leading coefficients of which the lag sum is estimated (usize::MAX: all).
    pub lag_sample: usize,
}

/// The density of [`compare_classical_robust`].
pub(crate) const DENSITY: Density = Density {
    per_width: PER_WIDTH,
    lag_sample: LAG_SAMPLE,
};

/// One compared level.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LevelComparison {
    /// Level j.
    pub j: usize,
    /// Classical ν̂²_j (mean square of the compared coefficients).
    pub classical: f64,
    /// Robust ν̂²_rob,j.
    pub robust: f64,
    /// (ν̂²_j − ν̂²_rob,j)/sd of the difference under a clean record.
    pub z: f64,
    /// |z| beyond the Bonferroni bound.
    pub flagged: bool,
}

/// The levels 1..=`levels` of `x` with η3 ≥ `MIN_ETA3`, compared at family-wise level
/// `alpha`. The robust estimate is that of `config` on the compared coefficients themselves:
/// `config.despike` is not used (module doc).
///
/// # Errors
/// [`WaveletError::TooShort`], [`WaveletError::TooManyLevels`], [`WaveletError::NonFinite`],
/// [`WaveletError::InvalidArgument`] for α or the robust settings.
pub fn compare_classical_robust(
    x: &[f64],
    levels: usize,
    config: &RobustConfig,
    alpha: f64,
) -> Result<Vec<LevelComparison>, WaveletError> {
    compare_decimated(x, levels, config, alpha, DENSITY)
}

/// [`compare_classical_robust`] on the coefficients `density` says.
pub(crate) fn compare_decimated(
    x: &[f64],
    levels: usize,
    config: &RobustConfig,
    alpha: f64,
    density: Density,
) -> Result<Vec<LevelComparison>, WaveletError> {
    super::interval::check_alpha(alpha)?;
    super::pyramid::check_levels(x.len(), levels, levels)?;
    let resolved = ResolvedRobust::new(config)?;
    let influence = ScaleInfluence::new(config)?;
    // η3 falls with j: the compared levels are the first ones, and the coarser ones need no
    // coefficients at all.
    let compared = (1..=levels)
        .take_while(|&j| eta3(x.len() + 1 - (1 << j), j) >= MIN_ETA3)
        .count();
    let mut plan = AhatPlan::new();
    let mut compare = |j: usize, stride: usize, classical: f64, w: &[f64]| {
        // Two cores: the scale's solve and the lag sum read the same coefficients. The lags
        // are s_j apart: the support 2^(j+1) is 2^(j'+1) of them, j' = j − log2 s_j.
        let lag_level = j - stride.trailing_zeros() as usize;
        let (robust, excess) = rayon::join(
            || resolved.scale(w),
            || {
                plan.lag_sum(&w[..w.len().min(density.lag_sample)], lag_level, |r| {
                    influence.excess(r)
                })
            },
        );
        let sd = robust * (excess / w.len() as f64).sqrt();
        let z = (classical - robust) / sd;
        LevelComparison {
            j,
            classical,
            robust,
            z: if z.is_finite() { z } else { 0.0 },
            flagged: false,
        }
    };
    let mut out = Vec::with_capacity(compared);
    if compared == 0 {
        // The level pass validates the samples; a record too short for it is checked here.
        super::check_finite(x)?;
    } else {
        for_each_level_decimated(x, compared, density.per_width, |j, stride, w| {
            let classical = lane_sum(w, |v| v * v) / w.len() as f64;
            out.push(compare(j, stride, classical, w));
            Ok(())
        })?;
    }
    let bound = normal_quantile(alpha / out.len().max(1) as f64);
    for level in &mut out {
        level.flagged = level.z.abs() > bound;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use so_core::{Contamination, Model, simulate};

    /// Every coefficient, for every lag: the comparison without subsamples.
    const EVERY: Density = Density {
        per_width: usize::MAX,
        lag_sample: usize::MAX,
    };

    /// The subsample, with lag sums from 2^12 coefficients: records of 80 000 then have their
    /// fine levels' lag sums from 1/20 of the coefficients, as records of 5·10⁶ at
    /// [`LAG_SAMPLE`], with 64 times its sampling variance.
    const SMALL_LAG_SAMPLE: Density = Density {
        per_width: PER_WIDTH,
        lag_sample: 1 << 12,
    };

    /// ρ_τ of the level-j Haar coefficients of white noise (from the filter ±1/2^j).
    fn white_rho(j: usize) -> Vec<f64> {
        let width = 1usize << j;
        let filter: Vec<f64> = (0..width)
            .map(|l| if l < width / 2 { 1.0 } else { -1.0 })
            .collect();
        let acf =
            |tau: usize| -> f64 { filter.iter().zip(&filter[tau..]).map(|(a, b)| a * b).sum() };
        let zero = acf(0);
        (0..width).map(|tau| acf(tau) / zero).collect()
    }

    /// Σ over all lags ±τ of k(ρ_{s·k}), times s: the subsample's variance in units of the
    /// full level's (its M is M/s).
    fn strided_sum(rho: &[f64], stride: usize, k: impl Fn(f64) -> f64) -> f64 {
        let one_side: f64 = rho.iter().step_by(stride).skip(1).map(|&r| k(r)).sum();
        stride as f64 * (k(1.0) + 2.0 * one_side)
    }

    #[test]
    fn the_subsample_keeps_the_variance_of_the_difference_and_of_the_estimates() {
        // The exact lag sums of white-noise coefficients, full against every s-th lag
        // (s = 2^j/PER_WIDTH): Var(d_j) of the subsample within 2 % of the full level's and
        // Var(ν̂²_rob,j) within 1 % (measured at j = 14: +1.66 % and +0.65 %; the Riemann
        // sum's error falls as 1/PER_WIDTH²: +6.6 % and +2.6 % at 16), i.e. sd(d_j) is 0.8 %
        // larger: the z-scores' null scale is unchanged and a planted effect's z 0.8 % lower.
        let influence = ScaleInfluence::new(&RobustConfig::default()).unwrap();
        for j in 5..=14 {
            let rho = white_rho(j);
            let stride = (1 << j) / PER_WIDTH;
            let excess = |r: f64| influence.excess(r);
            let g = |r: f64| influence.g(r);
            for (k, bound) in [(&excess as &dyn Fn(f64) -> f64, 0.02), (&g, 0.01)] {
                let (full, sub) = (strided_sum(&rho, 1, k), strided_sum(&rho, stride, k));
                assert!((sub / full - 1.0).abs() < bound, "j {j}: {sub} vs {full}");
            }
        }
    }

    #[test]
    fn the_fine_levels_are_the_full_comparison_and_the_coarse_ones_agree() {
        // Levels with 2^j ≤ PER_WIDTH use every coefficient: the same numbers. At the coarser
        // ones the two z are estimates of one statistic from overlapping coefficients: over
        // 8 clean and 8 burst records (levels 6–8 each) their correlation is ≥ 0.8 (the
        // subsample keeps ≥ 98 % of the information, test above, so the correlation is ≈ 0.99
        // up to the sampling of 48 pairs, sd ≈ 0.01 there; 0.8 allows for the pairs' levels
        // being correlated).
        let model: Model = "WN(1)+RW(1e-4)".parse().unwrap();
        let burst: Contamination = "burst(0.3,0.05,2)".parse().unwrap();
        let config = RobustConfig::default();
        let (mut full_z, mut sub_z) = (Vec::new(), Vec::new());
        for seed in 0..8u64 {
            let mut x = simulate(&model, 1 << 14, 1.0, 70 + seed).unwrap();
            for dirty in [false, true] {
                if dirty {
                    burst.contaminator(x.len() as u64, seed).apply(&mut x);
                }
                let full = compare_decimated(&x, 9, &config, 0.05, EVERY).unwrap();
                let sub = compare_classical_robust(&x, 9, &config, 0.05).unwrap();
                assert_eq!(full.len(), sub.len());
                for (f, s) in full.iter().zip(&sub) {
                    if 1 << f.j <= PER_WIDTH {
                        assert_eq!(f, s);
                    } else {
                        full_z.push(f.z);
                        sub_z.push(s.z);
                    }
                }
            }
        }
        let r = correlation(&full_z, &sub_z);
        assert!(r >= 0.8, "correlation {r}");
    }

    /// Flag rates over `records` seeds of `n` samples of `model` (plus `contamination`):
    /// (any level flagged, a decimated level flagged) for every coefficient and for
    /// `subsample`, with the discordant pairs of each, and the level-wise z of the clean ones.
    struct Rates {
        any: [usize; 2],
        coarse: [usize; 2],
        discordant: [usize; 2],
        z: [Vec<Vec<f64>>; 2],
    }

    fn rates(
        model: &str,
        contamination: Option<&str>,
        records: u64,
        n: usize,
        subsample: Density,
    ) -> Rates {
        let model: Model = model.parse().unwrap();
        let contamination: Option<Contamination> = contamination.map(|c| c.parse().unwrap());
        let config = RobustConfig::default();
        let mut r = Rates {
            any: [0; 2],
            coarse: [0; 2],
            discordant: [0; 2],
            z: [Vec::new(), Vec::new()],
        };
        for seed in 0..records {
            let mut x = simulate(&model, n, 1.0, 5000 + seed).unwrap();
            if let Some(c) = &contamination {
                c.contaminator(x.len() as u64, seed).apply(&mut x);
            }
            let mut flags = [[false; 2]; 2];
            for (v, density) in [EVERY, subsample].into_iter().enumerate() {
                let levels =
                    compare_decimated(&x, n.ilog2() as usize - 2, &config, 0.05, density).unwrap();
                flags[v][0] = levels.iter().any(|l| l.flagged);
                flags[v][1] = levels.iter().any(|l| l.flagged && 1 << l.j > PER_WIDTH);
                r.z[v].push(levels.iter().map(|l| l.z).collect());
            }
            for (v, [any, coarse]) in flags.into_iter().enumerate() {
                r.any[v] += usize::from(any);
                r.coarse[v] += usize::from(coarse);
            }
            for (measure, discordant) in r.discordant.iter_mut().enumerate() {
                *discordant += usize::from(flags[0][measure] != flags[1][measure]);
            }
        }
        r
    }

    fn sd(v: &[f64]) -> f64 {
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        (v.iter().map(|z| (z - mean).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
    }

    #[test]
    #[ignore = "Monte Carlo (≈ 2.5 min in release): cargo xtask verify --full"]
    fn monte_carlo_the_subsample_keeps_the_false_alarms_and_the_detections() {
        // R = 400 records of N = 80 000 per case (levels 1..10 compared, the last with
        // η3 = 77). Rates compared pairwise (the same records): under "no
        // change" the difference of two paired proportions has sd √(discordant)/R (McNemar),
        // so |Δ| ≤ 3√(discordant)/R + 1/R. The clean rates are each ≤ α + 3·√(α(1−α)/R) =
        // 8.3 % (Bonferroni: ≤ α). The clean z's sd per level, every coefficient against the
        // subsample: within 0.1 (paired; the sd of one sample sd from 400 is 0.035).
        const R: u64 = 400;
        let n = R as f64;
        let within = |a: usize, b: usize, discordant: usize| {
            (a as f64 - b as f64).abs() <= 3.0 * (discordant as f64).sqrt() + 1.0
        };
        for (model, contamination) in [
            ("WN(1)+RW(1e-4)", None),
            ("AR1(0.99,1e-2)+WN(1)", None),
            ("WN(1)+RW(1e-4)", Some("burst(0.5,0.02,1)")),
            ("AR1(0.99,1e-2)+WN(1)", Some("spikes(0.001,5)")),
        ] {
            let r = rates(model, contamination, R, 80_000, SMALL_LAG_SAMPLE);
            eprintln!(
                "{model} {contamination:?}: any level flagged {} / {} (every coefficient / subsample), a decimated level {} / {}, discordant {:?}",
                r.any[0], r.any[1], r.coarse[0], r.coarse[1], r.discordant
            );
            for k in 0..2 {
                let (full, sub) = if k == 0 {
                    (r.any[0], r.any[1])
                } else {
                    (r.coarse[0], r.coarse[1])
                };
                assert!(
                    within(full, sub, r.discordant[k]),
                    "{model} {contamination:?}: {full} vs {sub}"
                );
            }
            if contamination.is_none() {
                let bound = n * (0.05 + 3.0 * (0.05 * 0.95 / n).sqrt());
                assert!((r.any[0] as f64) <= bound && (r.any[1] as f64) <= bound);
                for level in 0..r.z[0][0].len() {
                    let column = |v: usize| r.z[v].iter().map(|z| z[level]).collect::<Vec<_>>();
                    let (full, sub) = (sd(&column(0)), sd(&column(1)));
                    eprintln!("  level {}: z sd {full:.3} / {sub:.3}", level + 1);
                    assert!(
                        (full - sub).abs() <= 0.1,
                        "level {}: {full} vs {sub}",
                        level + 1
                    );
                }
            }
        }
    }

    #[test]
    #[ignore = "Monte Carlo (≈ 1 min in release): cargo xtask verify --full"]
    fn monte_carlo_a_slow_ar1_raises_no_flag_at_the_coarsest_levels() {
        // The reported case: clean AR1(0.999)+WN, N ≈ 10⁶ (here 2^20, levels 1..14 compared),
        // one flag at level 15 (η3 = 29.5, z = 4.1). R = 100 records: the flagged records ≤ α·R + 3 sd =
        // 11.5 (Bonferroni: ≤ α), for the subsample and every coefficient alike.
        const R: u64 = 100;
        let r = rates("AR1(0.999,1e-4)+WN(1)", None, R, 1 << 20, DENSITY);
        eprintln!(
            "flagged {} / {} (every coefficient / subsample), at a decimated level {} / {}",
            r.any[0], r.any[1], r.coarse[0], r.coarse[1]
        );
        let levels = r.z[0][0].len();
        for level in 0..levels {
            let column = |v: usize| r.z[v].iter().map(|z| z[level]).collect::<Vec<_>>();
            let (full, sub) = (column(0), column(1));
            let max = |z: &[f64]| z.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            eprintln!(
                "  level {}: z mean {:.2} / {:.2}, sd {:.2} / {:.2}, max |z| {:.1} / {:.1}",
                level + 1,
                full.iter().sum::<f64>() / R as f64,
                sub.iter().sum::<f64>() / R as f64,
                sd(&full),
                sd(&sub),
                max(&full),
                max(&sub)
            );
        }
        let bound = R as f64 * 0.05 + 3.0 * (R as f64 * 0.05 * 0.95).sqrt();
        assert!(
            (r.any[1] as f64) <= bound,
            "{} of {R} clean records flagged",
            r.any[1]
        );
    }

    fn correlation(a: &[f64], b: &[f64]) -> f64 {
        let n = a.len() as f64;
        let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
        let cov: f64 = a.iter().zip(b).map(|(x, y)| (x - ma) * (y - mb)).sum();
        let va: f64 = a.iter().map(|x| (x - ma).powi(2)).sum();
        let vb: f64 = b.iter().map(|y| (y - mb).powi(2)).sum();
        cov / (va * vb).sqrt()
    }
}
