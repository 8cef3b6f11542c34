//! The sign of a drift: the record's least-squares slope, its exact variance under a noise
//! model, and the mean-slope test (docs/theory.md §2.4: the WV sees only ω², never its sign).
//!
//! ```text
//! b̂ = Σ_k c_k·x_k,   c_k = (k − m)/S,   m = (N − 1)/2,   S = Σ_k (k − m)² = N(N² − 1)/12,
//! k = 0..N−1 (u per sample);   z = b̂ / sqrt(Var(b̂)),   the drift's sign is known when |z| > z_{1−α/2}
//! ```
//!
//! Under x_k = ω·k + (noise), E b̂ = ω (Σ c_k = 0, Σ c_k·k = 1) and Var(b̂) is that of the noise
//! alone, so z tests ω = 0 with the noise model valued (in [`crate::fit()`], the fitted model
//! without its DR).
//!
//! **Stationary components** (exact, O(N) time and memory): with γ(h) the autocovariance
//! (`so_core::Process::autocovariances`),
//!
//! ```text
//! Var(b̂) = Σ_{|h|<N} γ(h)·R(h),   R(h) = Σ_{i=0}^{L−1} c_i·c_{i+h},   L = N − h
//! ```
//!
//! R(h) in closed form: the first L indices have mean (L − 1)/2 = m − h/2, so
//! Σ_{i<L} (i − m)² = L(L² − 1)/12 + L·h²/4 and Σ_{i<L} (i − m) = −L·h/2; hence
//!
//! ```text
//! S²·R(h) = Σ_{i<L} (i − m)·(i − m + h) = L(L² − 1)/12 + L·h²/4 − L·h²/2 = L·(L² − 1 − 3h²)/12
//! ```
//!
//! (R(0) = 1/S: white noise gives 12σ²/(N³ − N)). The integer L² − 1 − 3h² is formed exactly in
//! i64: it changes sign at L ≈ √3·h, where f64 would cancel.
//!
//! **Random walk** x_k = Σ_{i≤k} w_i, Var(w) = γ²: b̂ = Σ_i w_i·s_i with the suffix sums
//! s_i = Σ_{k≥i} c_k = (N − i)·((N − 1 + i)/2 − m)/S = i(N − i)/(2S) (s_0 = 0, so x_0 = w_0 as
//! simulated and x_0 = 0 as in docs/theory.md §2.3 give the same b̂), and with
//! Σ_{i=0}^{N} i²(N − i)² = (N⁵ − N)/30:
//!
//! ```text
//! Var(b̂) = γ²·Σ_i s_i² = γ²·(N⁵ − N)/(120·S²) = (6/5)·γ²·(N² + 1)/(N(N² − 1))   ≈ 6γ²/(5N)
//! ```
//!
//! **Deterministic and random constants:** a DR adds ω to the mean of b̂ and nothing to its
//! variance; a random constant adds nothing (Σ c_k = 0); a random ramp x_k = r·k adds r, so
//! Var(r) = σ²_RR. A component whose autocovariance so-core does not give has no test.
//!
//! Replicates r = 1..R of lengths N_r (independent runs of one sensor) are combined with the
//! weights w_r = N_r³ (the precision of b̂_r in white noise):
//! b̂ = Σ w_r·b̂_r / Σ w_r, Var(b̂) = Σ w_r²·Var(b̂_r) / (Σ w_r)².

use so_core::{CoreError, Process};
use statrs::distribution::{ContinuousCDF, Normal};

use crate::error::Result;
use crate::fit::{FitWarning, GmwmFit, ParamEstimate};
use crate::inference::normal_quantile;
use crate::node_rule::{piece_log2, sum_in_pieces};

/// The least-squares slope of a record (one series or combined replicates).
#[derive(Debug, Clone, PartialEq)]
pub struct Trend {
    /// b̂ (u per sample).
    pub slope: f64,
    /// N_r of each replicate behind b̂ (one entry for a single series).
    pub lengths: Vec<usize>,
}

/// The mean-slope test H₀: ω = 0 (two-sided).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlopeTest {
    /// b̂ (u per sample).
    pub slope: f64,
    /// sqrt(Var(b̂)) under the noise model (u per sample).
    pub se: f64,
    /// z = b̂/se.
    pub z: f64,
    /// 2·(1 − Φ(|z|)).
    pub p_value: f64,
}

fn replicate_weight(n: usize) -> f64 {
    (n as f64).powi(3)
}

impl Trend {
    /// b̂ of `x`; `None` for fewer than 2 samples or a non-finite slope.
    pub fn from_series(x: &[f64]) -> Option<Trend> {
        let n = x.len();
        if n < 2 {
            return None;
        }
        let nf = n as f64;
        let centre = 0.5 * (nf - 1.0);
        let mean = x.iter().sum::<f64>() / nf;
        let sxy: f64 = x
            .iter()
            .enumerate()
            .map(|(k, v)| (k as f64 - centre) * (v - mean))
            .sum();
        let slope = sxy / slope_denominator(n);
        slope.is_finite().then(|| Trend {
            slope,
            lengths: vec![n],
        })
    }

    /// The replicates' common slope (weights N_r³); `None` when one of them has no slope.
    pub fn combine<'a>(parts: impl IntoIterator<Item = Option<&'a Trend>>) -> Option<Trend> {
        let (mut sum, mut total, mut lengths) = (0.0, 0.0, Vec::new());
        for part in parts {
            let part = part?;
            // A combined part carries its own weights: Σ w_r over its lengths.
            let w: f64 = part.lengths.iter().map(|&n| replicate_weight(n)).sum();
            sum += w * part.slope;
            total += w;
            lengths.extend(&part.lengths);
        }
        (total > 0.0).then(|| Trend {
            slope: sum / total,
            lengths,
        })
    }

    /// Var(b̂) under the independent components `noise` (u² per sample²); `None` when one of
    /// them has no known slope variance.
    ///
    /// # Errors
    /// An invalid `dt` for a component whose autocovariance depends on it (GM, SIN, BI).
    pub fn variance(&self, noise: &[Process], dt: f64) -> Result<Option<f64>> {
        let (mut sum, mut total) = (0.0, 0.0);
        for &n in &self.lengths {
            let mut v = 0.0;
            for p in noise {
                let Some(part) = slope_variance(p, n, dt)? else {
                    return Ok(None);
                };
                v += part;
            }
            let w = replicate_weight(n);
            sum += w * w * v;
            total += w;
        }
        Ok(Some(sum / (total * total)))
    }

    /// The mean-slope test under `noise`; `None` when Var(b̂) is unknown or 0.
    ///
    /// # Errors
    /// As [`Trend::variance`].
    pub fn test(&self, noise: &[Process], dt: f64) -> Result<Option<SlopeTest>> {
        let Some(var) = self.variance(noise, dt)? else {
            return Ok(None);
        };
        if !(var > 0.0 && var.is_finite()) {
            return Ok(None);
        }
        let se = var.sqrt();
        let z = self.slope / se;
        Ok(Some(SlopeTest {
            slope: self.slope,
            se,
            z,
            p_value: 2.0 * Normal::standard().sf(z.abs()),
        }))
    }
}

/// S = Σ_k (k − m)² = N(N² − 1)/12.
fn slope_denominator(n: usize) -> f64 {
    let nf = n as f64;
    nf * (nf * nf - 1.0) / 12.0
}

/// S²·R(h) = L(L² − 1 − 3h²)/12, L = N − h (module doc). The integer L² − 1 − 3h² is formed
/// exactly (i64 below N = 2³⁰, where 3N² < 2⁶³; i128 above) and is exact in f64 while
/// 3N² < 2⁵³ (N < 5.4·10⁷), so only the product and the division round there.
fn scaled_weight_autocorrelation(n: usize, h: usize) -> f64 {
    let l = n - h;
    let bracket = if n < 1 << 30 {
        let (l, h) = (l as i64, h as i64);
        (l * l - 1 - 3 * h * h) as f64
    } else {
        let (l, h) = (l as i128, h as i128);
        (l * l - 1 - 3 * h * h) as f64
    };
    l as f64 * bracket / 12.0
}

/// Var(b̂) of `n` samples of the single component `process` (u² per sample², module doc);
/// `None` when so-core gives no autocovariance of it and it is none of RW, DR, RC, RR.
///
/// # Errors
/// An invalid `dt` for a component whose autocovariance depends on it (GM, SIN, BI).
pub fn slope_variance(process: &Process, n: usize, dt: f64) -> Result<Option<f64>> {
    if n < 2 {
        return Ok(None);
    }
    let s = slope_denominator(n);
    let variance = match process {
        Process::RandomWalk(p) => {
            let nf = n as f64;
            1.2 * p.gamma2() * (nf * nf + 1.0) / (nf * (nf * nf - 1.0))
        }
        Process::Drift(_) | Process::RandomConstant(_) => 0.0,
        Process::RandomRamp(p) => p.sigma2(),
        stationary => {
            let Some((gamma0, tail)) = stationary_tail(stationary, n, dt)? else {
                return Ok(None);
            };
            (gamma0 * s + 2.0 * tail) / (s * s)
        }
    };
    Ok(Some(variance))
}

/// Records longer than 2^this with a geometric autocovariance of ratio in (0, 1) decaying over
/// more than a few hundred lags ([`piece_log2`]) are summed in pieces.
const PIECES_FROM_LOG2: u32 = 16;

/// γ(0) and Σ_{h=1}^{N−1} γ(h)·S²R(h) of a stationary component; `None` when it has no
/// autocovariance. Zero autocovariances (WN beyond lag 0, an AR/GM past underflow) add exactly
/// +0 and are skipped: a geometric one (AR1, GM, ARMA11) is walked by so-core's own recurrence
/// until it underflows, or, slowly decaying over a long record, summed in pieces; neither
/// needs an N-long vector.
fn stationary_tail(process: &Process, n: usize, dt: f64) -> Result<Option<(f64, f64)>> {
    let weighted = |(h, g): (usize, f64)| g * scaled_weight_autocorrelation(n, h);
    if let Some(geometric) = process.geometric_autocovariance(dt)? {
        let rate = -geometric.ratio.ln();
        // A slowly decaying γ over a long record: γ(h)·S²R(h) is a cubic times e^{−λh}, summed
        // exactly in pieces (O(N·λ) nodes instead of N terms).
        let decaying = geometric.ratio > 0.0 && geometric.ratio < 1.0;
        let pieced = (decaying && n > 1 << PIECES_FROM_LOG2).then(|| piece_log2(rate));
        if let Some(log2) = pieced.flatten() {
            let (g1, last) = (geometric.gamma1, n as i64 - 1);
            let tail = sum_in_pieces(1, last, log2, |h| {
                let gamma = g1 * (-rate * (h - 1) as f64).exp();
                (weighted((h as usize, gamma)), 0.0)
            });
            return Ok(Some((geometric.gamma0, tail.0)));
        }
        let tail = geometric
            .iter()
            .enumerate()
            .take(n)
            .skip(1)
            .take_while(|&(_, g)| g != 0.0)
            .map(weighted)
            .sum();
        return Ok(Some((geometric.gamma0, tail)));
    }
    let support = match process {
        Process::WhiteNoise(_) => 0,
        Process::QuantizationNoise(_) | Process::Ma1(_) => 1,
        _ => n - 1,
    };
    let gamma = match process.autocovariances(support.min(n - 1), dt) {
        Ok(g) => g,
        Err(CoreError::NotStationary { .. }) => return Ok(None),
        Err(e) => return Err(e.into()),
    };
    let tail = gamma
        .iter()
        .copied()
        .enumerate()
        .skip(1)
        .filter(|&(_, g)| g != 0.0)
        .map(weighted)
        .sum();
    Ok(Some((gamma[0], tail)))
}

/// ω stays |ω| (the fit's ω ≥ 0); each DR component gets a derived `slope` (b̂ with its se and
/// interval b̂ ± z_{1−α/2}·se, u per sample, signed) when the mean-slope test under the fitted
/// model without its DR rejects ω = 0 at the fit's α, and a warning that the record does not
/// determine the sign otherwise.
///
/// se(b̂) is only as good as the fitted noise. A random walk that a strong drift hides at every
/// level where it would rise above the white noise is fitted too small, and so is se(b̂): for
/// WN(1)+RW(1e−6)+DR(−1e−4) at N = 2^14 (seed 3) the fit gives 1.6e−6 against the true 8.7e−6.
/// Only a large drift hides a walk: to pass it even at the coarsest level, L = N/2,
/// ω²L²/16 > γ²L/12 needs |ω| > 1.5·sd(b̂) (sd² ≈ 6γ²/(5N)), and hiding it at the finer
/// levels needs more. So the sign is then rarely in doubt (in that example z = −55 where b̂ is
/// 10.4 true sd below 0), but the slope's interval is too narrow.
pub(crate) fn sign_drift(result: &mut GmwmFit, trend: Option<&Trend>) -> Result<()> {
    let drifts: Vec<usize> = (0..result.components.len())
        .filter(|&c| matches!(result.model.components()[c], Process::Drift(_)))
        .collect();
    if drifts.is_empty() {
        return Ok(());
    }
    let noise: Vec<Process> = result
        .model
        .components()
        .iter()
        .filter(|p| !matches!(p, Process::Drift(_)))
        .cloned()
        .collect();
    let test = match trend {
        Some(t) => t.test(&noise, result.dt)?,
        None => None,
    };
    let critical = normal_quantile(1.0 - result.alpha / 2.0);
    for c in drifts {
        let warning = match test {
            Some(t) if t.z.abs() > critical => {
                result.components[c].derived.push(ParamEstimate {
                    name: "slope".into(),
                    value: t.slope,
                    se: t.se,
                    ci_low: t.slope - critical * t.se,
                    ci_high: t.slope + critical * t.se,
                });
                continue;
            }
            Some(t) => FitWarning::DriftSignUndetermined {
                component: c,
                z: t.z,
                critical,
            },
            None => FitWarning::NoSlopeTest {
                component: c,
                reason: if trend.is_some() {
                    "the fitted noise gives the slope no known, positive variance"
                } else {
                    "the moments carry no series slope"
                },
            },
        };
        result.warnings.push(warning);
    }
    Ok(())
}
