//! The generic AV/WV of a stationary sequence from its autocovariance (docs/theory.md §1.2):
//!
//! $$\mathrm{AV}(m) = \frac{1}{m^2} \Big\lbrack m \big(\gamma(0) - \gamma(m)\big) +
//! \sum_{i=1}^{m-1} i \big(2\gamma(m-i) - \gamma(i) - \gamma(2m-i)\big) \Big\rbrack, \qquad
//! \nu_j^2 = \mathrm{AV}(m_j)/2.$$
//!
//! $O(m)$ per averaging length, given $\gamma(0), \dots, \gamma(2m-1)$. Used for AR(p) and ARMA(p,q) (no closed
//! form) and as the cross-check of every closed form.

/// $\mathrm{AV}(m)$ from $\gamma(0), \dots, \gamma(2m-1)$ (`gamma.len()` $\ge 2m$, $m \ge 1$).
///
/// # Panics
/// If `gamma` is shorter than $2m$ (an internal contract: callers size it from m).
pub fn av_from_autocovariance(gamma: &[f64], m: usize) -> f64 {
    assert!(m >= 1 && gamma.len() >= 2 * m, "need gamma(0..=2m-1)");
    av_within_support(gamma, m, support(&gamma[..2 * m]))
}

/// One past the last non-zero autocovariance.
fn support(gamma: &[f64]) -> usize {
    gamma.iter().rposition(|g| *g != 0.0).map_or(0, |k| k + 1)
}

/// AV(m) when γ(k) = 0 for k ≥ `support`: each of the three sums of the §1.2 formula runs over
/// the lags where its γ is non-zero only, so a short-memory process costs O(support) per m
/// instead of O(m) (an AR(p) whose tail [`so_core::arma::arma_autocovariances`] zeroed).
fn av_within_support(gamma: &[f64], m: usize, support: usize) -> f64 {
    let mf = m as f64;
    let at = |k: usize| if k < support { gamma[k] } else { 0.0 };
    let mut sum = 0.0;
    if support >= 2 * m {
        for i in 1..m {
            sum += i as f64 * (2.0 * gamma[m - i] - gamma[i] - gamma[2 * m - i]);
        }
    } else {
        // γ(m − i) ≠ 0 needs i > m − support, γ(i) needs i < support, γ(2m − i) needs
        // i > 2m − support.
        for i in (m + 1).saturating_sub(support).max(1)..m {
            sum += 2.0 * i as f64 * gamma[m - i];
        }
        for (i, g) in gamma.iter().enumerate().take(m.min(support)).skip(1) {
            sum -= i as f64 * g;
        }
        for i in (2 * m + 1).saturating_sub(support).max(1)..m {
            sum -= i as f64 * gamma[2 * m - i];
        }
    }
    (mf * (at(0) - at(m)) + sum) / (mf * mf)
}

/// $\nu_j^2$, $j = 1, \dots, J$, from $\gamma(0), \dots, \gamma(2^J - 1)$: `out.len()` $= J$,
/// `gamma.len()` $\ge 2^J$.
///
/// # Panics
/// If `gamma` is shorter than $2^J$ (an internal contract, as [`av_from_autocovariance`]).
pub fn wv_from_autocovariance_into(gamma: &[f64], out: &mut [f64]) {
    assert!(gamma.len() >= 1usize << out.len(), "need gamma(0..2^J)");
    let support = support(&gamma[..1usize << out.len()]);
    for (l, o) in out.iter_mut().enumerate() {
        let m = 1usize << l;
        *o = 0.5 * av_within_support(gamma, m, support.min(2 * m));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The §1.2 sum over every lag, zero terms included: what the support shortcut must equal.
    fn av_every_lag(gamma: &[f64], m: usize) -> f64 {
        let sum: f64 = (1..m)
            .map(|i| i as f64 * (2.0 * gamma[m - i] - gamma[i] - gamma[2 * m - i]))
            .sum();
        let mf = m as f64;
        (mf * (gamma[0] - gamma[m]) + sum) / (mf * mf)
    }

    #[test]
    fn the_support_shortcut_equals_the_sum_over_every_lag() {
        // An MA(3)-like support (4 lags) and a longer oscillating one (40 lags), both short
        // against the coarse m and long against the fine ones.
        for support in [4usize, 40] {
            let mut gamma = vec![0.0; 1 << 10];
            for (k, g) in gamma.iter_mut().take(support).enumerate() {
                *g = (0.9f64).powi(k as i32) * (0.7 * k as f64).cos();
            }
            let mut out = vec![0.0; 10];
            wv_from_autocovariance_into(&gamma, &mut out);
            for (l, nu) in out.iter().enumerate() {
                let m = 1usize << l;
                let full = 0.5 * av_every_lag(&gamma, m);
                assert!(
                    (nu - full).abs() <= 1e-14 * full.abs().max(1e-300),
                    "support {support}, m {m}: {nu} vs {full}"
                );
                assert_eq!(av_from_autocovariance(&gamma, m), 2.0 * nu);
            }
        }
    }
}
