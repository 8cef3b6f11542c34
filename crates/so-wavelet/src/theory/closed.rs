//! Closed-form Allan variance $\mathrm{AV}(m)$ and its parameter derivatives for each so-core
//! process (docs/theory.md §2; per-sample parameters, $m$ = averaging length in samples,
//! $\nu^2 = \mathrm{AV}/2$).
//!
//! | process | $\mathrm{AV}(m)$ |
//! |---|---|
//! | WN($\sigma^2$) | $\sigma^2/m$ |
//! | QN($q^2$) | $3 q^2/m^2$ |
//! | RW($\gamma^2$) | $\gamma^2 (2m^2 + 1)/(6m)$ |
//! | DR($\omega$) | $\omega^2 m^2/2$ |
//! | RC | 0 |
//! | RR($\sigma^2$) | $\sigma^2 m^2/2$ (ensemble mean) |
//! | AR1($\phi$, $\sigma^2$) | $\dfrac{\sigma^2 (m - 3\phi - m\phi^2 + 4\phi^{m+1} - \phi^{2m+1})}{m^2 (1-\phi)^2 (1-\phi^2)}$ |
//! | GM($\beta$, $\sigma^2$) | AR1 with $\phi = e^{-\beta \Delta t}$, $\sigma_w^2 = \sigma^2 (1 - \phi^2)$ (§2.7) |
//! | MA1($\theta$, $\sigma^2$) | $\sigma^2 ((1+\theta)^2 m - 3\theta)/m^2$ |
//! | ARMA11($\phi$, $\theta$, $\sigma^2$) | $\dfrac{\sigma^2 \lbrack m (1+\theta)^2 (1-\phi^2) - (\theta+\phi)(1+\theta\phi)(3 - 4\phi^m + \phi^{2m}) \rbrack}{m^2 (1-\phi)^3 (1+\phi)}$ |
//! | SIN($A$, $f_0$) | $A^2 \sin^4(m u) / (m^2 \sin^2 u)$, $u = \pi f_0 \Delta t$ |
//!
//! Each function returns ($\mathrm{AV}$, $\partial \mathrm{AV}/\partial\theta$ in the order of
//! `Process::params()`).

use super::dd::Dd;

/// WN: ($\sigma^2/m$, $\lbrack 1/m \rbrack$).
pub fn wn(sigma2: f64, m: f64) -> (f64, Vec<f64>) {
    (sigma2 / m, vec![1.0 / m])
}

/// QN: ($3 q^2/m^2$, $\lbrack 3/m^2 \rbrack$).
pub fn qn(q2: f64, m: f64) -> (f64, Vec<f64>) {
    (3.0 * q2 / (m * m), vec![3.0 / (m * m)])
}

/// RW: ($\gamma^2 (2m^2+1)/(6m)$, $\lbrack (2m^2+1)/(6m) \rbrack$).
pub fn rw(gamma2: f64, m: f64) -> (f64, Vec<f64>) {
    let k = (2.0 * m * m + 1.0) / (6.0 * m);
    (gamma2 * k, vec![k])
}

/// DR: ($\omega^2 m^2/2$, $\lbrack \omega m^2 \rbrack$).
pub fn dr(omega: f64, m: f64) -> (f64, Vec<f64>) {
    (omega * omega * m * m / 2.0, vec![omega * m * m])
}

/// RR (ensemble mean over the slope): ($\sigma^2 m^2/2$, $\lbrack m^2/2 \rbrack$).
pub fn rr(sigma2: f64, m: f64) -> (f64, Vec<f64>) {
    (sigma2 * m * m / 2.0, vec![m * m / 2.0])
}

/// AR1: ($\mathrm{AV}$, $\lbrack \partial/\partial\phi, \partial/\partial\sigma^2 \rbrack$).
pub fn ar1(phi: f64, sigma2: f64, m: f64) -> (f64, Vec<f64>) {
    ar1_eps(Dd::from(1.0) - Dd::from(phi), sigma2, m)
}

/// AR1 with φ = 1 − ε given through ε (double-double), so that a GM's φ = e^(−βΔt) keeps
/// the digits of ε = −expm1(−βΔt). Numerator and denominator are evaluated in
/// double-double: their (1 − φ)³ cancellation then costs nothing for ε ≳ 1e−8.
fn ar1_eps(eps: Dd, sigma2: f64, m: f64) -> (f64, Vec<f64>) {
    let phi = Dd::from(1.0) - eps;
    let (av, d_phi, d_sigma2) = ar1_eps_at::<true>(eps, phi.powu(m as u64), sigma2, m);
    (av, vec![d_phi, d_sigma2])
}

/// [`ar1_eps`] given φ^m: (AV, ∂/∂φ, ∂/∂σ²); with `DERIVATIVE` false the derivatives are 0
/// and not computed (the AV has the same bits either way).
///
/// The double-double products need a fused multiply-add; without the CPU feature enabled at
/// compile time each one is a call into libm, so on x86-64 CPUs with FMA the same code runs
/// compiled for it ([`ar1_eps_at_fma`]): an FMA is exact either way, so both give the same bits.
fn ar1_eps_at<const DERIVATIVE: bool>(eps: Dd, pm: Dd, sigma2: f64, m: f64) -> (f64, f64, f64) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("fma") {
        // SAFETY: the CPU supports FMA, checked on the line above.
        return unsafe { ar1_eps_at_fma::<DERIVATIVE>(eps, pm, sigma2, m) };
    }
    ar1_eps_kernel::<DERIVATIVE>(eps, pm, sigma2, m)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "fma")]
fn ar1_eps_at_fma<const DERIVATIVE: bool>(eps: Dd, pm: Dd, sigma2: f64, m: f64) -> (f64, f64, f64) {
    ar1_eps_kernel::<DERIVATIVE>(eps, pm, sigma2, m)
}

#[inline(always)]
fn ar1_eps_kernel<const DERIVATIVE: bool>(eps: Dd, pm: Dd, sigma2: f64, m: f64) -> (f64, f64, f64) {
    let one = Dd::from(1.0);
    let phi = one - eps;
    let md = Dd::from(m);
    let (phi2, pm2) = (phi * phi, pm * pm);
    let three = Dd::from(3.0);
    let four = Dd::from(4.0);
    let num = md - three * phi - md * phi2 + four * pm * phi - pm2 * phi;
    let m2_eps2 = md * md * (eps * eps);
    let one_minus_phi2 = eps * (Dd::from(2.0) - eps);
    let den = m2_eps2 * one_minus_phi2;
    let inverse = one / den;
    let unit = num * inverse;
    if !DERIVATIVE {
        return (sigma2 * unit.to_f64(), 0.0, 0.0);
    }
    let dnum = -three - Dd::from(2.0) * md * phi + four * (md + one) * pm
        - (Dd::from(2.0) * md + one) * pm2;
    // d/dφ of (1−φ)²(1−φ²) = −2(1−φ)(1 + φ − 2φ²) = −2ε²(3 − 2ε), free of cancellation.
    let dden = -(Dd::from(2.0) * m2_eps2 * (three - Dd::from(2.0) * eps));
    // One division: d(num/den) = (dnum − (num/den)·dden)/den.
    let dunit = (dnum - unit * dden) * inverse;
    (
        sigma2 * unit.to_f64(),
        sigma2 * dunit.to_f64(),
        unit.to_f64(),
    )
}

/// AR1 through ε at the dyadic m = 2^l, l = 0..`levels`: `f(l, AV, ∂/∂φ, ∂/∂σ²)`, the same
/// values as [`ar1_eps`] level by level (φ^(2^l) by repeated squaring is the product `powu`
/// forms) without its log m multiplications per level; derivatives 0 unless `DERIVATIVE`.
fn ar1_eps_dyadic<const DERIVATIVE: bool>(
    eps: Dd,
    sigma2: f64,
    levels: usize,
    mut f: impl FnMut(usize, f64, f64, f64),
) {
    let mut pm = Dd::from(1.0) - eps;
    for l in 0..levels {
        let (av, d_phi, d_sigma2) = ar1_eps_at::<DERIVATIVE>(eps, pm, sigma2, (1u64 << l) as f64);
        f(l, av, d_phi, d_sigma2);
        pm = pm * pm;
    }
}

/// AR1(φ, σ²) at m = 2^l, l = 0..`levels`: `f(l, AV, ∂/∂φ, ∂/∂σ²)` (as [`ar1`] per level);
/// with `DERIVATIVE` false only the AV (the derivatives passed as 0), for λ = −ln φ ≥ 1e−6
/// from a cancellation-free f64 form, m²(1 − φ)²AV/γ(0) = e^(−λ)·[2m(sinh λ − λ) + G(mλ)],
/// G(u) = 2u − 3 + 4e^(−u) − e^(−2u) (within 3e−15 of the double-double one).
pub fn ar1_dyadic<const DERIVATIVE: bool>(
    phi: f64,
    sigma2: f64,
    levels: usize,
    mut f: impl FnMut(usize, f64, f64, f64),
) {
    if !DERIVATIVE && phi > 0.0 {
        // 1 − φ is exact for φ ≥ 1/2 (Sterbenz), so λ keeps its digits as φ → 1.
        let rate = if phi >= 0.5 {
            -(-(1.0 - phi)).ln_1p()
        } else {
            -phi.ln()
        };
        if rate >= F64_FORM_FROM_RATE {
            let gamma0 = sigma2 / (-(-2.0 * rate).exp_m1());
            for l in 0..levels {
                f(l, gamma0 * ar1_unit_av(rate, (1u64 << l) as f64), 0.0, 0.0);
            }
            return;
        }
    }
    ar1_eps_dyadic::<DERIVATIVE>(Dd::from(1.0) - Dd::from(phi), sigma2, levels, f);
}

/// Decay rate λ from which a value-only AR1/GM evaluation takes the f64 form: the two forms
/// agree to 3e−15 above it. Below it the double-double numerator loses its digits to the
/// (1 − φ)³ cancellation (at λ = 1e−13 and m = 1 it gives −1.2e−6 where the AV is 1e−13), and
/// the Jacobian, still from that form, would disagree with the values (in the GMWM Monte
/// Carlo it cost the J-test of one power replicate whose first step reached λ = 1e−12); both
/// are kept on the same form until the derivatives have a cancellation-free f64 form too.
const F64_FORM_FROM_RATE: f64 = 1e-6;

/// AV(m)/γ(0) of an AR1 of decay rate λ = −ln φ > 0 in plain f64, free of the (1 − φ)³
/// cancellation of the textbook form: with u = mλ,
///
/// ```text
/// m² (1 − φ)² AV/γ(0) = e^(−λ)·[2m (sinh λ − λ) + G(u)],   G(u) = 2u − 3 + 4e^(−u) − e^(−2u),
/// ```
///
/// both terms ≥ 0 (G′(u) = 2(1 − e^(−u))² ≥ 0, G(0) = 0), each from its series where it
/// would cancel (sinh λ − λ for λ < 2, G for u < 1); below λ = 2 the form is divided by λ²
/// throughout, so nothing underflows as λ → 0 (AV/γ(0) → λ(2m³ + m)/(3m²), a random walk).
fn ar1_unit_av(rate: f64, m: f64) -> f64 {
    let u = m * rate;
    let decay = (-rate).exp();
    if rate >= 2.0 {
        let a = -(-rate).exp_m1();
        let num = m * -(-2.0 * rate).exp_m1() - 2.0 * m * rate * decay + decay * excess(u);
        return num / (m * m * a * a);
    }
    // (sinh λ − λ)/λ² = Σ_{k≥1} λ^(2k−1)/(2k+1)!.
    let (mut term, mut sinh_excess) = (rate / 6.0, 0.0);
    for k in 1..40 {
        sinh_excess += term;
        if term <= 1e-18 * sinh_excess {
            break;
        }
        term *= rate * rate / ((2 * k + 2) * (2 * k + 3)) as f64;
    }
    // G(u)/λ² = m²·G(u)/u².
    let g_scaled = if u < 1.0 {
        m * m * excess_series_over_u2(u)
    } else {
        excess(u) / (rate * rate)
    };
    let a_scaled = -(-rate).exp_m1() / rate;
    decay * (2.0 * m * sinh_excess + g_scaled) / (m * m * a_scaled * a_scaled)
}

/// G(u) = 2u − 3 + 4e^(−u) − e^(−2u) directly (for u ≥ 1, where it loses at most a digit).
fn excess(u: f64) -> f64 {
    2.0 * u - 3.0 + 4.0 * (-u).exp() - (-2.0 * u).exp()
}

/// G(u)/u² = Σ_{p≥3} (4(−1)^p − (−2)^p)·u^(p−2)/p! for u < 1.
fn excess_series_over_u2(u: f64) -> f64 {
    let mut sum = 0.0;
    // u^(p−2)/p! and (−1)^p, (−2)^p.
    let (mut power, mut minus_one, mut minus_two) = (u / 6.0, -1.0, -8.0);
    for p in 3..40 {
        let term = (4.0 * minus_one - minus_two) * power;
        sum += term;
        if term.abs() <= 1e-18 * sum.abs() {
            break;
        }
        power *= u / (p + 1) as f64;
        minus_one = -minus_one;
        minus_two *= -2.0;
    }
    sum
}

/// GM(β, σ²) at Δt and m = 2^l, l = 0..`levels`: `f(l, AV, ∂/∂β, ∂/∂σ²)` (as [`gm`] per
/// level); with `DERIVATIVE` false only the AV, from the f64 form of [`ar1_dyadic`] at
/// λ = βΔt ≥ 1e−6.
pub fn gm_dyadic<const DERIVATIVE: bool>(
    beta: f64,
    sigma2: f64,
    dt: f64,
    levels: usize,
    mut f: impl FnMut(usize, f64, f64, f64),
) {
    if !DERIVATIVE && beta * dt >= F64_FORM_FROM_RATE {
        let rate = beta * dt;
        for l in 0..levels {
            f(l, sigma2 * ar1_unit_av(rate, (1u64 << l) as f64), 0.0, 0.0);
        }
        return;
    }
    let map = GmToAr1::new(beta, sigma2, dt);
    ar1_eps_dyadic::<DERIVATIVE>(
        Dd::from(map.eps),
        map.innovation,
        levels,
        |l, av, dp, ds| {
            let (d_beta, d_sigma2) = map.chain(dp, ds);
            f(l, av, d_beta, d_sigma2);
        },
    );
}

/// GM's exact AR1 mapping φ = e^(−βΔt) = 1 − ε, σ_w² = σ²(1 − φ²), and its chain rule.
struct GmToAr1 {
    eps: f64,
    innovation: f64,
    dphi_dbeta: f64,
    dinnov_dbeta: f64,
    one_minus_phi2: f64,
}

impl GmToAr1 {
    fn new(beta: f64, sigma2: f64, dt: f64) -> Self {
        let eps = -(-beta * dt).exp_m1();
        let phi = 1.0 - eps;
        let one_minus_phi2 = eps * (2.0 - eps);
        GmToAr1 {
            eps,
            innovation: sigma2 * one_minus_phi2,
            dphi_dbeta: -dt * phi,
            dinnov_dbeta: 2.0 * sigma2 * dt * phi * phi,
            one_minus_phi2,
        }
    }

    /// (∂/∂β, ∂/∂σ²) from the AR1's (∂/∂φ, ∂/∂σ_w²).
    fn chain(&self, d_phi: f64, d_innovation: f64) -> (f64, f64) {
        (
            d_phi * self.dphi_dbeta + d_innovation * self.dinnov_dbeta,
            d_innovation * self.one_minus_phi2,
        )
    }
}

/// GM($\beta$ \[1/s\], $\sigma^2$ stationary) at $\Delta t$: ($\mathrm{AV}$,
/// $\lbrack \partial/\partial\beta, \partial/\partial\sigma^2 \rbrack$) via the exact AR1 mapping
/// $\phi = e^{-\beta \Delta t}$, $\sigma_w^2 = \sigma^2 (1 - \phi^2)$ (docs/theory.md §2.7).
pub fn gm(beta: f64, sigma2: f64, dt: f64, m: f64) -> (f64, Vec<f64>) {
    let map = GmToAr1::new(beta, sigma2, dt);
    let (av, d) = ar1_eps(Dd::from(map.eps), map.innovation, m);
    let (d_beta, d_sigma2) = map.chain(d[0], d[1]);
    (av, vec![d_beta, d_sigma2])
}

/// MA1: ($\mathrm{AV}$, $\lbrack \partial/\partial\theta, \partial/\partial\sigma^2 \rbrack$).
pub fn ma1(theta: f64, sigma2: f64, m: f64) -> (f64, Vec<f64>) {
    let unit = ((1.0 + theta).powi(2) * m - 3.0 * theta) / (m * m);
    (
        sigma2 * unit,
        vec![sigma2 * (2.0 * (1.0 + theta) * m - 3.0) / (m * m), unit],
    )
}

/// ARMA11: ($\mathrm{AV}$, $\lbrack \partial/\partial\phi, \partial/\partial\theta,
/// \partial/\partial\sigma^2 \rbrack$).
pub fn arma11(phi: f64, theta: f64, sigma2: f64, m: f64) -> (f64, Vec<f64>) {
    let pm = phi.powf(m);
    let a = m * (1.0 + theta).powi(2) * (1.0 - phi * phi);
    let b = (theta + phi) * (1.0 + theta * phi);
    let c = 3.0 - 4.0 * pm + pm * pm;
    let d = m * m * (1.0 - phi).powi(3) * (1.0 + phi);
    let num = a - b * c;
    let unit = num / d;
    let a_phi = -2.0 * m * phi * (1.0 + theta).powi(2);
    let b_phi = (1.0 + theta * phi) + (theta + phi) * theta;
    // dφ^m/dφ = m·φ^(m−1), written as m·φ^m/φ only when φ ≠ 0.
    let pm1 = if m == 1.0 { 1.0 } else { phi.powf(m - 1.0) };
    let c_phi = -4.0 * m * pm1 + 2.0 * m * pm1 * pm;
    let d_phi = m * m * (1.0 - phi).powi(2) * (-2.0 - 4.0 * phi);
    let a_theta = 2.0 * m * (1.0 + theta) * (1.0 - phi * phi);
    let b_theta = (1.0 + theta * phi) + (theta + phi) * phi;
    let dphi = sigma2 * ((a_phi - b_phi * c - b * c_phi) * d - num * d_phi) / (d * d);
    let dtheta = sigma2 * (a_theta - b_theta * c) / d;
    (sigma2 * unit, vec![dphi, dtheta, unit])
}

/// SIN($A$, $f_0$ in Hz) at $\Delta t$: ($\mathrm{AV}$, $\lbrack \partial/\partial A,
/// \partial/\partial f_0 \rbrack$).
pub fn sinusoid(amplitude: f64, freq_hz: f64, dt: f64, m: f64) -> (f64, Vec<f64>) {
    let u = std::f64::consts::PI * freq_hz * dt;
    let (smu, cmu) = (m * u).sin_cos();
    let (su, cu) = u.sin_cos();
    let shape = smu.powi(4) / (m * m * su * su);
    let a2 = amplitude * amplitude;
    let dshape_du =
        (4.0 * m * smu.powi(3) * cmu / (su * su) - 2.0 * smu.powi(4) * cu / su.powi(3)) / (m * m);
    let du_df = std::f64::consts::PI * dt;
    (
        a2 * shape,
        vec![2.0 * amplitude * shape, a2 * dshape_du * du_df],
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_f64_ar1_form_equals_the_double_double_one() {
        // λ from 1e−6 (where the double-double numerator still has 14 digits after its
        // (1 − φ)³ cancellation) to a white noise, m from 1 to 2^45: the value-only f64 form
        // against the double-double kernel (ε = −expm1(−λ) given exactly to both).
        let mut worst = 0.0f64;
        for rate in [
            1e-6f64, 3e-5, 1e-4, 1e-2, 0.3, 0.99, 1.0, 1.7, 2.0, 2.5, 7.0, 40.0, 800.0,
        ] {
            let eps = Dd::from(-(-rate).exp_m1());
            let mut pm = Dd::from(1.0) - eps;
            // γ(0) = 1: σ_w² = 1 − φ².
            let sigma2_w = -(-2.0 * rate).exp_m1();
            for l in 0..46 {
                let m = (1u64 << l) as f64;
                let reference = ar1_eps_kernel::<false>(eps, pm, sigma2_w, m).0;
                let value = ar1_unit_av(rate, m);
                let rel = ((value - reference) / reference).abs();
                assert!(
                    rel < 1e-14,
                    "λ = {rate:e}, m = 2^{l}: {value:e} vs {reference:e}"
                );
                worst = worst.max(rel);
                pm = pm * pm;
            }
        }
        println!("worst relative difference {worst:.2e}");
    }

    #[test]
    fn the_f64_ar1_form_tends_to_the_random_walk_where_double_double_cancels() {
        // λ = 1e−13 … 1e−9 (φ within 1e−9 of 1: the double-double form has lost its digits,
        // e.g. −1.2e−6 for 1e−13 at m = 1): AV/γ(0) = λ(2m³ + m)/(3m²)·(1 + O(λ) + O(u)),
        // u = mλ ≤ 1e−4, the random walk of γ² = 2λγ(0) (docs/theory.md §2.3).
        for rate in [1e-13, 1e-11, 1e-9] {
            for l in 0..17 {
                let m = (1u64 << l) as f64;
                let walk = rate * (2.0 * m * m * m + m) / (3.0 * m * m);
                let value = ar1_unit_av(rate, m);
                let rel = ((value - walk) / walk).abs();
                assert!(
                    rel <= 2.0 * m * rate + 1e-14,
                    "λ = {rate:e}, m = {m}: {value:e} vs {walk:e}"
                );
            }
        }
    }

    #[test]
    fn the_fma_build_and_the_value_only_ar1_form_give_the_same_bits() {
        for eps in [0.7, 1e-3, 1e-9] {
            let eps = Dd::from(eps);
            let phi = Dd::from(1.0) - eps;
            for m in [1u64, 8, 1 << 20] {
                let pm = phi.powu(m);
                let full = ar1_eps_at::<true>(eps, pm, 2.0, m as f64);
                assert_eq!(full, ar1_eps_kernel::<true>(eps, pm, 2.0, m as f64));
                let value = ar1_eps_at::<false>(eps, pm, 2.0, m as f64);
                assert_eq!(value, (full.0, 0.0, 0.0));
            }
        }
    }
}
