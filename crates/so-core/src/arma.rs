//! Polynomial tools for AR / MA coefficient vectors (docs/theory.md §2.8).
//!
//! Convention: an AR part is $x_k = \sum_{i=1}^{p} \phi_i x_{k-i} + \dots$, i.e. the
//! polynomial $1 - \sum_i \phi_i z^i$; an MA part is $\dots + w_k + \sum_{i=1}^{q} \theta_i
//! w_{k-i}$, i.e. $1 + \sum_i \theta_i z^i$.

/// Maps partial autocorrelations $r_1, \dots, r_p \in (-1, 1)$ to the AR coefficients
/// $\phi_1, \dots, \phi_p$ by the Durbin–Levinson recursion
/// $\phi_k^{(k)} = r_k$, $\phi_i^{(k)} = \phi_i^{(k-1)} - r_k \phi_{k-i}^{(k-1)}$
/// \[Monahan84\]. Every $r \in (-1, 1)^p$ gives a stationary AR(p), and every stationary AR(p)
/// is reached.
pub fn pacf_to_ar(pacf: &[f64]) -> Vec<f64> {
    let mut phi: Vec<f64> = Vec::with_capacity(pacf.len());
    for (k, &r) in pacf.iter().enumerate() {
        let previous = phi.clone();
        for i in 0..k {
            phi[i] = previous[i] - r * previous[k - 1 - i];
        }
        phi.push(r);
    }
    phi
}

/// Inverse of [`pacf_to_ar`] (the Schur–Cohn step-down recursion). Returns `None` when the AR
/// polynomial $1 - \sum_i \phi_i z^i$ has a root on or inside the unit circle (not stationary).
pub fn ar_to_pacf(phi: &[f64]) -> Option<Vec<f64>> {
    let p = phi.len();
    let mut current = phi.to_vec();
    let mut pacf = vec![0.0; p];
    for k in (0..p).rev() {
        let r = current[k];
        if r.is_nan() || r.abs() >= 1.0 {
            return None;
        }
        pacf[k] = r;
        let denominator = 1.0 - r * r;
        let previous: Vec<f64> = (0..k)
            .map(|i| (current[i] + r * current[k - 1 - i]) / denominator)
            .collect();
        current = previous;
    }
    Some(pacf)
}

/// The e-folding time, in samples, of an AR(p) autocovariance's envelope: −1/ln max_i |z_i|
/// over the inverse roots z_i (the eigenvalues of the state-space transition
/// [`crate::state_space::arma_state_space`]); a ring-down of that many samples for complex
/// roots. 0 for φ = 0, ∞ on or beyond the unit circle.
pub fn ring_down_samples(phi: &[f64]) -> f64 {
    if phi.is_empty() {
        return 0.0;
    }
    let (transition, _) = crate::state_space::arma_state_space(phi, &[]);
    let modulus = transition
        .complex_eigenvalues()
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max);
    if modulus >= 1.0 {
        f64::INFINITY
    } else {
        -1.0 / modulus.ln()
    }
}

/// True when the AR polynomial $1 - \sum_i \phi_i z^i$ has all its roots outside the unit circle.
pub fn is_stationary(phi: &[f64]) -> bool {
    ar_to_pacf(phi).is_some()
}

/// True when the MA polynomial $1 + \sum_i \theta_i z^i$ has all its roots outside the unit
/// circle.
pub fn is_invertible(theta: &[f64]) -> bool {
    let negated: Vec<f64> = theta.iter().map(|t| -t).collect();
    is_stationary(&negated)
}

/// Relative size below which an ARMA autocovariance tail is set to zero: 24 orders of
/// magnitude below double precision's resolution of γ(0).
const NEGLIGIBLE: f64 = 1e-40;

/// Autocovariances $\gamma(k)$, $k = 0, \dots,$ `max_lag`, of the ARMA(p, q) process
/// $x_k = \sum_i \phi_i x_{k-i} + w_k + \sum_j \theta_j w_{k-j}$, $\operatorname{Var}(w) =
/// \sigma_w^2$, for a stationary AR part.
///
/// Solves the $p+1$ linear equations
///
/// $$\gamma(k) - \sum_{i=1}^{p} \phi_i \gamma(|k-i|) = \sigma_w^2 \sum_{j=k}^{q} \theta_j \psi_{j-k},
/// \qquad k = 0, \dots, p,$$
///
/// ($\theta_0 = 1$, $\psi$ the MA(∞) weights) and continues with the recursion for $k > p$
/// \[BD91 §3.3\]. Lags past the point where the autocovariance has decayed below
/// $10^{-40}\gamma(0)$ are exactly zero (callers may skip them).
///
/// `None` when the system is singular or its solution not finite: an AR part on the stationarity
/// boundary to rounding (a PACF that rounds to ±1), whose variance is unbounded.
pub fn arma_autocovariances(
    phi: &[f64],
    theta: &[f64],
    sigma2: f64,
    max_lag: usize,
) -> Option<Vec<f64>> {
    let p = phi.len();
    let q = theta.len();
    let theta_at = |j: usize| -> f64 {
        match j {
            0 => 1.0,
            j if j <= q => theta[j - 1],
            _ => 0.0,
        }
    };
    // ψ_0 = 1, ψ_j = θ_j + Σ_{i=1}^{min(j,p)} φ_i ψ_{j−i}.
    let mut psi = vec![0.0; q + 1];
    for j in 0..=q {
        let mut value = theta_at(j);
        for i in 1..=j.min(p) {
            value += phi[i - 1] * psi[j - i];
        }
        psi[j] = value;
    }
    let ma_term =
        |k: usize| -> f64 { (k..=q).map(|j| theta_at(j) * psi[j - k]).sum::<f64>() * sigma2 };
    let mut gamma = vec![0.0; max_lag.max(p) + 1];
    if p == 0 {
        for (k, g) in gamma.iter_mut().enumerate() {
            *g = ma_term(k);
        }
    } else {
        let mut system = nalgebra::DMatrix::<f64>::zeros(p + 1, p + 1);
        let mut rhs = nalgebra::DVector::<f64>::zeros(p + 1);
        for k in 0..=p {
            system[(k, k)] += 1.0;
            for i in 1..=p {
                system[(k, k.abs_diff(i))] -= phi[i - 1];
            }
            rhs[k] = ma_term(k);
        }
        let solution = system.lu().solve(&rhs)?;
        if solution.iter().any(|g| !g.is_finite()) {
            return None;
        }
        gamma[..=p].copy_from_slice(solution.as_slice());
        // Beyond lag q the recursion is homogeneous, and once 2p consecutive values are below
        // NEGLIGIBLE·γ(0) every later one is too (a stable recursion from negligible initial
        // values stays negligible: its transient growth is far below 1/NEGLIGIBLE), so the rest
        // stays exactly zero. A resonator with r = 0.97 is done in about 3000 lags instead of
        // a whole record's.
        let floor = NEGLIGIBLE * gamma[0].abs();
        let mut small = 0;
        for k in p + 1..gamma.len() {
            let mut value = if k <= q { ma_term(k) } else { 0.0 };
            for i in 1..=p {
                value += phi[i - 1] * gamma[k - i];
            }
            gamma[k] = value;
            small = if value.abs() <= floor { small + 1 } else { 0 };
            if k > q && small >= 2 * p {
                gamma[k + 1..].fill(0.0);
                break;
            }
        }
    }
    gamma.truncate(max_lag + 1);
    Some(gamma)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pacf_round_trip() {
        let pacf = [0.5, -0.3, 0.8, 0.1];
        let phi = pacf_to_ar(&pacf);
        let back = ar_to_pacf(&phi).unwrap();
        for (a, b) in pacf.iter().zip(&back) {
            assert!((a - b).abs() < 1e-14);
        }
    }

    #[test]
    fn stationarity_of_known_polynomials() {
        assert!(is_stationary(&[0.5]));
        assert!(!is_stationary(&[1.0]));
        // x_k = 1.5 x_{k−1} − 0.56 x_{k−2}: roots of 1 − 1.5z + 0.56z² are 1/0.7 and 1/0.8.
        assert!(is_stationary(&[1.5, -0.56]));
        // 1 − 1.5z + 0.5z²: roots 1 and 2, a unit root.
        assert!(!is_stationary(&[1.5, -0.5]));
        assert!(is_invertible(&[0.9]));
        assert!(!is_invertible(&[-1.0]));
    }

    #[test]
    fn arma_autocovariance_matches_closed_forms() {
        // AR1: γ(k) = σ²φ^k/(1−φ²).
        let g = arma_autocovariances(&[0.9], &[], 2.0, 5).unwrap();
        for (k, value) in g.iter().enumerate() {
            let expected = 2.0 * 0.9f64.powi(k as i32) / (1.0 - 0.81);
            assert!((value - expected).abs() < 1e-12 * expected);
        }
        // MA1: γ(0) = σ²(1+θ²), γ(1) = σ²θ, γ(2) = 0.
        let g = arma_autocovariances(&[], &[0.4], 2.0, 3).unwrap();
        let expected = [2.0 * 1.16, 0.8, 0.0, 0.0];
        assert!(g.iter().zip(expected).all(|(a, b)| (a - b).abs() < 1e-15));
        // ARMA11 (docs/theory.md §2.10): γ(1) = σ²(1+φθ)(φ+θ)/(1−φ²).
        let (phi, theta, s2) = (0.7, 0.3, 2.0);
        let g = arma_autocovariances(&[phi], &[theta], s2, 3).unwrap();
        let g0 = s2 * (1.0 + 2.0 * phi * theta + theta * theta) / (1.0 - phi * phi);
        let g1 = s2 * (1.0 + phi * theta) * (phi + theta) / (1.0 - phi * phi);
        assert!((g[0] - g0).abs() < 1e-12 * g0);
        assert!((g[1] - g1).abs() < 1e-12 * g1);
        assert!((g[3] - phi * phi * g1).abs() < 1e-12 * g1);
    }

    #[test]
    fn a_resonators_tail_is_zero_only_once_negligible() {
        // AR(2) with poles r·e^{±iω}, r = 0.97: γ(k) = A·r^k·cos(ωk + c), below 1e-40·γ(0) from
        // k ≈ ln(1e-40)/ln(0.97) ≈ 3000 on.
        let (r, w) = (0.97f64, 1.25f64);
        let phi = [2.0 * r * w.cos(), -r * r];
        let g = arma_autocovariances(&phi, &[], 1.0, 20_000).unwrap();
        assert_eq!(g.len(), 20_001);
        let first_zero = g.iter().position(|v| *v == 0.0).unwrap();
        assert!((2800..3400).contains(&first_zero), "{first_zero}");
        assert!(g[first_zero..].iter().all(|v| *v == 0.0));
        // Before it, the values follow the recursion exactly.
        for k in 2..first_zero {
            assert_eq!(g[k], phi[0] * g[k - 1] + phi[1] * g[k - 2]);
        }
        assert!(g[first_zero - 1].abs() <= 1e-39 * g[0]);
    }

    #[test]
    fn ring_down_is_the_envelope_of_the_largest_root() {
        let (r, w) = (0.935f64, 1.3f64);
        let t = ring_down_samples(&[2.0 * r * w.cos(), -r * r]);
        assert!((t + 1.0 / r.ln()).abs() < 1e-9 * t, "{t}");
        assert!((ring_down_samples(&[0.5]) - 1.0 / 2f64.ln()).abs() < 1e-12);
        assert_eq!(ring_down_samples(&[0.0, 0.0]), 0.0);
        assert_eq!(ring_down_samples(&[1.0]), f64::INFINITY);
    }
}
