//! `so-gmwm`: the Generalized Method of Wavelet Moments (docs/theory.md §5) for composite
//! inertial-sensor error models.
//!
//! ```text
//! θ̂ = argmin_θ (ν̂ − ν(θ))'·Ω·(ν̂ − ν(θ)),   ν(θ) = Σ_c ν_c(θ_c)   (Haar WV, §1.4, §2)
//! ```
//!
//! * [`WvMoments`]: ν̂ with its covariance V̂ (from a series, a `WvEstimate`, a bootstrap, or
//!   several replicates combined); classical or robust.
//! * [`fit()`]: the estimate of a structure such as `QN+WN+RW+DR` or `3*GM+WN+RW`, with
//!   sandwich intervals, J-test, WIC and warnings ([`GmwmFit`]); [`GmwmFit::kalibr`].
//! * [`select()`]: WIC model selection over candidates or all sub-models ([`sub_models`]).
//! * [`bootstrap`]: parametric-bootstrap V̂ and J-test.
//! * [`trend`]: the record's least-squares slope, its exact variance under a noise model and
//!   the mean-slope test that alone gives a drift its sign.
//!
//! Conventions: levels j = 1..J with averaging length 2^(j−1) (the peer tools' "scale" is the
//! filter width 2^j); parameters per sample as in `so_core::Model::params()` (GM β in 1/s;
//! AR1 σ² is the innovation variance); V̂ is the covariance of ν̂ itself.
//!
//! ```
//! use so_core::{Model, ModelSpec, simulate};
//! use so_gmwm::{GmwmConfig, WvMoments, fit};
//!
//! // Fit the structure WN+RW to 2^15 samples simulated from WN(1)+RW(1e-4) at 1 Hz.
//! let truth: Model = "WN(1)+RW(1e-4)".parse()?;
//! let x = simulate(&truth, 1 << 15, 1.0, 11)?;
//! let moments = WvMoments::from_series(&x, 1.0, None, None)?;
//! let spec: ModelSpec = "WN+RW".parse()?;
//! let result = fit(&spec, &moments, &GmwmConfig::default())?;
//! assert!(result.converged);
//! // Each parameter comes with its sandwich interval (docs/theory.md §5.5).
//! let wn = result.param(0, "sigma2").expect("WN sigma2");
//! assert!(wn.ci_low < wn.value && wn.value < wn.ci_high);
//! assert!((wn.value - 1.0).abs() < 4.0 * wn.se);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod bootstrap;
pub mod equivalence;
pub mod error;
pub mod fit;
pub mod inference;
pub mod kalibr;
mod lm;
pub mod model_covariance;
pub mod moments;
mod node_rule;
pub mod objective;
pub mod param;
pub mod robust_covariance;
pub mod select;
mod start;
pub mod trend;

pub use error::{GmwmError, Result};
pub use fit::{
    ComponentEstimate, CovarianceSource, FitWarning, GmwmConfig, GmwmFit, JTest, KalibrNoise,
    ParamEstimate, RandomWalkBound, fit,
};
pub use kalibr::{KalibrFigures, kalibr_figures};
pub use model_covariance::{ModelCovariance, model_wv_covariance};
pub use moments::{WvMoments, gmwm_levels};
pub use objective::Weighting;
pub use robust_covariance::{robust_levels, robust_model_wv_covariance};
pub use select::{
    Candidate, Chosen, MAX_SUB_MODEL_COMPONENTS, Reduction, ReferenceCovariance, Selection, select,
    select_with, sub_models, with_resonator,
};
pub use trend::{SlopeTest, Trend};
