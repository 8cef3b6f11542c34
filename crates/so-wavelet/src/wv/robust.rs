//! Robust wavelet variance: M-estimators of the scale of the level-j coefficients
//! (docs/theory.md §4.8).
//!
//! Solve for σ² > 0:  (1/M_j)·Σ_t ψ_c(W̃_{j,t}/σ)² = E_Φ[ψ_c(Z)²],  Z ~ N(0,1);  ν̂²_rob = σ².
//!
//! * Tukey biweight ψ_c(r) = r·(1 − (r/c)²)²·1{|r| ≤ c} — what gmwm/simts/wv implement. The
//!   reference convention is reproduced exactly: coefficients standardised by their sample
//!   standard deviation (divisor M − 1), the squared gap (mean(r²w²) − a(c))² minimised over
//!   s² ∈ [0, 2] with Brent's `fmin` (R's `optimize`, absolute tolerance ε^(1/4) ≈ 1.22e−4),
//!   and c from R's `optimize` of (M²/(2Q) − eff)² over [0, 100] with the reference's
//!   "+8μ18/c¹⁴" term (c = 4.973362 at eff = 0.6). [`BiweightConstant::Corrected`] uses the
//!   true Gaussian efficiency (E[Zχ'])²/(2Var χ), χ = ψ², instead (c ≈ 4.40 at eff = 0.6).
//! * Huber's Proposal 2, ψ_c(r) = max(−c, min(c, r)), c from the same efficiency formula
//!   (c = 1.345 ↔ eff 0.658), solved by the fixed-point iteration σ² ← σ²·mean(ψ²)/E_Φ(ψ²).
//!
//! μ_k = ∫_{−c}^{c} z^k φ(z) dz (truncated Gaussian moments) follow from μ_0 = 2Φ(c) − 1 and
//! μ_{k+2} = (k+1)·μ_k − 2c^{k+1}φ(c).

use super::biweight_sums::{BiweightSums, DIRECT_BELOW};
use crate::WaveletError;
use statrs::function::erf::erfc;

/// R's `optimize` default tolerance, `.Machine$double.eps^0.25`.
pub const R_OPTIMIZE_TOL: f64 = 1.220_703_125e-4;

/// Which efficiency formula turns a target efficiency into the biweight constant c.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum BiweightConstant {
    /// gmwm/simts/wv formula with its "+8μ18/c¹⁴" sign, minimised by R's `optimize`
    /// over [0, 100] (c = 4.973362 at eff 0.6; its true efficiency is 0.727). Matches tests/data/rref.
    #[default]
    Reference,
    /// The true Gaussian efficiency of the biweight scale estimator (c ≈ 4.40 at eff 0.6).
    Corrected,
}

/// The robust scale estimator of the coefficients.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum RobustEstimator {
    /// Tukey biweight (gmwm default).
    Biweight {
        /// Convention for c.
        constant: BiweightConstant,
        /// Absolute tolerance on s² = σ²/var(W̃) of the 1-D minimisation
        /// ([`R_OPTIMIZE_TOL`] reproduces the reference; smaller is more exact).
        tolerance: f64,
    },
    /// Huber's Proposal 2.
    Huber,
}

/// Robust-WV settings: estimator, target Gaussian efficiency in (0, 1), spike removal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobustConfig {
    /// Estimator.
    pub estimator: RobustEstimator,
    /// Target Gaussian efficiency (default 0.6, the gmwm default).
    pub efficiency: f64,
    /// Isolated spikes (two opposite level-1 coefficients beyond 3.5 MAD sd) removed: each
    /// level from its coefficients whose window holds none while at least half are left, the
    /// coarser ones from the series with them interpolated, less the interpolation's bias
    /// (default true; false is the reference estimator; see `wv::despike` in the source).
    pub despike: bool,
}

impl Default for RobustConfig {
    fn default() -> Self {
        RobustConfig {
            estimator: RobustEstimator::Biweight {
                constant: BiweightConstant::Reference,
                tolerance: R_OPTIMIZE_TOL,
            },
            efficiency: 0.6,
            despike: true,
        }
    }
}

fn check_efficiency(eff: f64) -> Result<(), WaveletError> {
    if eff.is_finite() && eff > 0.0 && eff < 1.0 {
        Ok(())
    } else {
        Err(WaveletError::InvalidArgument {
            name: "efficiency",
            value: eff,
            reason: "the Gaussian efficiency of the robust estimator must be in (0, 1), e.g. 0.6"
                .into(),
        })
    }
}

fn std_normal_cdf(x: f64) -> f64 {
    0.5 * erfc(-x / std::f64::consts::SQRT_2)
}

fn std_normal_pdf(x: f64) -> f64 {
    (-0.5 * x * x).exp() / (2.0 * std::f64::consts::PI).sqrt()
}

/// Truncated Gaussian moments μ_0, μ_2, …, μ_{2K} (index k ↦ μ_{2k}).
fn truncated_moments<const K: usize>(c: f64) -> [f64; K] {
    let (cdf, pdf) = (std_normal_cdf(c), std_normal_pdf(c));
    let mut mu = [0.0; K];
    mu[0] = 2.0 * cdf - 1.0;
    let mut cpow = c; // c^(k+1) for k = 0
    for i in 1..K {
        let k = (2 * i - 2) as f64;
        mu[i] = (k + 1.0) * mu[i - 1] - 2.0 * cpow * pdf;
        cpow *= c * c;
    }
    mu
}

/// a(c) = E_Φ[Z²(1 − Z²/c²)⁴·1{|Z| ≤ c}] = E_Φ[ψ_c(Z)²] of the biweight.
pub fn biweight_a(c: f64) -> f64 {
    let mu = truncated_moments::<6>(c);
    let c2 = c * c;
    mu[5] / c2.powi(4) - 4.0 * mu[4] / c2.powi(3) + 6.0 * mu[3] / c2.powi(2) - 4.0 * mu[2] / c2
        + mu[1]
}

/// Gaussian efficiency of the biweight scale estimator at c, with the reference's sign
/// convention or the corrected one (see [`BiweightConstant`]).
pub fn biweight_efficiency(c: f64, convention: BiweightConstant) -> f64 {
    let mu = truncated_moments::<11>(c);
    let c2 = c * c;
    let a = biweight_a(c);
    // M = E[Z⁴w²] − a = E[Z·χ'(Z)] (Stein's identity), w = (1 − z²/c²)².
    let m = mu[6] / c2.powi(4) - 4.0 * mu[5] / c2.powi(3) + 6.0 * mu[4] / c2.powi(2)
        - 4.0 * mu[3] / c2
        + mu[2]
        - a;
    // E[Z⁴w⁴] by the binomial expansion of (1 − z²/c²)⁸.
    let sign18 = match convention {
        BiweightConstant::Reference => 8.0,
        BiweightConstant::Corrected => -8.0,
    };
    let coef = [1.0, -8.0, 28.0, -56.0, 70.0, -56.0, 28.0, sign18, 1.0];
    let e4 = coef
        .iter()
        .enumerate()
        .map(|(i, k)| k * mu[2 + i] / c2.powi(i as i32))
        .sum::<f64>();
    let q = e4 - a * a;
    0.5 * m * m / q
}

/// The biweight tuning constant c for a target Gaussian efficiency.
///
/// `Reference` reproduces gmwm's `find_biwc` (R `optimize` of the squared efficiency gap
/// over [0, 100]); `Corrected` solves eff(c) = target by bisection to machine precision.
///
/// # Errors
/// [`WaveletError::InvalidArgument`] if `efficiency` is not in (0, 1).
pub fn biweight_constant(
    efficiency: f64,
    convention: BiweightConstant,
) -> Result<f64, WaveletError> {
    check_efficiency(efficiency)?;
    Ok(match convention {
        BiweightConstant::Reference => brent_fmin(
            0.0,
            100.0,
            |c| (biweight_efficiency(c, BiweightConstant::Reference) - efficiency).powi(2),
            R_OPTIMIZE_TOL,
        ),
        BiweightConstant::Corrected => bisect_increasing(
            |c| biweight_efficiency(c, BiweightConstant::Corrected) - efficiency,
            0.5,
            50.0,
        ),
    })
}

/// E_Φ[ψ_c(Z)²] of Huber's ψ: 2Φ(c) − 1 − 2cφ(c) + 2c²(1 − Φ(c)).
pub fn huber_a(c: f64) -> f64 {
    let mu = truncated_moments::<2>(c);
    mu[1] + c * c * erfc(c / std::f64::consts::SQRT_2)
}

/// Gaussian efficiency of Huber's Proposal-2 scale: (2μ_2)²/(2·Var(ψ_c²)).
pub fn huber_efficiency(c: f64) -> f64 {
    let mu = truncated_moments::<3>(c);
    let tail = erfc(c / std::f64::consts::SQRT_2); // P(|Z| > c)
    let e2 = mu[1] + c * c * tail;
    let e4 = mu[2] + c.powi(4) * tail;
    (2.0 * mu[1]).powi(2) / (2.0 * (e4 - e2 * e2))
}

/// Huber's c for a target Gaussian efficiency (bisection; eff(c) increases with c).
///
/// # Errors
/// [`WaveletError::InvalidArgument`] if `efficiency` is not in (0, 1).
pub fn huber_constant(efficiency: f64) -> Result<f64, WaveletError> {
    check_efficiency(efficiency)?;
    Ok(bisect_increasing(
        |c| huber_efficiency(c) - efficiency,
        1e-3,
        20.0,
    ))
}

/// Root of an increasing function on [lo, hi] by bisection to adjacent floats.
fn bisect_increasing(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if f(mid) < 0.0 { lo = mid } else { hi = mid }
    }
    0.5 * (lo + hi)
}

/// Brent's derivative-free minimiser on [a, b] (golden section + parabolic steps), the
/// algorithm of R's `optimize` / netlib `fmin` [Brent 1973, ch. 5], stopping when the
/// bracket is within 2·(√ε·|x| + tol/3) of the current point.
pub fn brent_fmin(mut a: f64, mut b: f64, f: impl Fn(f64) -> f64, tol: f64) -> f64 {
    let golden = (3.0 - 5f64.sqrt()) * 0.5;
    let eps = f64::EPSILON.sqrt();
    let mut v = a + golden * (b - a);
    let (mut w, mut x) = (v, v);
    let (mut d, mut e) = (0.0f64, 0.0f64);
    let mut fx = f(x);
    let (mut fv, mut fw) = (fx, fx);
    let tol3 = tol / 3.0;
    loop {
        let xm = (a + b) * 0.5;
        let tol1 = eps * x.abs() + tol3;
        let t2 = tol1 * 2.0;
        if (x - xm).abs() <= t2 - (b - a) * 0.5 {
            return x;
        }
        let (mut p, mut q, mut r) = (0.0, 0.0, 0.0);
        if e.abs() > tol1 {
            r = (x - w) * (fx - fv);
            q = (x - v) * (fx - fw);
            p = (x - v) * q - (x - w) * r;
            q = (q - r) * 2.0;
            if q > 0.0 {
                p = -p
            } else {
                q = -q
            }
            r = e;
            e = d;
        }
        if p.abs() >= (q * 0.5 * r).abs() || p <= q * (a - x) || p >= q * (b - x) {
            e = if x < xm { b - x } else { a - x };
            d = golden * e;
        } else {
            d = p / q;
            let u = x + d;
            if u - a < t2 || b - u < t2 {
                d = if x >= xm { -tol1 } else { tol1 };
            }
        }
        let u = if d.abs() >= tol1 {
            x + d
        } else if d > 0.0 {
            x + tol1
        } else {
            x - tol1
        };
        let fu = f(u);
        if fu <= fx {
            if u < x {
                b = x
            } else {
                a = x
            }
            v = w;
            w = x;
            x = u;
            fv = fw;
            fw = fx;
            fx = fu;
        } else {
            if u < x {
                a = u
            } else {
                b = u
            }
            if fu <= fw || w == x {
                v = w;
                fv = fw;
                w = u;
                fw = fu;
            } else if fu <= fv || v == x || v == w {
                v = u;
                fv = fu;
            }
        }
    }
}

/// Sample variance with divisor M − 1 (two-pass, mean removed).
fn sample_variance(y: &[f64]) -> f64 {
    let mean = lane_sum(y, |v| v) / y.len() as f64;
    lane_sum(y, |v| (v - mean).powi(2)) / (y.len() as f64 - 1.0)
}

/// Σ f(y_i) in eight interleaved partial sums. Why: a sequential sum waits on every add's
/// latency (two such passes per level cost as much as the biweight's table); the lanes
/// vectorise, and round no worse (each lane sums an eighth of the terms).
pub(crate) fn lane_sum(y: &[f64], f: impl Fn(f64) -> f64) -> f64 {
    let mut lanes = [0.0; 8];
    let chunks = y.chunks_exact(8);
    let tail: f64 = chunks.remainder().iter().map(|&v| f(v)).sum();
    for chunk in chunks {
        for (lane, &v) in lanes.iter_mut().zip(chunk) {
            *lane += f(v);
        }
    }
    lanes.iter().sum::<f64>() + tail
}

/// Biweight robust variance of `coefficients` with constant c, the reference convention:
/// s²* = argmin_{s² ∈ \[0,2\]} (mean(r²w(r)²) − a(c))², r = x/s, x = W̃/sd(W̃); ν̂² = s²*·var(W̃).
///
/// Returns 0 for a constant (all-equal) input.
pub fn biweight_scale(coefficients: &[f64], c: f64, tolerance: f64) -> f64 {
    let var = sample_variance(coefficients);
    if coefficients.len() < 2 || var <= 0.0 {
        return 0.0;
    }
    let sd = var.sqrt();
    let a = biweight_a(c);
    if coefficients.len() >= DIRECT_BELOW {
        // Long levels: every trial scale from one table of power sums (module `biweight_sums`).
        return BiweightSums::with(coefficients, sd, c, |sums| {
            brent_fmin(0.0, 2.0, |s2| (sums.mean(s2) - a).powi(2), tolerance)
        }) * var;
    }
    // Standardise first and divide by s afterwards, in the reference's order of operations.
    let standardised: Vec<f64> = coefficients.iter().map(|y| y / sd).collect();
    let inv_c2 = 1.0 / (c * c);
    let gap = |s2: f64| {
        let s = s2.sqrt();
        let mut acc = 0.0;
        for &x in &standardised {
            let r = x / s;
            let r2 = r * r;
            if r.abs() <= c {
                let w = (1.0 - r2 * inv_c2).powi(2);
                acc += r2 * w * w;
            }
        }
        (acc / coefficients.len() as f64 - a).powi(2)
    };
    brent_fmin(0.0, 2.0, gap, tolerance) * var
}

/// Huber Proposal-2 robust variance with constant c: the fixed point of
/// σ² ← σ²·mean(ψ_c(W̃/σ)²)/E_Φ(ψ_c²), started at mean(W̃²), to 1e−13 relative.
pub fn huber_scale(coefficients: &[f64], c: f64) -> f64 {
    let target = huber_a(c);
    let n = coefficients.len() as f64;
    let mut s2 = coefficients.iter().map(|w| w * w).sum::<f64>() / n;
    if s2 <= 0.0 {
        return 0.0;
    }
    for _ in 0..10_000 {
        let s = s2.sqrt();
        let mean_psi2 = coefficients
            .iter()
            .map(|w| (w / s).clamp(-c, c).powi(2))
            .sum::<f64>()
            / n;
        let next = s2 * mean_psi2 / target;
        let done = (next - s2).abs() <= 1e-13 * next;
        s2 = next;
        if done {
            break;
        }
    }
    s2
}

/// A robust estimator with its constant resolved (computed once per estimate).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ResolvedRobust {
    pub estimator: RobustEstimator,
    pub c: f64,
    pub efficiency: f64,
}

impl ResolvedRobust {
    pub fn new(config: &RobustConfig) -> Result<Self, WaveletError> {
        let c = match config.estimator {
            RobustEstimator::Biweight {
                constant,
                tolerance,
            } => {
                if !(tolerance.is_finite() && tolerance > 0.0) {
                    return Err(WaveletError::InvalidArgument {
                        name: "tolerance",
                        value: tolerance,
                        reason:
                            "the minimisation tolerance must be a positive number, e.g. 1.22e-4"
                                .into(),
                    });
                }
                biweight_constant(config.efficiency, constant)?
            }
            RobustEstimator::Huber => huber_constant(config.efficiency)?,
        };
        Ok(ResolvedRobust {
            estimator: config.estimator,
            c,
            efficiency: config.efficiency,
        })
    }

    pub fn scale(&self, coefficients: &[f64]) -> f64 {
        match self.estimator {
            RobustEstimator::Biweight { tolerance, .. } => {
                biweight_scale(coefficients, self.c, tolerance)
            }
            RobustEstimator::Huber => huber_scale(coefficients, self.c),
        }
    }
}
