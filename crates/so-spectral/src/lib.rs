//! Spectral estimators of `sensor-orientation`: sample auto/cross-correlation (MATLAB `xcorr`
//! scalings), data windows, periodogram and Welch PSD (equal to scipy.signal), theoretical PSD
//! overlays and chi-square confidence bands (docs/theory.md §4.2, §4.3, §0.4).
//!
//! Conventions (docs/theory.md §0.4): S(f) is the two-sided PSD in u²/Hz with ∫S df = variance;
//! one-sided estimates double every bin but DC and Nyquist, as scipy does. Frequencies are in
//! Hz (`fs` in Hz), lags in samples (τ = lag/fs).
//!
//! Modules, each with an allocating convenience function over an `_into` core and a reusable
//! plan:
//! * [`correlation`]: [`autocorrelation`], [`cross_correlation`], [`AcfPlan`], [`XcorrPlan`],
//!   direct oracles.
//! * [`window`]: [`window::window`], [`window::enbw`], [`WindowKind`] parsing (`kaiser:8.6`).
//! * [`mod@welch`]: [`welch()`], [`periodogram`], [`WelchPlan`].
//! * [`theory`]: [`theoretical_psd`] — a model S(f) on an estimate's grid, one- or two-sided.
//! * [`confidence`]: equivalent degrees of freedom and chi-square intervals.
//!
//! For the `so` CLI (docs/cli.md): `so ac` maps `--max-lag`, `--scale`, `--no-demean` onto
//! [`CorrelationParams`] and prints [`Correlogram::lags`], [`Correlogram::tau`]`(fs)` and
//! [`Correlogram::values`]; `so psd` maps its flags onto [`WelchParams`] or
//! [`PeriodogramParams`] (window strings parse into [`WindowKind`], option strings into
//! [`Detrend`], [`Scaling`], [`XcorrScale`]) and prints [`Spectrum::freq`], [`Spectrum::psd`]
//! and [`Spectrum::window`]. Errors are [`SpectralError`] values whose messages can be shown
//! as they are.
//!
//! Parameters are plain structs whose `Default` is scipy's (MATLAB's for scalings, except
//! the mean removal, see [`correlation`]); [`WelchParams::check`] and
//! [`CorrelationParams::check`] validate them into typed [`SpectralError`]s.
//!
//! ```
//! use so_spectral::{welch, WelchParams, WindowKind, WindowSpec};
//! let x: Vec<f64> = (0..2048).map(|i| (0.3 * i as f64).sin()).collect();
//! let params = WelchParams {
//!     window: WindowSpec::periodic("kaiser:8.6".parse::<WindowKind>().unwrap()),
//!     nperseg: Some(512),
//!     fs: 100.0,
//!     ..WelchParams::default()
//! };
//! let s = welch(&x, &params).unwrap();
//! let (lo, hi) = s.confidence_interval(0.95).unwrap();
//! assert!(lo[10] < s.psd[10] && s.psd[10] < hi[10]);
//! // Model overlay on the same grid: white noise of variance 1 at fs = 100 Hz, S = 0.01 u²/Hz.
//! let g = so_spectral::theoretical_psd(|_f| 0.01, 100.0, s.nfft, s.sides).unwrap();
//! assert_eq!(g[0], 0.01);
//! assert_eq!(g[1], 0.02);
//! ```

pub mod confidence;
pub mod correlation;
mod error;
pub mod lines;
pub mod theory;
pub mod welch;
pub mod window;

pub use correlation::{
    AcfPlan, CorrelationParams, Correlogram, XcorrPlan, XcorrScale, autocorrelation,
    cross_correlation,
};
pub use error::{Result, SpectralError};
pub use lines::{SIGNIFICANT_FRACTION, SpectralLine, significant_lines, spectral_lines};
pub use theory::theoretical_psd;
pub use welch::{
    Average, Detrend, PeriodogramParams, Scaling, Sides, Spectrum, WelchParams, WelchPlan,
    WindowSpec, periodogram, welch,
};
pub use window::{Symmetry, WindowKind};
