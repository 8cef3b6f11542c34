//! AR(1) and AR(2) wavelet variances through the roots of the AR polynomial, in O(1) per level
//! (the generic §1.2 sum costs O(2^J) lags per evaluation, and the GMWM solver evaluates an
//! AR(2) resonator thousands of times).
//!
//! With distinct inverse roots $z_i$ of $z^p - \phi_1 z^{p-1} - \dots - \phi_p$, the
//! autocovariance is $\gamma(h) = \sum_i A_i z_i^h$ for every $h \ge 0$ (the Yule–Walker
//! recursion holds from lag 1 on, negative lags by symmetry), $A$ fitted to
//! $\gamma(0), \dots, \gamma(p-1)$. The §1.2 formula is linear in $\gamma$, and for
//! $\gamma(h) = z^h$ its sums are geometric:
//!
//! $$\mathrm{AV}_z(m) = \frac{1}{m^2}\Big\lbrack m(1 - z^m) + (2 - z^m)(mS_1 - S_2) - S_2 \Big\rbrack,
//! \quad S_1 = \sum_{k=1}^{m-1} z^k = \frac{z - z^m}{1 - z},
//! \quad S_2 = \sum_{k=1}^{m-1} k z^k = \frac{z - m z^m + (m-1) z^{m+1}}{(1 - z)^2},$$
//!
//! so $\mathrm{AV}(m) = \operatorname{Re} \sum_i A_i \mathrm{AV}_{z_i}(m)$. A real root's term
//! is the AR1 closed form with unit variance (φ = z, σ²_w = 1 − z², evaluated in double-double
//! near 1, [`super::closed::ar1`]). For a complex pair the closed sums lose about
//! $\epsilon / |1 - z|^2$ relative to cancellation, and for any pair the $A_i$ lose about
//! $\epsilon / |z_1 - z_2|$: complex roots within [`MIN_GAP`] of 1 (a resonance below ~0.2 % of
//! the sampling rate with a ring-down beyond ~100 samples) and near-double roots are left to the
//! generic sum.

use realfft::num_complex::Complex;
use so_core::arma::arma_autocovariances;

/// Smallest |1 − z| and |z₁ − z₂| for which the closed sums keep ~1e-12 relative accuracy.
const MIN_GAP: f64 = 1e-2;

/// Inverse roots of an AR(1)/AR(2) polynomial, if distinct and inside the unit circle.
fn inverse_roots(phi: &[f64]) -> Option<Vec<Complex<f64>>> {
    let roots = match *phi {
        [a] => vec![Complex::new(a, 0.0)],
        [a, b] => {
            let root = Complex::new(a * a + 4.0 * b, 0.0).sqrt();
            vec![
                (Complex::from(a) + root) / 2.0,
                (Complex::from(a) - root) / 2.0,
            ]
        }
        _ => return None,
    };
    let separated = roots.len() < 2 || (roots[0] - roots[1]).norm() >= MIN_GAP;
    let usable = roots
        .iter()
        .all(|z| z.norm() < 1.0 && (z.im == 0.0 || (Complex::from(1.0) - z).norm() >= MIN_GAP));
    (separated && usable).then_some(roots)
}

/// ν_j² = AV(2^(j−1))/2, j = 1..=`levels`, of AR(p ≤ 2) with coefficients `phi` and innovation
/// variance `sigma2` (module doc); `None` where the closed form is not accurate (then the
/// caller uses the generic sum).
pub(super) fn ar_wv(phi: &[f64], sigma2: f64, levels: usize) -> Option<Vec<f64>> {
    let z = inverse_roots(phi)?;
    let gamma = arma_autocovariances(phi, &[], sigma2, 1)?;
    let weights = match z.len() {
        1 => vec![Complex::from(gamma[0])],
        _ => {
            let first = (Complex::from(gamma[1]) - z[1] * gamma[0]) / (z[0] - z[1]);
            vec![first, Complex::from(gamma[0]) - first]
        }
    };
    let one = Complex::from(1.0);
    // A real root's unit AR1 AV at every level at once.
    let real_units: Vec<Vec<f64>> = z
        .iter()
        .filter(|zi| zi.im == 0.0)
        .map(|zi| {
            let mut units = vec![0.0; levels];
            super::closed::ar1_dyadic::<false>(
                zi.re,
                1.0 - zi.re * zi.re,
                levels,
                |l, av, _, _| {
                    units[l] = av;
                },
            );
            units
        })
        .collect();
    // z^m for m = 2^l by repeated squaring (m reaches 2^39, beyond powi's i32).
    let mut powers = z.clone();
    let mut out = Vec::with_capacity(levels);
    for l in 0..levels {
        let m = (1u64 << l) as f64;
        let mut av = 0.0;
        let mut real = real_units.iter();
        for ((zi, ai), zm) in z.iter().zip(&weights).zip(&powers) {
            if zi.im == 0.0 {
                let unit = real.next().map_or(0.0, |units| units[l]);
                av += ai.re * unit;
                continue;
            }
            let gap = one - zi;
            let s1 = (zi - zm) / gap;
            let s2 = (zi - zm * m + zm * zi * (m - 1.0)) / (gap * gap);
            let unit = (one - zm) * m + (Complex::from(2.0) - zm) * (s1 * m - s2) - s2;
            av += (ai * unit).re / (m * m);
        }
        out.push(0.5 * av);
        for p in powers.iter_mut() {
            *p = *p * *p;
        }
    }
    out.iter().all(|v| v.is_finite()).then_some(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::theory::generic::wv_from_autocovariance_into;

    fn generic(phi: &[f64], sigma2: f64, levels: usize) -> Vec<f64> {
        let gamma = arma_autocovariances(phi, &[], sigma2, 1 << levels).unwrap();
        let mut out = vec![0.0; levels];
        wv_from_autocovariance_into(&gamma, &mut out);
        out
    }

    #[test]
    fn the_closed_form_equals_the_generic_sum() {
        // Resonators (complex roots), real distinct roots of both signs, and an AR(1).
        let cases: [&[f64]; 7] = [
            &[0.606, -0.937],
            &[1.0386, -0.6316],
            &[-0.3, -0.8],
            &[1.2, -0.35],
            &[0.2, 0.5],
            &[0.95],
            &[0.9995, 0.0],
        ];
        for phi in cases {
            let closed = ar_wv(phi, 2.0, 17).expect("well-separated roots");
            for (j, (c, g)) in closed.iter().zip(generic(phi, 2.0, 17)).enumerate() {
                assert!(
                    (c - g).abs() <= 1e-11 * g.abs(),
                    "φ = {phi:?}, level {}: closed {c} vs generic {g}",
                    j + 1
                );
            }
        }
    }

    #[test]
    fn roots_near_one_or_each_other_are_left_to_the_generic_sum() {
        assert!(ar_wv(&[0.97, -0.0], 1.0, 10).is_some());
        // A complex pair at r = 0.999 and 0.1 % of the sampling rate: |1 − z| ≈ 0.006.
        let (r, w) = (0.999f64, 0.006f64);
        assert!(ar_wv(&[2.0 * r * w.cos(), -r * r], 1.0, 10).is_none());
        // A double root at 0.5: φ = (1.0, −0.25).
        assert!(ar_wv(&[1.0, -0.25], 1.0, 10).is_none());
        assert!(ar_wv(&[0.1, 0.2, 0.3], 1.0, 10).is_none());
    }

    #[test]
    fn the_jacobian_within_a_step_of_the_boundary_is_one_sided() {
        use so_core::{Process, ProcessKind};
        // φ₂ = −(1 − 5e−6): the step h = 1e−5·|φ₂| below it leaves the stationary domain.
        let params = [0.5, -(1.0 - 5e-6), 1.0];
        let process = Process::from_params(ProcessKind::Ar { p: 2 }, &params).unwrap();
        let jac = crate::theory::wv_jacobian(&process, 8, 1.0).unwrap();
        let h = 1e-5 * params[1].abs();
        let mut up = params;
        up[1] += h;
        let shifted = Process::from_params(ProcessKind::Ar { p: 2 }, &up).unwrap();
        let (a, b) = (
            crate::theory::wv_theoretical(&shifted, 8, 1.0).unwrap(),
            crate::theory::wv_theoretical(&process, 8, 1.0).unwrap(),
        );
        for j in 0..8 {
            assert_eq!(jac[1][j], (a[j] - b[j]) / h, "level {}", j + 1);
        }
    }
}
