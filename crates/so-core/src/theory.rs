//! Theoretical autocovariance and power spectral density of each stationary process
//! (docs/theory.md §2, conventions §0.4).
//!
//! $\gamma(k)$ is the autocovariance of the sampled sequence at lag $k$ (u²). $S(f)$ is the
//! TWO-SIDED PSD of the sampled sequence (u²/Hz),
//!
//! $$S(f) = \Delta t \sum_{k=-\infty}^{\infty} \gamma(k)\\, e^{-i 2\pi f k \Delta t}, \qquad
//! |f| \le \frac{1}{2\Delta t},$$
//!
//! so that $\int S(f)\\, df = \gamma(0)$; the one-sided PSD is $G = 2S$ for $f > 0$. For the
//! Gauss–Markov process this is the PSD of its exact sampling (an AR1, §2.7), not the continuous
//! Lorentzian.

use std::f64::consts::PI;

use crate::arma;
use crate::error::{CoreError, Result};
use crate::process::Process;

/// An AR part that [`crate::arma::arma_autocovariances`] found on the stationarity boundary.
fn on_the_boundary(process: &Process) -> CoreError {
    CoreError::NotStationary {
        process: process.name(),
        what: "autocovariance (its AR part is on the stationarity boundary)",
    }
}

impl Process {
    /// Autocovariance $\gamma$(`lag`) of the sampled process \[u²\].
    ///
    /// Errors: [`CoreError::NotStationary`] for RW, DR, RC and RR (and an AR part on the
    /// stationarity boundary to rounding); an invalid `dt`.
    pub fn autocovariance(&self, lag: usize, dt: f64) -> Result<f64> {
        Ok(self.autocovariances(lag, dt)?[lag])
    }

    /// The autocovariance of AR1, GM and ARMA11, geometric from lag 1 on:
    /// $\gamma(k) = \gamma(1)\, r^{k-1}$, $k \ge 1$ (docs/theory.md §2.5–§2.7); `None` for
    /// every other process. [`Process::autocovariances`] evaluates it by the recurrence of
    /// [`GeometricAutocovariance::iter`], so a caller that walks the lags itself (without an
    /// N-long vector) gets the same values to the last bit.
    ///
    /// Errors: an invalid `dt` (GM).
    pub fn geometric_autocovariance(&self, dt: f64) -> Result<Option<GeometricAutocovariance>> {
        self.check_sampling(dt)?;
        let form = |gamma0: f64, gamma1: f64, ratio: f64| GeometricAutocovariance {
            gamma0,
            gamma1,
            ratio,
        };
        Ok(match self {
            Process::Ar1(p) => {
                let g0 = p.stationary_variance();
                Some(form(g0, g0 * p.phi(), p.phi()))
            }
            Process::GaussMarkov(p) => {
                let ar = p.to_ar1(dt);
                Some(form(p.sigma2(), p.sigma2() * ar.phi(), ar.phi()))
            }
            Process::Arma11(p) => {
                let (phi, theta, s2) = (p.phi(), p.theta(), p.sigma2());
                let g0 = s2 * (1.0 + 2.0 * phi * theta + theta * theta) / (1.0 - phi * phi);
                let g1 = s2 * (1.0 + phi * theta) * (phi + theta) / (1.0 - phi * phi);
                Some(form(g0, g1, phi))
            }
            _ => None,
        })
    }

    /// Autocovariances $\gamma(k)$, $k = 0, \dots,$ `max_lag` \[u²\].
    pub fn autocovariances(&self, max_lag: usize, dt: f64) -> Result<Vec<f64>> {
        self.check_sampling(dt)?;
        let n = max_lag + 1;
        if let Some(geometric) = self.geometric_autocovariance(dt)? {
            return Ok(geometric.iter().take(n).collect());
        }
        let mut out = vec![0.0; n];
        match self {
            Process::WhiteNoise(p) => out[0] = p.sigma2(),
            Process::QuantizationNoise(p) => {
                out[0] = 2.0 * p.q2();
                if n > 1 {
                    out[1] = -p.q2();
                }
            }
            Process::Ma1(p) => {
                out[0] = p.sigma2() * (1.0 + p.theta() * p.theta());
                if n > 1 {
                    out[1] = p.sigma2() * p.theta();
                }
            }
            Process::Ar(p) => {
                out = arma::arma_autocovariances(p.phi(), &[], p.sigma2(), max_lag)
                    .ok_or_else(|| on_the_boundary(self))?
            }
            Process::Arma(p) => {
                out = arma::arma_autocovariances(p.phi(), p.theta(), p.sigma2(), max_lag)
                    .ok_or_else(|| on_the_boundary(self))?
            }
            Process::Sinusoid(p) => {
                let omega = p.omega_per_sample(dt)?;
                let half_power = 0.5 * p.amplitude() * p.amplitude();
                for (k, slot) in out.iter_mut().enumerate() {
                    *slot = half_power * (omega * k as f64).cos();
                }
            }
            Process::BiasInstability(p) => {
                for gm in p.gauss_markovs() {
                    let part = Process::GaussMarkov(gm.clone()).autocovariances(max_lag, dt)?;
                    out.iter_mut().zip(part).for_each(|(o, v)| *o += v);
                }
            }
            Process::Ar1(_) | Process::GaussMarkov(_) | Process::Arma11(_) => {
                unreachable!("geometric autocovariances are returned above")
            }
            Process::RandomWalk(_)
            | Process::Drift(_)
            | Process::RandomConstant(_)
            | Process::RandomRamp(_) => {
                return Err(CoreError::NotStationary {
                    process: self.name(),
                    what: "autocovariance",
                });
            }
        }
        Ok(out)
    }

    /// Two-sided PSD $S(f)$ of the sampled process at $f =$ `f_hz` \[u²/Hz\] (docs/theory.md §0.4),
    /// periodic in $f$ with period $1/\Delta t$.
    ///
    /// Errors: [`CoreError::NotStationary`] for RW, DR, RC, RR; [`CoreError::SpectralLine`] for the
    /// sinusoid, whose spectrum is a pair of Dirac lines.
    pub fn psd(&self, f_hz: f64, dt: f64) -> Result<f64> {
        self.check_sampling(dt)?;
        if !f_hz.is_finite() {
            return Err(CoreError::InvalidParameter {
                process: self.name(),
                name: "f_hz".into(),
                value: f_hz,
                reason: "frequency must be finite",
            });
        }
        let omega = 2.0 * PI * f_hz * dt;
        let c1 = omega.cos();
        let ar1_shape = |phi: f64| 1.0 - 2.0 * phi * c1 + phi * phi;
        let value = match self {
            Process::WhiteNoise(p) => p.sigma2() * dt,
            Process::QuantizationNoise(p) => {
                let s = (0.5 * omega).sin();
                4.0 * p.q2() * dt * s * s
            }
            Process::Ar1(p) => p.sigma2() * dt / ar1_shape(p.phi()),
            Process::GaussMarkov(p) => {
                let ar = p.to_ar1(dt);
                ar.sigma2() * dt / ar1_shape(ar.phi())
            }
            Process::Ma1(p) => p.sigma2() * dt * (1.0 + 2.0 * p.theta() * c1 + p.theta().powi(2)),
            Process::Arma11(p) => {
                let t = p.theta();
                p.sigma2() * dt * (1.0 + 2.0 * t * c1 + t * t) / ar1_shape(p.phi())
            }
            Process::Ar(p) => p.sigma2() * dt / polynomial_gain(p.phi(), -1.0, omega),
            Process::Arma(p) => {
                p.sigma2() * dt * polynomial_gain(p.theta(), 1.0, omega)
                    / polynomial_gain(p.phi(), -1.0, omega)
            }
            Process::BiasInstability(p) => p
                .gauss_markovs()
                .iter()
                .map(|gm| {
                    let ar = gm.to_ar1(dt);
                    ar.sigma2() * dt / ar1_shape(ar.phi())
                })
                .sum(),
            Process::Sinusoid(p) => {
                return Err(CoreError::SpectralLine {
                    process: "SIN",
                    freq_hz: p.freq_hz(),
                });
            }
            Process::RandomWalk(_)
            | Process::Drift(_)
            | Process::RandomConstant(_)
            | Process::RandomRamp(_) => {
                return Err(CoreError::NotStationary {
                    process: self.name(),
                    what: "power spectral density",
                });
            }
        };
        Ok(value)
    }
}

/// `|1 + sign·Σ c_i e^(−iωi)|²`: the squared gain of an MA (`sign = +1`) or AR (`sign = −1`)
/// polynomial on the unit circle.
fn polynomial_gain(coefficients: &[f64], sign: f64, omega: f64) -> f64 {
    let (mut re, mut im) = (1.0, 0.0);
    for (i, c) in coefficients.iter().enumerate() {
        let angle = omega * (i + 1) as f64;
        re += sign * c * angle.cos();
        im -= sign * c * angle.sin();
    }
    re * re + im * im
}

/// γ(0), γ(1) and the ratio r of a geometric autocovariance, γ(k) = γ(1)·r^(k−1) for k ≥ 1
/// (see [`Process::geometric_autocovariance`]) \[u², u², 1\].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GeometricAutocovariance {
    /// γ(0) \[u²\].
    pub gamma0: f64,
    /// γ(1) \[u²\].
    pub gamma1: f64,
    /// r = γ(k + 1)/γ(k) for k ≥ 1.
    pub ratio: f64,
}

impl GeometricAutocovariance {
    /// γ(0), γ(1), γ(2), … by γ(k + 1) = r·γ(k) (an endless iterator).
    pub fn iter(&self) -> impl Iterator<Item = f64> + use<> {
        let ratio = self.ratio;
        std::iter::once(self.gamma0).chain(std::iter::successors(Some(self.gamma1), move |v| {
            Some(v * ratio)
        }))
    }
}
