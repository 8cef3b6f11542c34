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
//! raises a flag with probability ≤ α). Only levels with η3 = M_j/2^j ≥ 16 are compared: there
//! d_j is close to normal; spikes and bursts show at the fine levels anyway.

use super::influence::ScaleInfluence;
use super::interval::{AhatPlan, normal_quantile};
use super::robust::{ResolvedRobust, RobustConfig};
use super::{debiased, eta3, for_each_robust_level};
use crate::WaveletError;

/// Smallest η3 of a compared level.
const MIN_ETA3: f64 = 16.0;

/// One compared level.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LevelComparison {
    /// Level j.
    pub j: usize,
    /// Classical ν̂²_j.
    pub classical: f64,
    /// Robust ν̂²_rob,j.
    pub robust: f64,
    /// (ν̂²_j − ν̂²_rob,j)/sd of the difference under a clean record.
    pub z: f64,
    /// |z| beyond the Bonferroni bound.
    pub flagged: bool,
}

/// The levels 1..=`levels` of `x` with η3 ≥ 16, compared at family-wise level `alpha`.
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
    super::interval::check_alpha(alpha)?;
    let resolved = ResolvedRobust::new(config)?;
    let influence = ScaleInfluence::new(config)?;
    let mut classical = vec![0.0; levels];
    super::wavelet_variance_into(&mut super::WvAccumulator::new(levels)?, x, &mut classical)?;
    // η3 falls with j: the compared levels are the first ones, and the coarser ones need no
    // robust scale at all.
    let compared = (1..=levels)
        .take_while(|&j| eta3(x.len() + 1 - (1 << j), j) >= MIN_ETA3)
        .count();
    let mut plan = AhatPlan::new();
    let mut out = Vec::with_capacity(compared);
    if compared > 0 {
        for_each_robust_level(x, compared, config.despike, |j, w, bias| {
            // Two cores: the scale's solve and the lag sum's FFTs read the same coefficients.
            let (robust, excess) = rayon::join(
                || debiased(resolved.scale(w), bias),
                || plan.lag_sum(w, j, |r| influence.excess(r)),
            );
            let sd = robust * (excess / w.len() as f64).sqrt();
            let z = (classical[j - 1] - robust) / sd;
            out.push(LevelComparison {
                j,
                classical: classical[j - 1],
                robust,
                z: if z.is_finite() { z } else { 0.0 },
                flagged: false,
            });
            Ok(())
        })?;
    }
    let bound = normal_quantile(alpha / out.len().max(1) as f64);
    for level in &mut out {
        level.flagged = level.z.abs() > bound;
    }
    Ok(out)
}
