//! `so-core`: the stochastic processes of inertial-sensor errors (docs/theory.md §2), composite
//! models and their grammar (docs/cli.md), seeded streaming simulation, theoretical autocovariance
//! and PSD, and the state-space form of every process with Van Loan discretization (§6).
//!
//! Conventions (docs/theory.md §0): samples are rate-type at interval `dt` seconds; parameters are
//! in per-sample units except where a process is continuous (GM `beta` in 1/s, SIN in Hz);
//! PSDs are two-sided.
//!
//! ```
//! use so_core::{Model, simulate};
//! let model: Model = "WN(1)+RW(1e-4)+GM(0.01,2e-3)".parse()?;
//! let x = simulate(&model, 1000, 0.01, 7)?;
//! assert_eq!(x.len(), 1000);
//! assert_eq!(model.to_string(), "WN(1)+RW(1e-4)+GM(0.01,2e-3)");
//! # Ok::<(), so_core::CoreError>(())
//! ```

pub mod arma;
pub mod contaminate;
pub mod error;
pub mod process;
pub mod simulate;
pub mod spec;
pub mod state_space;
mod theory;
pub use theory::GeometricAutocovariance;

pub use contaminate::{Contaminant, Contamination, Contaminator, Event};
pub use error::{CoreError, Result};
pub use process::{
    Ar, Ar1, Arma, Arma11, BiasInstability, Drift, GaussMarkov, Ma1, Process, ProcessKind,
    QuantizationNoise, RandomConstant, RandomRamp, RandomWalk, Sinusoid, WhiteNoise,
};
pub use simulate::{Simulator, simulate};
pub use spec::{MAX_MAGNITUDE, Model, ModelSpec, TermSpec};
pub use state_space::{AugmentedModel, NoiseBlock, StateBlock, van_loan};
