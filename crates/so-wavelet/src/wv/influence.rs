//! Large-sample covariance of the robust (M-estimator) scale of Gaussian Haar coefficients,
//! across lags and levels, from its influence function (docs/theory.md §4.8).
//!
//! The robust ν̂²_j = σ̂² solves (1/M_j)·Σ_t χ(W̃_{j,t}/σ) = b, χ = ψ², b = E_Φ[χ(Z)]. Its
//! influence function at a coefficient w of variance σ² = ν²_j is [Huber & Ronchetti 2009,
//! §5.2; Maronna, Martin & Yohai 2006, §2.5]
//!
//! ```text
//! IF(w) = 2σ²·(χ(w/σ) − b)/m,   m = E_Φ[Z·χ'(Z)] = E_Φ[χ(Z)(Z² − 1)]   (Stein)
//! ```
//!
//! (classical χ = z²: m = 2, IF = w² − σ²), so ν̂²_j − ν²_j ≈ (1/M_j)·Σ_t IF(W̃_{j,t}) and
//!
//! ```text
//! Cov(ν̂²_j, ν̂²_k) ≈ (1/(M_j·M_k))·Σ_{t,s} ν_j·ν_k·g(ρ_jk(t − s)),   ρ_jk(τ) = γ_jk(τ)/(ν_j·ν_k)^½
//! g(ρ) = (4/m²)·Cov(χ(X), χ(Y)),   (X, Y) standard bivariate normal with correlation ρ
//!      = (4/m²)·Σ_{n ≥ 2 even} b_n²·ρⁿ,   b_n = E_Φ[χ(Z)·He_n(Z)]/√(n!)     (Mehler)
//! ```
//!
//! with He_n the Hermite polynomials (χ even: odd n vanish; b_0 is the mean). Since
//! He_2 = z² − 1, b_2 = m/√2 and the first term is exactly 2ρ², the classical Gaussian
//! covariance Cov(W̃²_j, W̃²_k) = 2γ_jk². So the robust covariance is the classical one plus a
//! non-negative excess h(ρ) = g(ρ) − 2ρ² = O(ρ⁴), which only the strongly correlated pairs feel:
//! at ρ = 1 (a coefficient with itself) g(1) = 4·Var χ/m² = 2/eff, eff = m²/(2·Var χ) the true
//! Gaussian efficiency of the estimator (0.727 for the reference biweight constant at the
//! nominal 0.6, see [`super::robust::BiweightConstant`]: g(1) = 2.751 against 2); at the
//! level-1 lag-1 correlation of white noise, |ρ| = ½, g exceeds 2ρ² by 8.5 % only, at
//! |ρ| = ¼ by 1 %. Hence neither "classical/eff" (which inflates every lag) nor the classical
//! covariance (which ignores the efficiency loss) is the robust one.
//!
//! The b_n are computed once by composite Simpson quadrature of χ·He_n·φ (split at the kink
//! ±c of Huber's χ; the biweight's χ vanishes with three derivatives at ±c), n ≤ 40;
//! the rest of the series, Var χ − Σ b_n² ≥ 0, is added as a ρ^42 term, which makes
//! g(1) = 2/eff exact and bounds the truncation error by that remainder times ρ^42.

use super::robust::{ResolvedRobust, RobustConfig, RobustEstimator, biweight_a, huber_a};
use crate::WaveletError;

/// Highest Hermite order kept explicitly (even).
const TERMS: usize = 40;

/// Simpson intervals on [0, c] (and on the Huber tail).
const INTERVALS: usize = 20_000;

/// g(ρ) of the robust scale estimator (module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct ScaleInfluence {
    /// (4/m²)·b_n² for n = 2, 4, …, TERMS, then the remainder (coefficient of ρ^(TERMS+2)).
    coefficients: Vec<f64>,
    efficiency: f64,
    c: f64,
}

impl ScaleInfluence {
    /// The series of the estimator of `config` (its constant c resolved as the estimator does).
    ///
    /// # Errors
    /// [`WaveletError::InvalidArgument`] for an efficiency outside (0, 1) or a bad tolerance.
    pub fn new(config: &RobustConfig) -> Result<Self, WaveletError> {
        let resolved = ResolvedRobust::new(config)?;
        let c = resolved.c;
        let (chi, b): (Box<dyn Fn(f64) -> f64>, f64) = match config.estimator {
            RobustEstimator::Huber => (Box::new(move |z: f64| (z * z).min(c * c)), huber_a(c)),
            RobustEstimator::Biweight { .. } => (
                Box::new(move |z: f64| {
                    if z.abs() > c {
                        0.0
                    } else {
                        z * z * (1.0 - z * z / (c * c)).powi(4)
                    }
                }),
                biweight_a(c),
            ),
        };
        // Moments E[χ·h_n] (h_n = He_n/√n!, even n) and E[χ²] on [0, c] and, for Huber,
        // on the tail [c, c + 12] where χ = c² (φ < 1e−31 beyond).
        let mut moments = vec![0.0; TERMS + 1];
        let mut second = 0.0;
        // √n of the recurrence, once rather than twice per point and order.
        let roots: Vec<f64> = (0..=TERMS).map(|n| (n as f64).sqrt()).collect();
        let mut integrate = |lo: f64, hi: f64| {
            let step = (hi - lo) / INTERVALS as f64;
            for i in 0..=INTERVALS {
                let z = lo + step * i as f64;
                let w = match i {
                    0 => 1.0,
                    _ if i == INTERVALS => 1.0,
                    _ if i % 2 == 1 => 4.0,
                    _ => 2.0,
                };
                // Both halves of the even integrand: 2·∫_0^∞.
                let weight = 2.0 * w * step / 3.0 * (-0.5 * z * z).exp()
                    / (2.0 * std::f64::consts::PI).sqrt();
                let x = chi(z);
                second += weight * x * x;
                let (mut prev, mut cur) = (1.0, z);
                moments[0] += weight * x;
                for n in 1..TERMS {
                    let next = (z * cur - roots[n] * prev) / roots[n + 1];
                    prev = cur;
                    cur = next;
                    if (n + 1) % 2 == 0 {
                        moments[n + 1] += weight * x * cur;
                    }
                }
            }
        };
        integrate(0.0, c);
        if matches!(config.estimator, RobustEstimator::Huber) {
            integrate(c, c + 12.0);
        }
        let m = std::f64::consts::SQRT_2 * moments[2];
        let variance = second - b * b;
        let scale = 4.0 / (m * m);
        let mut coefficients: Vec<f64> = (2..=TERMS)
            .step_by(2)
            .map(|n| scale * moments[n] * moments[n])
            .collect();
        let explicit: f64 = coefficients.iter().sum();
        coefficients.push((scale * variance - explicit).max(0.0));
        Ok(ScaleInfluence {
            coefficients,
            efficiency: m * m / (2.0 * variance),
            c,
        })
    }

    /// The true Gaussian efficiency m²/(2·Var χ) of the estimator (g(1) = 2/eff).
    pub fn efficiency(&self) -> f64 {
        self.efficiency
    }

    /// The tuning constant c.
    pub fn tuning_constant(&self) -> f64 {
        self.c
    }

    /// g(ρ) = Cov(IF(X), IF(Y))/(σ_X²σ_Y²) for unit-variance Gaussian X, Y of correlation ρ.
    pub fn g(&self, rho: f64) -> f64 {
        2.0 * rho * rho + self.excess(rho)
    }

    /// h(ρ) = g(ρ) − 2ρ² ≥ 0, the robust estimator's excess over the classical 2ρ².
    pub fn excess(&self, rho: f64) -> f64 {
        let r2 = rho.clamp(-1.0, 1.0).powi(2);
        // Σ_{i≥1} coefficients[i]·ρ^(2i+2) by Horner in ρ².
        let tail = self.coefficients[1..]
            .iter()
            .rev()
            .fold(0.0, |acc, c| acc * r2 + c);
        tail * r2 * r2
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wv::robust::{BiweightConstant, biweight_efficiency, huber_efficiency};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use rand_distr::StandardNormal;

    fn biweight(constant: BiweightConstant, efficiency: f64) -> RobustConfig {
        RobustConfig {
            estimator: RobustEstimator::Biweight {
                constant,
                tolerance: 1e-10,
            },
            efficiency,
            despike: true,
        }
    }

    #[test]
    fn the_series_sums_to_the_closed_form_efficiency() {
        // g(1) = 2/eff with eff from the closed-form truncated moments (biweight_efficiency's
        // corrected sign is the true efficiency): the quadrature and the series agree.
        for (constant, eff) in [
            (BiweightConstant::Reference, 0.6),
            (BiweightConstant::Corrected, 0.6),
            (BiweightConstant::Corrected, 0.9),
        ] {
            let s = ScaleInfluence::new(&biweight(constant, eff)).unwrap();
            let exact = biweight_efficiency(s.tuning_constant(), BiweightConstant::Corrected);
            assert!(
                (s.efficiency() - exact).abs() < 1e-9,
                "{} {exact}",
                s.efficiency()
            );
            assert!((s.g(1.0) - 2.0 / exact).abs() < 1e-8);
            // The explicit terms carry nearly all of g(1): the remainder is a tail.
            assert!(s.coefficients.last().unwrap() / s.g(1.0) < 1e-3);
        }
        let huber = ScaleInfluence::new(&RobustConfig {
            estimator: RobustEstimator::Huber,
            efficiency: 0.6,
            despike: true,
        })
        .unwrap();
        assert!((huber.efficiency() - huber_efficiency(huber.tuning_constant())).abs() < 1e-8);
        assert!((huber.g(1.0) - 2.0 / 0.6).abs() < 1e-6);
        // The classical term is exact: g(ρ) − 2ρ² = O(ρ⁴).
        assert!(huber.excess(1e-3) < 1e-11);
    }

    #[test]
    fn g_is_the_covariance_of_the_influence_of_correlated_normals() {
        // Monte Carlo of Cov(χ(X), χ(Y))·4/m² at ρ = 0.9 and 0.5 with 4·10⁵ pairs: the sample
        // covariance of χ (|χ| ≤ c²·0.11) has sd ≈ sqrt(Var χ(X)·Var χ(Y)·(1 + ρ_χ²)/R), about
        // 0.4 % of g(1); tolerance 4 sd.
        let config = biweight(BiweightConstant::Reference, 0.6);
        let s = ScaleInfluence::new(&config).unwrap();
        let c = s.tuning_constant();
        let chi = |z: f64| {
            if z.abs() > c {
                0.0
            } else {
                z * z * (1.0 - z * z / (c * c)).powi(4)
            }
        };
        let mut rng = ChaCha8Rng::seed_from_u64(18);
        let r = 400_000;
        for rho in [0.9f64, 0.5] {
            let (mut sx, mut sy, mut sxy, mut sxx) = (0.0, 0.0, 0.0, 0.0);
            for _ in 0..r {
                let a: f64 = rng.sample(StandardNormal);
                let b: f64 = rng.sample(StandardNormal);
                let (x, y) = (a, rho * a + (1.0 - rho * rho).sqrt() * b);
                let (cx, cy) = (chi(x), chi(y));
                sx += cx;
                sy += cy;
                sxy += cx * cy;
                sxx += cx * cx;
            }
            let rf = r as f64;
            let cov = sxy / rf - sx * sy / (rf * rf);
            let var = sxx / rf - (sx / rf).powi(2);
            // g(ρ)/g(1) = Cov(χ(X), χ(Y))/Var χ.
            let mc = cov / var;
            let theory = s.g(rho) / s.g(1.0);
            assert!(
                (mc - theory).abs() < 4.0 * ((1.0 + rho * rho) / rf).sqrt(),
                "rho {rho}: MC {mc}, series {theory}"
            );
        }
    }
}
