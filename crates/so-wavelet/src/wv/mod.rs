//! Haar MODWT wavelet variance (docs/theory.md §4.6–4.8).
//!
//! ```text
//! ν̂²_j = (1/M_j)·Σ_{t=2^j}^{N} W̃²_{j,t},   W̃_{j,t} = ½·(x̄_t(m_j) − x̄_{t−m_j}(m_j)),   M_j = N − 2^j + 1
//! ```
//!
//! Conventions (docs/theory.md §0.3): level j = 1..J has averaging length m_j = 2^(j−1), Haar
//! filter width L_j = 2^j and scale τ_j = m_j·Δt; the peer tools (wv, simts, gmwm) label the
//! scales by the width 2^j. The default J is floor(log2 N) − 1. Only boundary-free
//! coefficients are used, so AV̂_overlapping(m_j) = 2·ν̂²_j exactly. ν̂² is in the squared
//! units of the data (per-sample; no Δt factor).
//!
//! * [`wavelet_variance`]: ν̂² per level with an interval (η3 chi-square, Gaussian from Â_j)
//!   or the robust estimate ([`RobustConfig`], §4.8); [`wv_channels`] does several channels
//!   in parallel.
//! * [`WvAccumulator`]: the streaming estimator (chunks of any size, memory ≈ 2^J values);
//!   [`wavelet_variance_into`] is the allocation-free in-memory core (two passes over the
//!   slice whatever J, two threads), equal to the streaming estimate to rounding.
//! * [`wv_covariance`]: the J × J large-sample covariance of ν̂ (for GMWM's Ω and J-test);
//!   [`wv_variances`]: its per-level Gaussian counterpart 2Â_j/M_j.
//! * [`for_each_level`]: the coefficients of one level at a time.
//!
//! ```
//! use so_wavelet::wv::{wavelet_variance, WvConfig};
//! let x: Vec<f64> = (0..4096).map(|k| ((k * 7919) % 1013) as f64 / 1013.0).collect();
//! let est = wavelet_variance(&x, &WvConfig::default()).unwrap();
//! assert_eq!(est.levels.len(), 11); // floor(log2 4096) − 1
//! let l1 = &est.levels[0];
//! assert!(l1.ci_low < l1.wv && l1.wv < l1.ci_high);
//! ```

mod biweight_sums;
mod block_lags;
mod blocked;
mod coefficients;
pub mod contamination;
mod covariance;
mod despike;
pub mod influence;
pub mod interval;
mod kernels;
mod pyramid;
pub mod robust;

pub use coefficients::for_each_level;
pub use contamination::{LevelComparison, compare_classical_robust};
pub use covariance::{wv_covariance, wv_covariance_into};
pub use influence::ScaleInfluence;
pub use interval::{
    AhatPlan, eta3, eta3_interval, gaussian_interval, robust_edf, robust_interval, robust_intervals,
};
pub use pyramid::{
    WvAccumulator, coefficient_count, default_levels, max_levels, wavelet_variance_into,
};
pub use robust::{BiweightConstant, RobustConfig, RobustEstimator};

use crate::WaveletError;
use rayon::prelude::*;

/// Which interval accompanies the classical estimate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum IntervalKind {
    /// Chi-square with η3 = max(M_j/2^j, 1) degrees of freedom (the reference's; streaming-capable).
    /// Robust: chi-square with the robust estimator's EDF η_rob (see [`interval`]).
    #[default]
    Eta3,
    /// Gaussian asymptotic ν̂² ± z·sqrt(2Â_j/M_j) (needs each level's coefficients; O(M log M) per level).
    /// Robust: ν̂²_rob ± z·ν̂²_rob·sqrt(2/η_rob) (see [`interval`]).
    Gaussian,
    /// The peer tools' intervals: η3 for the classical estimate, gmwm's sqrt(1/eff)-widened η3
    /// for the robust one (reproduces `wv::wvar(robust = TRUE)`; over-covers, see [`interval`]).
    Reference,
}

/// Settings of [`wavelet_variance`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WvConfig {
    /// Number of levels J; `None` = floor(log2 N) − 1.
    pub levels: Option<usize>,
    /// Sampling interval Δt in seconds (only for τ_j = m_j·Δt).
    pub dt: f64,
    /// Interval significance level α (0.05 gives 95 % intervals).
    pub alpha: f64,
    /// Interval kind (classical and robust, see [`IntervalKind`]).
    pub interval: IntervalKind,
    /// `Some` for the robust WV (§4.8).
    pub robust: Option<RobustConfig>,
}

impl Default for WvConfig {
    fn default() -> Self {
        WvConfig {
            levels: None,
            dt: 1.0,
            alpha: 0.05,
            interval: IntervalKind::Eta3,
            robust: None,
        }
    }
}

impl WvConfig {
    /// Validates the settings for a series of `n` samples and returns J.
    ///
    /// # Errors
    /// [`WaveletError::TooShort`] (n < 4), [`WaveletError::TooManyLevels`],
    /// [`WaveletError::InvalidArgument`] for Δt ≤ 0, α or efficiency outside (0, 1), J = 0.
    pub fn check(&self, n: usize) -> Result<usize, WaveletError> {
        let levels = self.levels.unwrap_or_else(|| default_levels(n));
        if levels == 0 {
            return Err(WaveletError::InvalidArgument {
                name: "levels",
                value: 0.0,
                reason: "at least one wavelet level is needed".into(),
            });
        }
        pyramid::check_levels(n, levels, levels)?;
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(WaveletError::InvalidArgument {
                name: "dt",
                value: self.dt,
                reason: "the sampling interval must be a positive number of seconds".into(),
            });
        }
        interval::check_alpha(self.alpha)?;
        if let Some(r) = &self.robust {
            robust::ResolvedRobust::new(r)?;
        }
        Ok(levels)
    }
}

/// One level of a wavelet-variance estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WvLevel {
    /// Level j (1-based).
    pub j: usize,
    /// Averaging length m_j = 2^(j−1).
    pub m: usize,
    /// Haar filter width 2^j (the peer tools' "scale").
    pub width: usize,
    /// τ_j = m_j·Δt in seconds.
    pub tau: f64,
    /// ν̂²_j (classical or robust).
    pub wv: f64,
    /// Lower interval bound.
    pub ci_low: f64,
    /// Upper interval bound.
    pub ci_high: f64,
    /// Boundary-free coefficients M_j = N − 2^j + 1.
    pub coefficient_count: usize,
}

/// A wavelet-variance estimate, one entry per level.
#[derive(Debug, Clone, PartialEq)]
pub struct WvEstimate {
    /// Levels j = 1..J.
    pub levels: Vec<WvLevel>,
    /// Samples N.
    pub n: usize,
    /// True for the robust estimate.
    pub robust: bool,
    /// Robust tuning constant c (None for the classical estimate).
    pub tuning_constant: Option<f64>,
    /// α of the intervals.
    pub alpha: f64,
}

impl WvEstimate {
    /// ν̂ = (ν̂²_1..ν̂²_J).
    pub fn wv(&self) -> Vec<f64> {
        self.levels.iter().map(|l| l.wv).collect()
    }

    /// Builds the estimate from a classical ν̂ vector with η3 intervals (the streaming path).
    ///
    /// # Errors
    /// [`WaveletError::InvalidArgument`] for α outside (0, 1) or Δt ≤ 0.
    pub fn from_classical(wv: &[f64], n: usize, dt: f64, alpha: f64) -> Result<Self, WaveletError> {
        WvConfig {
            levels: Some(wv.len()),
            dt,
            alpha,
            ..WvConfig::default()
        }
        .check(n)?;
        let levels = wv
            .iter()
            .enumerate()
            .map(|(i, &v)| {
                let j = i + 1;
                let count = coefficient_count(n, j);
                let (lo, hi) = eta3_interval(v, count, j, alpha)?;
                level(j, dt, v, lo, hi, count)
            })
            .collect::<Result<Vec<_>, WaveletError>>()?;
        Ok(WvEstimate {
            levels,
            n,
            robust: false,
            tuning_constant: None,
            alpha,
        })
    }
}

/// One level of an estimate; [`WaveletError::Overflow`] where the data's squares left the f64
/// range (the estimate would otherwise reach the user as a silent NaN/∞).
fn level(
    j: usize,
    dt: f64,
    wv: f64,
    ci_low: f64,
    ci_high: f64,
    coefficient_count: usize,
) -> Result<WvLevel, WaveletError> {
    if !wv.is_finite() {
        return Err(WaveletError::Overflow {
            what: "wavelet variance",
            at: format!("level {j}"),
            value: wv,
        });
    }
    let m = 1usize << (j - 1);
    Ok(WvLevel {
        j,
        m,
        width: 2 * m,
        tau: m as f64 * dt,
        wv,
        ci_low,
        ci_high,
        coefficient_count,
    })
}

/// The first non-finite sample as an error.
pub(crate) fn check_finite(x: &[f64]) -> Result<(), WaveletError> {
    match x.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(WaveletError::NonFinite {
            index,
            value: x[index],
        }),
        None => Ok(()),
    }
}

/// Haar wavelet variance of `x` with intervals, classical or robust (see [`WvConfig`]).
///
/// # Errors
/// As [`WvConfig::check`], and [`WaveletError::NonFinite`] for a NaN/∞ sample.
pub fn wavelet_variance(x: &[f64], config: &WvConfig) -> Result<WvEstimate, WaveletError> {
    let levels = config.check(x.len())?;
    let n = x.len();
    // Not for the robust estimate with its own intervals, which needs no classical ν̂.
    let classical = || -> Result<Vec<f64>, WaveletError> {
        let mut classical = vec![0.0; levels];
        wavelet_variance_into(&mut WvAccumulator::new(levels)?, x, &mut classical)?;
        Ok(classical)
    };
    match (&config.robust, config.interval) {
        (None, IntervalKind::Eta3 | IntervalKind::Reference) => {
            WvEstimate::from_classical(&classical()?, n, config.dt, config.alpha)
        }
        (None, IntervalKind::Gaussian) => {
            let classical = classical()?;
            let mut plan = AhatPlan::new();
            let mut out = Vec::with_capacity(levels);
            for_each_level(x, levels, |j, w| {
                let v = classical[j - 1];
                let (lo, hi) = gaussian_interval(v, plan.ahat(w), w.len(), config.alpha)?;
                out.push(level(j, config.dt, v, lo, hi, w.len())?);
                Ok(())
            })?;
            Ok(WvEstimate {
                levels: out,
                n,
                robust: false,
                tuning_constant: None,
                alpha: config.alpha,
            })
        }
        (Some(rc), kind) if kind != IntervalKind::Reference => {
            let resolved = robust::ResolvedRobust::new(rc)?;
            let influence = ScaleInfluence::new(rc)?;
            let mut plan = AhatPlan::new();
            let mut out = Vec::with_capacity(levels);
            for_each_robust_level(x, levels, rc.despike, |j, w, excess| {
                let (r, edf) = rayon::join(
                    || debiased(resolved.scale(w), excess),
                    || plan.robust_edf(w, j, &influence),
                );
                let (lo, hi) = robust_interval(r, edf, kind, config.alpha)?;
                out.push(level(j, config.dt, r, lo, hi, w.len())?);
                Ok(())
            })?;
            Ok(WvEstimate {
                levels: out,
                n,
                robust: true,
                tuning_constant: Some(resolved.c),
                alpha: config.alpha,
            })
        }
        (Some(rc), _) => {
            let classical = classical()?;
            let resolved = robust::ResolvedRobust::new(rc)?;
            let mut rob = Vec::with_capacity(levels);
            for_each_robust_level(x, levels, rc.despike, |_, w, excess| {
                rob.push(debiased(resolved.scale(w), excess));
                Ok(())
            })?;
            let class = WvEstimate::from_classical(&classical, n, config.dt, config.alpha)?;
            let triples: Vec<_> = class
                .levels
                .iter()
                .map(|l| (l.wv, l.ci_low, l.ci_high))
                .collect();
            let bounds = robust_intervals(&triples, &rob, rc.efficiency);
            let out = class
                .levels
                .iter()
                .zip(rob.iter().zip(bounds))
                .map(|(l, (&r, (lo, hi)))| WvLevel {
                    wv: r,
                    ci_low: lo,
                    ci_high: hi,
                    ..*l
                })
                .collect();
            Ok(WvEstimate {
                levels: out,
                n,
                robust: true,
                tuning_constant: Some(resolved.c),
                alpha: config.alpha,
            })
        }
    }
}

/// Calls `f(j, coefficients, excess)` with the coefficients the robust ν̂²_j is estimated from
/// and the amount by which their robust scale overstates ν²_j, for j = 1..=`levels`; with
/// `despike`, the coefficients of each level whose window holds no isolated spike (excess 0),
/// or, from the first level where fewer than half are left, the coefficients of `x` with its
/// spikes interpolated and the interpolation's bias e_j (module `despike`,
/// `Despiked::imputation_excess`). Without spikes the excess is 0 at every level.
fn for_each_robust_level<F>(
    x: &[f64],
    levels: usize,
    despike: bool,
    mut f: F,
) -> Result<(), WaveletError>
where
    F: FnMut(usize, &[f64], f64) -> Result<(), WaveletError>,
{
    let mut cleaned = None;
    let mut kept = Vec::new();
    // Levels from the original coefficients without the spikes' windows, then (from the first
    // level where fewer than half are left: the fraction only falls with j) the interpolated
    // series.
    let mut interpolated_from = levels + 1;
    for_each_level(x, levels, |j, w| {
        if j == 1 {
            cleaned = despike.then(|| despike::despike(x, w)).flatten();
        }
        if j >= interpolated_from {
            return Ok(());
        }
        match cleaned
            .as_ref()
            .map(|d| d.clean_coefficients_into(w, j, &mut kept))
        {
            None => f(j, w, 0.0),
            Some(true) => f(j, &kept, 0.0),
            Some(false) => {
                interpolated_from = j;
                Ok(())
            }
        }
    })?;
    let Some(d) = cleaned.filter(|_| interpolated_from <= levels) else {
        return Ok(());
    };
    for_each_level(&d.series, levels, |j, w| {
        if j < interpolated_from {
            Ok(())
        } else {
            f(j, w, d.imputation_excess(j, w.len()))
        }
    })
}

/// The robust ν̂²_j: the scale of the level's coefficients less the interpolation's bias
/// (see `for_each_robust_level`), floored at 0 like the scale itself.
fn debiased(scale: f64, excess: f64) -> f64 {
    (scale - excess).max(0.0)
}

/// Large-sample variances Var̂(ν̂²_j) = 2Â_j/M_j, j = 1..=`levels` (PW00 eq. 312c, docs/theory.md
/// §4.7(c)): the diagonal GMWM weight of §5.2. Â_j comes from one FFT of each level's
/// coefficients, one level in memory at a time.
///
/// # Errors
/// [`WaveletError::TooShort`], [`WaveletError::TooManyLevels`], [`WaveletError::NonFinite`].
pub fn wv_variances(x: &[f64], levels: usize) -> Result<Vec<f64>, WaveletError> {
    let mut plan = AhatPlan::new();
    let mut out = Vec::with_capacity(levels);
    for_each_level(x, levels, |_, w| {
        out.push(2.0 * plan.ahat(w) / w.len() as f64);
        Ok(())
    })?;
    Ok(out)
}

/// [`wavelet_variance`] of several channels (e.g. the six axes of an IMU) in parallel.
///
/// # Errors
/// The error of a failing channel (channels are independent; each is validated as above).
pub fn wv_channels(
    channels: &[&[f64]],
    config: &WvConfig,
) -> Result<Vec<WvEstimate>, WaveletError> {
    channels
        .par_iter()
        .map(|x| wavelet_variance(x, config))
        .collect()
}
