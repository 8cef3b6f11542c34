//! Theoretical Haar wavelet variance $\nu_j^2(\theta)$, Allan variance $\mathrm{AV}(m; \theta)$
//! and the Jacobian $\partial\nu_j^2/\partial\theta$ of every so-core process and of composite
//! models (docs/theory.md §1.2, §1.4, §2):
//!
//! $$\nu_j^2(\theta) = \frac{\mathrm{AV}(m_j; \theta)}{2}, \quad m_j = 2^{j-1}; \qquad
//! \text{model: } \nu_j^2 = \sum_c \nu_{j,c}^2(\theta_c).$$
//!
//! Conventions: per-sample parameters in the order of `Process::params()` (docs/cli.md), except
//! GM $\beta$ (1/s) and SIN $f_0$ (Hz), which need $\Delta t$; $\nu^2$ is in the squared units of
//! the data.
//! Closed forms ([`closed`]) exist for WN, QN, RW, DR, RC (= 0), RR (ensemble mean), AR1,
//! GM (via its exact AR1 mapping at Δt), MA1, ARMA11 and SIN; BI is the sum of its GM
//! components (§2.12(a)); the WV of AR(1)/AR(2) with distinct roots away from 1 is the sum
//! over its roots' geometric autocovariances (module `ar_roots`). Other AR(p) and ARMA(p,q) use
//! the generic $O(m)$ formula from $\gamma(k)$ ([`generic`], §1.2), which also cross-checks
//! every closed form in the tests.
//!
//! Jacobians are analytic for every closed form and for BI's B. For AR(p), ARMA(p,q) and
//! BI's τ bounds (which change the number of GM terms, a piecewise-constant map) they are
//! central differences in the natural parameter with step
//! $h = 10^{-5} \max(|\theta_p|, 10^{-3})$ (truncation $O(h^2) \approx 10^{-10}$ relative),
//! documented fallback as docs/theory.md §5.5 allows; one-sided where a step would leave the
//! stationary domain (an AR(p) within h of its boundary).
//!
//! ```
//! use so_core::Model;
//! use so_wavelet::theory::{model_wv, model_wv_jacobian};
//! let model: Model = "WN(1)+RW(1e-4)".parse().unwrap();
//! let nu = model_wv(&model, 10, 1.0).unwrap();
//! assert!((nu[0] - (0.5 + 1e-4 * 0.25)).abs() < 1e-15); // σ²/2 + γ²(2+1)/12
//! let jac = model_wv_jacobian(&model, 10, 1.0).unwrap(); // jac[param][level]
//! assert_eq!(jac.len(), 2);
//! ```

mod ar_roots;
pub mod closed;
mod dd;
pub mod generic;

use crate::WaveletError;
use so_core::{Model, Process};

fn check_levels(levels: usize) -> Result<(), WaveletError> {
    if (1..=40).contains(&levels) {
        Ok(())
    } else {
        Err(WaveletError::InvalidArgument {
            name: "levels",
            value: levels as f64,
            reason: "the theoretical wavelet variance supports levels J in 1..=40".into(),
        })
    }
}

fn check_m(m: usize) -> Result<(), WaveletError> {
    if m == 0 {
        return Err(WaveletError::InvalidArgument {
            name: "m",
            value: 0.0,
            reason: "the averaging length m must be at least 1 sample".into(),
        });
    }
    Ok(())
}

/// Whether [`closed_av`] has a closed form for `process` (all but AR(p), ARMA(p,q), BI).
fn has_closed_form(process: &Process) -> bool {
    !matches!(
        process,
        Process::Ar(_) | Process::Arma(_) | Process::BiasInstability(_)
    )
}

/// Closed-form (AV(m), ∂AV/∂θ) when the process has one; `None` for AR(p), ARMA(p,q), BI.
fn closed_av(process: &Process, m: usize, dt: f64) -> Option<(f64, Vec<f64>)> {
    let m = m as f64;
    Some(match process {
        Process::WhiteNoise(p) => closed::wn(p.sigma2(), m),
        Process::QuantizationNoise(p) => closed::qn(p.q2(), m),
        Process::RandomWalk(p) => closed::rw(p.gamma2(), m),
        Process::Drift(p) => closed::dr(p.omega(), m),
        Process::RandomConstant(_) => (0.0, vec![0.0]),
        Process::RandomRamp(p) => closed::rr(p.sigma2(), m),
        Process::Ar1(p) => closed::ar1(p.phi(), p.sigma2(), m),
        Process::GaussMarkov(p) => closed::gm(p.beta(), p.sigma2(), dt, m),
        Process::Ma1(p) => closed::ma1(p.theta(), p.sigma2(), m),
        Process::Arma11(p) => closed::arma11(p.phi(), p.theta(), p.sigma2(), m),
        Process::Sinusoid(p) => closed::sinusoid(p.amplitude(), p.freq_hz(), dt, m),
        Process::Ar(_) | Process::Arma(_) | Process::BiasInstability(_) => return None,
    })
}

/// $\mathrm{AV}(m)$ of a stationary process by the generic §1.2 formula ($\gamma$ from so-core).
///
/// # Errors
/// [`WaveletError::Core`] (e.g. `NotStationary` for RW, DR, RC, RR) or $m = 0$.
pub fn av_generic(process: &Process, m: usize, dt: f64) -> Result<f64, WaveletError> {
    check_m(m)?;
    let gamma = process.autocovariances(2 * m, dt)?;
    Ok(generic::av_from_autocovariance(&gamma, m))
}

/// $\nu_j^2$, $j = 1, \dots,$ `levels`, by the generic §1.2 formula (one evaluation of
/// $\gamma(0), \dots, \gamma(2^J)$).
///
/// # Errors
/// As [`av_generic`].
pub fn wv_generic(process: &Process, levels: usize, dt: f64) -> Result<Vec<f64>, WaveletError> {
    check_levels(levels)?;
    let gamma = process.autocovariances(1usize << levels, dt)?;
    let mut out = vec![0.0; levels];
    generic::wv_from_autocovariance_into(&gamma, &mut out);
    Ok(out)
}

/// Theoretical $\mathrm{AV}(m)$ of one process (closed form, or generic for AR(p)/ARMA(p,q), or
/// the sum over BI's GMs). `m` is the averaging length in samples, $\tau = m \Delta t$.
///
/// # Errors
/// [`WaveletError::Core`] for a `dt` the process rejects; $m = 0$.
pub fn av_theoretical(process: &Process, m: usize, dt: f64) -> Result<f64, WaveletError> {
    check_m(m)?;
    process.check_sampling(dt)?;
    if let Some((av, _)) = closed_av(process, m, dt) {
        return Ok(av);
    }
    match process {
        Process::BiasInstability(bi) => Ok(bi
            .gauss_markovs()
            .iter()
            .map(|g| closed::gm(g.beta(), g.sigma2(), dt, m as f64).0)
            .sum()),
        _ => av_generic(process, m, dt),
    }
}

/// Theoretical $\nu_j^2 = \mathrm{AV}(m_j)/2$ of one process, $j = 1, \dots,$ `levels`.
///
/// # Errors
/// As [`av_theoretical`]; levels outside 1..=40.
pub fn wv_theoretical(process: &Process, levels: usize, dt: f64) -> Result<Vec<f64>, WaveletError> {
    check_levels(levels)?;
    process.check_sampling(dt)?;
    match process {
        Process::Ar(ar) => match ar_roots::ar_wv(ar.phi(), ar.sigma2(), levels) {
            Some(nu) => Ok(nu),
            None => wv_generic(process, levels, dt),
        },
        Process::Arma(_) => wv_generic(process, levels, dt),
        Process::Ar1(_) | Process::GaussMarkov(_) => {
            let mut nu = vec![0.0; levels];
            dyadic::<false>(process, dt, levels, |l, av, _, _| nu[l] = 0.5 * av);
            Ok(nu)
        }
        _ => (0..levels)
            .map(|l| Ok(0.5 * av_theoretical(process, 1usize << l, dt)?))
            .collect(),
    }
}

/// $\partial\nu_j^2/\partial\theta_p$ of one process: `out[p][j−1]`, $p$ in the order of
/// `Process::params()`.
///
/// # Errors
/// As [`wv_theoretical`], plus [`WaveletError::Core`] if a central-difference step leaves
/// the parameter's valid range (e.g. an AR(p) at the stationarity boundary).
pub fn wv_jacobian(
    process: &Process,
    levels: usize,
    dt: f64,
) -> Result<Vec<Vec<f64>>, WaveletError> {
    check_levels(levels)?;
    process.check_sampling(dt)?;
    let n_params = process.params().len();
    let mut out = vec![vec![0.0; levels]; n_params];
    if has_closed_form(process) {
        closed_wv_and_jacobian(process, dt, &mut vec![0.0; levels], &mut out);
        return Ok(out);
    }
    let params = process.params();
    let analytic_b = matches!(process, Process::BiasInstability(_));
    for p in 0..n_params {
        if analytic_b && p == 0 {
            // ν² ∝ B² (every σ_i² = B² ln r/π): ∂ν²/∂B = 2ν²/B, and 0·B⁻¹ → use B = 1.
            let mut unit = params.clone();
            unit[0] = 1.0;
            let base = wv_theoretical(&Process::from_params(process.kind(), &unit)?, levels, dt)?;
            for (o, b) in out[0].iter_mut().zip(&base) {
                *o = 2.0 * params[0] * b;
            }
            continue;
        }
        let h = 1e-5 * params[p].abs().max(1e-3);
        let shifted = |delta: f64| -> Result<Vec<f64>, WaveletError> {
            let mut q = params.clone();
            q[p] += delta;
            wv_theoretical(&Process::from_params(process.kind(), &q)?, levels, dt)
        };
        // Within h of the stationarity boundary (an AR(p) whose PACF is near ±1) one of the
        // two steps leaves the domain: the one-sided difference on the other side, O(h).
        let (up, down, span) = match (shifted(h), shifted(-h)) {
            (Ok(up), Ok(down)) => (up, down, 2.0 * h),
            (Ok(up), Err(_)) => (up, wv_theoretical(process, levels, dt)?, h),
            (Err(_), Ok(down)) => (wv_theoretical(process, levels, dt)?, down, h),
            (Err(e), Err(_)) => return Err(e),
        };
        for (o, (u, d)) in out[p].iter_mut().zip(up.iter().zip(&down)) {
            *o = (u - d) / span;
        }
    }
    Ok(out)
}

/// ν² (`nu[j−1]`) and ∂ν²/∂θ (`jacobian[p][j−1]`) of a process with a closed form, from one
/// evaluation per level.
fn closed_wv_and_jacobian(process: &Process, dt: f64, nu: &mut [f64], jacobian: &mut [Vec<f64>]) {
    let levels = nu.len();
    let mut store = |l: usize, av: f64, d0: f64, d1: f64| {
        nu[l] = 0.5 * av;
        jacobian[0][l] = 0.5 * d0;
        jacobian[1][l] = 0.5 * d1;
    };
    if dyadic::<true>(process, dt, levels, &mut store) {
        return;
    }
    for (l, value) in nu.iter_mut().enumerate() {
        if let Some((av, d)) = closed_av(process, 1usize << l, dt) {
            *value = 0.5 * av;
            for (column, dp) in jacobian.iter_mut().zip(d) {
                column[l] = 0.5 * dp;
            }
        }
    }
}

/// AR1 and GM at m = 2^l, l = 0..`levels`, in one pass ([`closed::ar1_dyadic`],
/// [`closed::gm_dyadic`]): `f(l, AV, ∂/∂θ₀, ∂/∂θ₁)`; false (nothing called) for any other
/// process.
fn dyadic<const DERIVATIVE: bool>(
    process: &Process,
    dt: f64,
    levels: usize,
    f: impl FnMut(usize, f64, f64, f64),
) -> bool {
    match process {
        Process::Ar1(p) => closed::ar1_dyadic::<DERIVATIVE>(p.phi(), p.sigma2(), levels, f),
        Process::GaussMarkov(p) => {
            closed::gm_dyadic::<DERIVATIVE>(p.beta(), p.sigma2(), dt, levels, f);
        }
        _ => return false,
    }
    true
}

/// [`model_wv`] and [`model_wv_jacobian`] together: each closed form is evaluated once per
/// level for both (the GMWM fit needs both at every step).
///
/// # Errors
/// As [`model_wv_jacobian`].
pub fn model_wv_and_jacobian(
    model: &Model,
    levels: usize,
    dt: f64,
) -> Result<(Vec<f64>, Vec<Vec<f64>>), WaveletError> {
    check_levels(levels)?;
    let mut nu = vec![0.0; levels];
    let mut jacobian = Vec::new();
    let mut part = vec![0.0; levels];
    for c in model.components() {
        c.check_sampling(dt)?;
        if has_closed_form(c) {
            let mut columns = vec![vec![0.0; levels]; c.params().len()];
            closed_wv_and_jacobian(c, dt, &mut part, &mut columns);
            jacobian.extend(columns);
        } else {
            part = wv_theoretical(c, levels, dt)?;
            jacobian.extend(wv_jacobian(c, levels, dt)?);
        }
        nu.iter_mut().zip(&part).for_each(|(o, v)| *o += v);
    }
    Ok((nu, jacobian))
}

/// $\nu_j^2$ of a composite model (sum over its components, §1.4), $j = 1, \dots,$ `levels`.
///
/// # Errors
/// As [`wv_theoretical`].
pub fn model_wv(model: &Model, levels: usize, dt: f64) -> Result<Vec<f64>, WaveletError> {
    check_levels(levels)?;
    let mut out = vec![0.0; levels];
    for c in model.components() {
        for (o, v) in out.iter_mut().zip(wv_theoretical(c, levels, dt)?) {
            *o += v;
        }
    }
    Ok(out)
}

/// $\mathrm{AV}(m)$ of a composite model (sum over its components).
///
/// # Errors
/// As [`av_theoretical`].
pub fn model_av(model: &Model, m: usize, dt: f64) -> Result<f64, WaveletError> {
    model
        .components()
        .iter()
        .map(|c| av_theoretical(c, m, dt))
        .sum()
}

/// Jacobian of [`model_wv`]: `out[p][j−1]`, $p$ running over the components' parameters in
/// model order (the order of `Model::params()`).
///
/// # Errors
/// As [`wv_jacobian`].
pub fn model_wv_jacobian(
    model: &Model,
    levels: usize,
    dt: f64,
) -> Result<Vec<Vec<f64>>, WaveletError> {
    let mut out = Vec::new();
    for c in model.components() {
        out.extend(wv_jacobian(c, levels, dt)?);
    }
    Ok(out)
}
