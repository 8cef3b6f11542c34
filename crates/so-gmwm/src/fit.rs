//! The GMWM fit of a model structure to an empirical WV (docs/theory.md §5.1–5.5, §5.7).
//!
//! ```text
//! θ̂ = argmin_θ (ν̂ − ν(θ))'·Ω·(ν̂ − ν(θ))
//! ```
//!
//! Steps: grid starting values with exact non-negative amplitudes (module `start`: NNLS of the
//! amplitudes on a grid of shapes, §5.4), a multi-start of Levenberg–Marquardt (module `lm`) in
//! the unconstrained coordinates of [`crate::param`] under the diagonal Ω of the moments' V̂
//! (θ̂₀), after each multi-start the amplitudes replaced by their exact non-negative weighted
//! least-squares values at the solver's shapes and LM run again from there (`polish`: ν is
//! linear in the amplitudes, and LM in ln(amplitude) stalls on the flat slope of a weakly
//! identified term such as a drift). Then, for the default [`CovarianceSource::Model`]: V(θ̂₀), the exact model-implied
//! covariance of ν̂ ([`crate::model_covariance`]), a second step under Ω = diag(V(θ̂₀))⁻¹ or,
//! for [`Weighting::Efficient`], V(θ̂₀)⁻¹ (θ̂₁, the estimate), and the sandwich and J-test with
//! V(θ̂₁). For [`CovarianceSource::Data`]: the moments' V̂ re-levelled at θ̂₀ (see `relevel`)
//! for the second step and the inference. Then the sandwich covariance, intervals (log scale
//! for positive parameters, delta method for derived quantities), the J-test on Wilson–Hilferty
//! moments and the WIC ([`crate::inference`]), and the identifiability warnings of §5.7.
//!
//! Why the model-implied V is the default (docs/gmwm_monte_carlo.md, 200 replicates per
//! model): with it the J-test size is 2.5–8.0 % at 5 % on the four test models and every
//! coverage is in 92–98 %. With the data-based V̂ the 2·GM+WN J-test never rejects (0 %) and
//! the slow GM's β covers 99.5 %: at the coarse levels, with 1–4 equivalent degrees of freedom,
//! no data-based V̂ is accurate. V(θ) costs no pass over the data (6 ms on N = 10⁶ for
//! QN+WN+RW+DR), so a series needs only [`WvMoments::from_series_eta3`].
//!
//! Units: parameters in the per-sample units of `Model::params()` (GM β in 1/s); derived
//! quantities in SI: `correlation_time` (s), `N` = sqrt(σ²Δt), `K` = sqrt(γ²/Δt),
//! `Q` = sqrt(q2)·Δt, `R` = ω/Δt (docs/theory.md §6.5). A DR slope is |ω| ≥ 0 (the WV sees only ω²);
//! its sign is given, as a derived `slope`, only when the record's mean-slope test supports it
//! ([`crate::trend`]).
//!
//! ```
//! use so_core::{simulate, Model, ModelSpec};
//! use so_gmwm::{fit, GmwmConfig, WvMoments};
//! let truth: Model = "WN(1)+RW(1e-4)".parse()?;
//! let x = simulate(&truth, 20_000, 1.0, 7)?;
//! let moments = WvMoments::from_series(&x, 1.0, None, None)?;
//! let spec: ModelSpec = "WN+RW".parse()?;
//! let result = fit(&spec, &moments, &GmwmConfig::default())?;
//! assert!(result.converged);
//! let wn = &result.components[0].params[0];
//! assert!(wn.ci_low < 1.0 && 1.0 < wn.ci_high);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::fmt;

use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use so_core::{Model, ModelSpec, Process, ProcessKind};
use so_wavelet::wv::eta3;
use statrs::distribution::{ChiSquared, ContinuousCDF};

use crate::equivalence::{Equivalence, equivalences, walk_equivalent, white_equivalent};
use crate::error::{GmwmError, Result};
use crate::inference::{
    chi_square_sf, cube_root_j_statistic, delta_se, normal_quantile, sandwich, standard_errors,
};
use crate::lm::{LmOutcome, LmSettings, minimize};
use crate::model_covariance::model_wv_covariance;
use crate::moments::WvMoments;
use crate::objective::{Problem, Weight, Weighting, wv_and_jacobian};
use crate::param::Parametrization;
use crate::start::{exact_amplitudes, grid_starts};
use crate::trend::sign_drift;

/// Source of V̂ = Var(ν̂) after the first (diagonal, data-weighted) step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum CovarianceSource {
    /// V(θ̂₀), the exact Gaussian covariance of ν̂ implied by the first-step fit
    /// ([`crate::model_covariance`]; default). It is consistent under the fitted model, costs no
    /// pass over the data and is not correlated with ν̂ beyond θ̂₀. For robust moments it is
    /// the robust estimator's V_rob(θ̂₀) ([`crate::robust_covariance`]); robust moments without
    /// their estimator's settings, or fitted with a DR, fall back to [`CovarianceSource::Data`].
    #[default]
    Model,
    /// The moments' own V̂ (so-wavelet's spectral estimate for a series) re-levelled at the
    /// first-step fit.
    Data,
    /// The moments' V̂ exactly as given, for Ω, the sandwich and the J-test: one estimation
    /// step (two for the efficient Ω, both under that V̂). Model selection fits every
    /// candidate this way with one common V̂ ([`crate::select()`]), so that their objectives
    /// and WICs are comparable.
    Given,
}

/// Settings of [`fit`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GmwmConfig {
    /// Ω: diagonal (default) or two-step efficient.
    pub weighting: Weighting,
    /// Where the V̂ behind the second-step Ω, the sandwich and the J-test comes from.
    pub covariance: CovarianceSource,
    /// Interval significance level α (0.05 gives 95 % intervals).
    pub alpha: f64,
    /// Grid starting points refined by the local solver.
    pub starts: usize,
    /// Extra random perturbations of the best point (seeded multi-start).
    pub random_starts: usize,
    /// Seed of the multi-start perturbations.
    pub seed: u64,
    /// Iteration cap of each local solve.
    pub max_iterations: usize,
    /// Relative gradient tolerance of the local solver.
    pub gradient_tolerance: f64,
}

impl Default for GmwmConfig {
    fn default() -> Self {
        GmwmConfig {
            weighting: Weighting::Diagonal,
            covariance: CovarianceSource::Model,
            alpha: 0.05,
            starts: 6,
            random_starts: 4,
            seed: 0x5eed,
            max_iterations: 400,
            gradient_tolerance: 1e-7,
        }
    }
}

impl GmwmConfig {
    /// Validates the settings.
    ///
    /// # Errors
    /// [`GmwmError::InvalidSetting`] for α outside (0, 1), no start, no iteration or a
    /// non-positive tolerance.
    pub fn check(&self) -> Result<()> {
        let bad = |name, value: f64, reason| {
            Err(GmwmError::InvalidSetting {
                name,
                value,
                reason,
            })
        };
        if !(self.alpha > 0.0 && self.alpha < 1.0) {
            return bad(
                "alpha",
                self.alpha,
                "the significance level must be in (0, 1), e.g. 0.05",
            );
        }
        if self.starts == 0 {
            return bad("starts", 0.0, "at least one starting point is needed");
        }
        if self.max_iterations == 0 {
            return bad("max_iterations", 0.0, "at least one iteration is needed");
        }
        if !(self.gradient_tolerance > 0.0 && self.gradient_tolerance.is_finite()) {
            return bad(
                "gradient_tolerance",
                self.gradient_tolerance,
                "the tolerance must be a positive number, e.g. 1e-7",
            );
        }
        Ok(())
    }
}

/// One estimated quantity with its standard error and interval at the configured level.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamEstimate {
    /// Name (`sigma2`, `phi`, `correlation_time`, `N`, …).
    pub name: String,
    /// Estimate.
    pub value: f64,
    /// Standard error (sandwich / delta method).
    pub se: f64,
    /// Lower interval bound.
    pub ci_low: f64,
    /// Upper interval bound.
    pub ci_high: f64,
}

/// The estimates of one component.
#[derive(Debug, Clone, PartialEq)]
pub struct ComponentEstimate {
    /// Component name (`WN`, `GM`, …).
    pub name: &'static str,
    /// Kind.
    pub kind: ProcessKind,
    /// Its parameters in the order of `ProcessKind::param_names`.
    pub params: Vec<ParamEstimate>,
    /// Derived natural quantities (correlation time, stationary variance, IEEE coefficients).
    pub derived: Vec<ParamEstimate>,
}

/// Hansen's J-test of the over-identifying restrictions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JTest {
    /// T = min_θ (ν̂ − ν(θ))'V̂⁻¹(ν̂ − ν(θ)).
    pub stat: f64,
    /// Degrees of freedom J − p.
    pub df: usize,
    /// 1 − F_{χ²_df}(T).
    pub p_value: f64,
}

/// What a caller should know about a fit (§5.7).
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum FitWarning {
    /// The local solver stopped without meeting its convergence criterion (best point given).
    NotConverged {
        /// Iterations of the best run.
        iterations: usize,
        /// ‖∇Q‖_∞ in the unconstrained coordinates.
        gradient_norm: f64,
    },
    /// D⁻¹A'ΩAD⁻¹ is ill-conditioned: some parameters are not identifiable from these scales.
    IllConditioned {
        /// Its condition number.
        condition_number: f64,
    },
    /// Two AR1/GM components have correlation times within a factor 2.
    CloseCorrelationTimes {
        /// Component indices.
        components: (usize, usize),
        /// Ratio of the larger to the smaller correlation time.
        ratio: f64,
    },
    /// A component's amplitude went to its lower bound: it is not supported by the data.
    Negligible {
        /// Component index.
        component: usize,
        /// Its name.
        name: &'static str,
    },
    /// p = J: no degrees of freedom for the J-test.
    NoDegreesOfFreedom {
        /// Parameters.
        params: usize,
        /// Scales.
        levels: usize,
    },
    /// Only a diagonal V̂ is known: no J-test, and the sandwich ignores the correlation of ν̂.
    DiagonalCovarianceOnly,
    /// A component the record cannot tell from one of its limits ([`crate::equivalence`]):
    /// the model is equivalent to a smaller one.
    NotIdentified(Equivalence),
    /// The mean-slope test ([`crate::trend`]) does not reject ω = 0: the record does not
    /// determine the sign of this DR (ω is |ω|).
    DriftSignUndetermined {
        /// Component index.
        component: usize,
        /// z = b̂/se(b̂).
        z: f64,
        /// z_{1−α/2}.
        critical: f64,
    },
    /// No mean-slope test could be made, so the sign of this DR is unknown (ω is |ω|).
    NoSlopeTest {
        /// Component index.
        component: usize,
        /// Why.
        reason: &'static str,
    },
}

impl fmt::Display for FitWarning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FitWarning::NotConverged {
                iterations,
                gradient_norm,
            } => write!(
                f,
                "not converged after {iterations} iterations (gradient norm {gradient_norm:.3e}); the best point found is reported"
            ),
            FitWarning::IllConditioned { condition_number } => write!(
                f,
                "ill-conditioned information matrix (condition number {condition_number:.3e}): some parameters are not identifiable from these scales"
            ),
            FitWarning::CloseCorrelationTimes { components, ratio } => write!(
                f,
                "components {} and {} have correlation times within a factor {ratio:.2}: they are nearly collinear",
                components.0, components.1
            ),
            FitWarning::Negligible { component, name } => write!(
                f,
                "component {component} ({name}) has a negligible amplitude: the data do not support it; consider removing it"
            ),
            FitWarning::NoDegreesOfFreedom { params, levels } => write!(
                f,
                "{params} parameters for {levels} scales: no degrees of freedom left for the J-test"
            ),
            FitWarning::DiagonalCovarianceOnly => write!(
                f,
                "only a diagonal covariance of the WV is known: no J-test; give the series or a full covariance"
            ),
            FitWarning::NotIdentified(e) => write!(f, "{e}"),
            FitWarning::DriftSignUndetermined {
                component,
                z,
                critical,
            } => write!(
                f,
                "component {component} (DR): the record does not determine the drift's sign (mean-slope test z = {z:.2}, |z| <= {critical:.2}); omega is |omega|"
            ),
            FitWarning::NoSlopeTest { component, reason } => write!(
                f,
                "component {component} (DR): the drift's sign is unknown, no mean-slope test ({reason}); omega is |omega|"
            ),
        }
    }
}

/// Kalibr's IMU noise parameters (docs/theory.md §6.5), from the white and random-walk parts of a
/// fitted model ([`GmwmFit::kalibr`]).
#[derive(Debug, Clone, PartialEq)]
pub struct KalibrNoise {
    /// `*_noise_density` = N = sqrt(σ²·Δt) (u/√Hz), σ² the white part: WN plus the
    /// low-frequency equivalent of every correlated term with correlation time at most Δt (or
    /// the bound of [`GmwmFit::kalibr_white_within`]; an AR(p)'s is its envelope's e-folding
    /// time) ([`crate::equivalence::white_equivalent`]); `None` without such a part.
    pub noise_density: Option<f64>,
    /// `*_random_walk` = K = sqrt(γ²/Δt) (u·√Hz/s), γ² the random-walk part: RW plus every AR1
    /// or GM whose correlation time is at least the record length
    /// ([`crate::equivalence::walk_equivalent`]); `None` without one.
    pub random_walk: Option<f64>,
    /// Components (0-based) counted in `noise_density` by their white equivalent.
    pub white_equivalents: Vec<usize>,
    /// Components (0-based) counted in `random_walk` by their random-walk equivalent.
    pub walk_equivalents: Vec<usize>,
}

/// The largest random walk the record allows when the model has none.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RandomWalkBound {
    /// Upper bound on K = sqrt(γ²/Δt) (u·√Hz/s).
    pub random_walk: f64,
    /// τ = 2^(j−1)·Δt (s) of the level that sets it.
    pub tau: f64,
}

/// A GMWM fit.
#[derive(Debug, Clone)]
pub struct GmwmFit {
    /// The valued model at θ̂.
    pub model: Model,
    /// Estimates per component.
    pub components: Vec<ComponentEstimate>,
    /// Q(θ̂) under the fit's Ω.
    pub objective: f64,
    /// J-test (needs a full V̂ and J > p).
    pub j_test: Option<JTest>,
    /// Wavelet information criterion Q(θ̂) + 2·tr(ΩAH⁻¹A'ΩV̂).
    pub wic: f64,
    /// True when the best local solve met its convergence criterion.
    pub converged: bool,
    /// Levenberg–Marquardt iterations (Jacobian evaluations) of all the local solves of both
    /// estimation steps: every start, the seeded perturbations and the polishing solves. The
    /// best point usually comes from a polishing solve that starts at a converged point and
    /// takes no step, so that solve's own count (0 or a few) says nothing of the work done;
    /// [`FitWarning::NotConverged`] gives the best solve's own count.
    pub iterations: usize,
    /// ‖∇_u Q‖_∞ at θ̂.
    pub gradient_norm: f64,
    /// Warnings (§5.7; non-convergence).
    pub warnings: Vec<FitWarning>,
    /// Var(θ̂), p × p, in the order of `Model::params()`.
    pub covariance: DMatrix<f64>,
    /// Condition number of D⁻¹A'ΩAD⁻¹.
    pub condition_number: f64,
    /// The Ω used.
    pub weighting: Weighting,
    /// The V̂ behind the sandwich and the J-test: V(θ̂) at the estimate for
    /// [`CovarianceSource::Model`], the moments' V̂ re-levelled at the first-step fit for
    /// [`CovarianceSource::Data`].
    pub wv_covariance: DMatrix<f64>,
    /// The V̂ behind Ω (V(θ̂₀) for the model source, else `wv_covariance`):
    /// `Weight::new(&fit.weight_covariance, fit.weighting)` rebuilds Ω.
    pub weight_covariance: DMatrix<f64>,
    /// ν̂.
    pub empirical_wv: Vec<f64>,
    /// ν(θ̂).
    pub fitted_wv: Vec<f64>,
    /// Δt (s).
    pub dt: f64,
    /// Samples N of the record (per replicate).
    pub n: usize,
    /// Interval level α.
    pub alpha: f64,
    /// Where `wv_covariance` came from (see [`CovarianceSource::Model`] for robust moments).
    pub covariance_source: CovarianceSource,
}

impl GmwmFit {
    /// The estimate of parameter (or derived quantity) `name` of component `component`.
    pub fn param(&self, component: usize, name: &str) -> Option<&ParamEstimate> {
        let c = self.components.get(component)?;
        c.params.iter().chain(&c.derived).find(|p| p.name == name)
    }

    /// Kalibr's noise density and random walk ([`KalibrNoise`]), folding into the white part
    /// the correlated terms of correlation time at most one sample.
    pub fn kalibr(&self) -> KalibrNoise {
        self.kalibr_white_within(self.dt)
    }

    /// [`GmwmFit::kalibr`] with the correlated terms of correlation time at most
    /// max(`shortest`, Δt) (s) folded into the white part: given the shortest τ at which an
    /// Allan read-out measured N, those terms are white at every τ where N was measured (the
    /// front end's low-pass shape on the white noise), and the model's density then describes
    /// what the read-out's N does.
    pub fn kalibr_white_within(&self, shortest: f64) -> KalibrNoise {
        let white_below = shortest.max(self.dt);
        let record = self.n as f64 * self.dt;
        let (mut white, mut walk) = (None::<f64>, None::<f64>);
        let (mut white_equivalents, mut walk_equivalents) = (Vec::new(), Vec::new());
        for (i, c) in self.model.components().iter().enumerate() {
            let time = correlation_time_of(c, self.dt);
            let add = |total: &mut Option<f64>, v: f64| *total = Some(total.unwrap_or(0.0) + v);
            match c.kind() {
                ProcessKind::Wn => add(&mut white, c.params()[0]),
                ProcessKind::Rw => add(&mut walk, c.params()[0]),
                _ => {
                    if let (Some(t), Some(v)) = (time, white_equivalent(c, self.dt))
                        && t <= white_below
                    {
                        add(&mut white, v);
                        white_equivalents.push(i);
                    } else if let (Some(t), Some(v)) = (time, walk_equivalent(c, self.dt))
                        && t >= record
                    {
                        add(&mut walk, v);
                        walk_equivalents.push(i);
                    }
                }
            }
        }
        KalibrNoise {
            noise_density: white.map(|s2| (s2 * self.dt).sqrt()),
            random_walk: walk.map(|g2| (g2 / self.dt).sqrt()),
            white_equivalents,
            walk_equivalents,
        }
    }

    /// The largest random walk consistent with the WV, for a model without one (so that an
    /// export states a bound instead of a value):
    ///
    /// ```text
    /// γ²_max = min_j ν̂_j·η_j / (χ²_{η_j}(α/(2J))·r_j),   r_j = (2m² + 1)/(12m),  m = 2^(j−1)
    /// ```
    ///
    /// r_j is the WV of a unit random walk (docs/theory.md §2.3) and η_j = max(M_j/2^j, 1) the
    /// η3 equivalent degrees of freedom of level j (docs/theory.md §4.7): a random walk of
    /// γ² > γ²_max alone would put ν_j where the observed ν̂_j has probability below α/(2J).
    /// One-sided (1 − α/2) over the J levels jointly (Bonferroni), and conservative: the model's
    /// other components, which also contribute to ν_j, are not subtracted, and η3 is at most
    /// the EDF of the coarse levels where a random walk dominates.
    pub fn random_walk_bound(&self) -> Option<RandomWalkBound> {
        let levels = self.empirical_wv.len();
        let tail = self.alpha / (2.0 * levels as f64);
        let (gamma2, j) = self
            .empirical_wv
            .iter()
            .enumerate()
            .filter_map(|(j, &nu)| {
                let m = (1u64 << j) as f64;
                let count = self.n.checked_sub((1usize << (j + 1)) - 1)?;
                let eta = eta3(count, j + 1);
                let low = ChiSquared::new(eta).ok()?.inverse_cdf(tail);
                let upper = nu * eta / low;
                Some((upper * 12.0 * m / (2.0 * m * m + 1.0), j))
            })
            .filter(|(g, _)| g.is_finite())
            .min_by(|a, b| a.0.total_cmp(&b.0))?;
        Some(RandomWalkBound {
            random_walk: (gamma2 / self.dt).sqrt(),
            tau: (1u64 << j) as f64 * self.dt,
        })
    }
}

/// Correlation time (s) of a stationary correlated component: −Δt/ln|φ| for AR1 and ARMA11
/// (φ ≠ 0), 1/β for GM, one sample for MA1, the envelope's e-folding time for AR(p).
fn correlation_time_of(process: &Process, dt: f64) -> Option<f64> {
    let from_phi = |phi: f64| {
        if phi == 0.0 {
            Some(0.0)
        } else {
            Some(-dt / phi.abs().ln())
        }
    };
    match process {
        Process::GaussMarkov(p) => Some(p.correlation_time()),
        Process::Ar1(p) => from_phi(p.phi()),
        Process::Arma11(p) => from_phi(p.phi()),
        Process::Ma1(_) => Some(dt),
        Process::Ar(p) => Some(so_core::arma::ring_down_samples(p.phi()) * dt),
        _ => None,
    }
}

struct Solved {
    u: Vec<f64>,
    outcome: LmOutcome,
}

fn settings(config: &GmwmConfig) -> LmSettings {
    LmSettings {
        max_iterations: config.max_iterations,
        gradient_tolerance: config.gradient_tolerance,
    }
}

/// One local solve from `u0`; its iterations are added to `spent`.
fn local(
    problem: &Problem<'_>,
    u0: &[f64],
    config: &GmwmConfig,
    spent: &mut usize,
) -> Option<LmOutcome> {
    let outcome = minimize(
        u0,
        settings(config),
        |u| problem.residual(u),
        |u| problem.residual_and_jacobian(u),
    );
    *spent += outcome.as_ref().map_or(0, |o| o.iterations);
    outcome
}

fn better(best: Option<Solved>, candidate: Option<LmOutcome>) -> Option<Solved> {
    match (best, candidate) {
        (None, Some(o)) => Some(Solved {
            u: o.u.clone(),
            outcome: o,
        }),
        (Some(b), Some(o)) if o.objective < b.outcome.objective => Some(Solved {
            u: o.u.clone(),
            outcome: o,
        }),
        (b, _) => b,
    }
}

/// Multi-start: LM from each start, then `random_starts` seeded perturbations of the best.
fn multistart(
    problem: &Problem<'_>,
    starts: &[Vec<f64>],
    config: &GmwmConfig,
    spent: &mut usize,
) -> Option<Solved> {
    let mut best = None;
    for u0 in starts {
        best = better(best, local(problem, u0, config, spent));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    for _ in 0..config.random_starts {
        let Some(b) = &best else { break };
        // ±1.5 in u is a factor e^1.5 ≈ 4.5 on a variance or a correlation time: a jump
        // between neighbouring basins without leaving the data's range.
        let u0: Vec<f64> =
            b.u.iter()
                .map(|v| v + rng.random_range(-1.5..1.5))
                .collect();
        best = better(best, local(problem, &u0, config, spent));
    }
    best
}

/// Polishes a solve: the exact amplitudes at its shapes ([`exact_amplitudes`]), then the local
/// solver from there (shapes and amplitudes jointly), repeated while Q decreases; the best
/// point is kept. Without it, 29 of 200 Monte Carlo fits of QN+WN+RW+DR stopped with ω on its
/// flat lower slope, Q up to 55 above the constrained minimum (docs/gmwm_monte_carlo.md).
fn polish(
    problem: &Problem<'_>,
    mut best: Solved,
    floor: &[f64],
    config: &GmwmConfig,
    spent: &mut usize,
) -> Solved {
    for _ in 0..3 {
        let theta = problem.natural(&best.u);
        let Ok(exact) = exact_amplitudes(
            problem.par,
            &theta,
            problem.nu_hat,
            problem.weight,
            problem.dt,
        ) else {
            break;
        };
        let u0 = problem.par.to_unconstrained(&exact, floor);
        let before = best.outcome.objective;
        let candidate = better(Some(best), local(problem, &u0, config, spent));
        best = candidate.expect("better keeps the incumbent");
        // Relative decrease below 1e−12: the amplitudes were already optimal.
        if best.outcome.objective >= before * (1.0 - 1e-12) {
            break;
        }
    }
    best
}

/// Fits the structure `spec` to `moments` (values in `spec` are ignored).
///
/// # Errors
/// [`GmwmError::UnsupportedComponent`] (RC, RR, SIN, BI, ARMA(p,q)),
/// [`GmwmError::TooManyParameters`] (p > J), [`GmwmError::InvalidWv`],
/// [`GmwmError::InvalidSetting`] (bad config, or efficient Ω without a full V̂),
/// [`GmwmError::SingularCovariance`], [`GmwmError::NoFiniteStart`].
pub fn fit(spec: &ModelSpec, moments: &WvMoments, config: &GmwmConfig) -> Result<GmwmFit> {
    config.check()?;
    moments.check()?;
    let par = Parametrization::new(spec)?;
    let (p, levels) = (par.len(), moments.levels());
    if p > levels {
        return Err(GmwmError::TooManyParameters { params: p, levels });
    }
    let source = effective_source(moments, &par, config);
    if config.weighting == Weighting::Efficient
        && source == CovarianceSource::Data
        && !moments.full_covariance
    {
        return Err(GmwmError::InvalidSetting {
            name: "weighting",
            value: f64::NAN,
            reason: "the efficient weighting needs the full covariance of the WV: build the moments from the series or a bootstrap, or use the model-implied covariance",
        });
    }
    let no_start = || GmwmError::NoFiniteStart {
        model: spec.structure().to_string(),
    };
    let diagonal = Weight::new(&moments.covariance, Weighting::Diagonal)?;
    let problem = Problem {
        par: &par,
        nu_hat: &moments.wv,
        weight: &diagonal,
        dt: moments.dt,
    };
    let (grid, floor) = grid_starts(&par, &moments.wv, &diagonal, moments.dt, config.starts)?;
    let starts: Vec<Vec<f64>> = grid
        .iter()
        .map(|t| par.to_unconstrained(t, &floor))
        .collect();
    let mut iterations = 0;
    let first = multistart(&problem, &starts, config, &mut iterations).ok_or_else(no_start)?;
    let first = polish(&problem, first, &floor, config, &mut iterations);
    let theta0 = problem.natural(&first.u);
    if source == CovarianceSource::Given && config.weighting == Weighting::Diagonal {
        // The first step was already weighted by diag(V̂): a second would repeat it.
        let mut result = finish(&par, moments, &diagonal, first, iterations, &floor, config)?;
        result.covariance_source = source;
        sign_drift(&mut result, moments.trend.as_ref())?;
        return Ok(result);
    }
    let second_moments = match source {
        CovarianceSource::Model => model_moments(moments, &par, &theta0)?,
        CovarianceSource::Given => moments.clone(),
        // Re-level V̂ at the first-step fit: Var(ν̂_j) scales with ν_j² (chi-square-like), so
        // a V̂ estimated from the same data is low exactly where ν̂_j is low; that correlation
        // between ν̂ and its weight biases the coarse-scale terms (RW, DR, slow GMs) downward
        // and inflates the J-test. Ṽ = D·V̂·D, D = diag(ν_j(θ̂₀)/ν̂_j), keeps V̂'s correlation
        // structure with the model's level.
        CovarianceSource::Data => relevel(moments, &par, &theta0),
    };
    let moments = &second_moments;
    let weight = Weight::new(&moments.covariance, config.weighting)?;
    let problem = Problem {
        weight: &weight,
        nu_hat: &moments.wv,
        ..problem
    };
    let mut seeds = vec![first.u.clone()];
    if config.weighting == Weighting::Efficient {
        seeds.extend(starts.iter().take(2).cloned());
    }
    let second = multistart(
        &problem,
        &seeds,
        &GmwmConfig {
            random_starts: 0,
            ..*config
        },
        &mut iterations,
    )
    .ok_or_else(no_start)?;
    let second = polish(&problem, second, &floor, config, &mut iterations);
    if source == CovarianceSource::Model {
        // Inference with V(θ̂₁): θ̂₀ is weighted by the data's V̂ (η3-floored at the coarse
        // levels), and V taken there can be far off where the slow terms live (Monte Carlo,
        // 2·GM+WN: J-test size 14 % with V(θ̂₀), 2.5 % with V(θ̂₁), 8 % with the true V). A
        // third estimation step under V(θ̂₁) was tried and dropped: it moved the slow GM's β
        // bias from +0.9 % to +5.7 % (the weight then follows ν̂ at the coarse levels).
        let inference_moments = model_moments(moments, &par, &problem.natural(&second.u))?;
        let mut result = finish(
            &par,
            &inference_moments,
            &weight,
            second,
            iterations,
            &floor,
            config,
        )?;
        result.weight_covariance = moments.covariance.clone();
        result.covariance_source = source;
        sign_drift(&mut result, moments.trend.as_ref())?;
        return Ok(result);
    }
    let mut result = finish(&par, moments, &weight, second, iterations, &floor, config)?;
    result.covariance_source = source;
    sign_drift(&mut result, moments.trend.as_ref())?;
    Ok(result)
}

/// The source actually used: robust moments whose estimator is unknown (built from an
/// estimate) or fitted with a drift take their own (data-based) V̂ instead of the model-implied
/// one ([`crate::robust_covariance`] models neither); a given V̂ stays given.
fn effective_source(
    moments: &WvMoments,
    par: &Parametrization,
    config: &GmwmConfig,
) -> CovarianceSource {
    let modelled = moments.robust_config.is_some() && !par.kinds().contains(&ProcessKind::Dr);
    if moments.robust && !modelled && config.covariance == CovarianceSource::Model {
        CovarianceSource::Data
    } else {
        config.covariance
    }
}

/// `moments` with V̂ = V(θ̂₀) (full), divided by the number of replicates (exact for replicates
/// of equal length, combined with equal weights; the largest length is used otherwise).
fn model_moments(moments: &WvMoments, par: &Parametrization, theta: &[f64]) -> Result<WvMoments> {
    let model = par.model(theta)?;
    let v = match &moments.robust_config {
        Some(rc) => crate::robust_covariance::robust_model_wv_covariance(
            &model,
            moments.n,
            moments.levels(),
            moments.dt,
            &so_wavelet::wv::ScaleInfluence::new(rc)?,
        )?,
        None => model_wv_covariance(&model, moments.n, moments.levels(), moments.dt)?,
    };
    let covariance = v / moments.replicates.max(1) as f64;
    let derived = WvMoments {
        covariance,
        full_covariance: true,
        ..moments.clone()
    };
    derived.check()?;
    Ok(derived)
}

/// `moments` with V̂ re-levelled to the fitted WV (ratios clamped to [0.5, 2]: a first step
/// far off at one level must not blow its weight up).
fn relevel(moments: &WvMoments, par: &Parametrization, theta: &[f64]) -> WvMoments {
    let fitted = wv_and_jacobian(par, theta, moments.levels(), moments.dt).map(|(nu, _)| nu);
    let Ok(fitted) = fitted else {
        return moments.clone();
    };
    let d: Vec<f64> = fitted
        .iter()
        .zip(&moments.wv)
        .map(|(f, v)| {
            let r = f / v;
            if r.is_finite() {
                r.clamp(0.1, 10.0)
            } else {
                1.0
            }
        })
        .collect();
    let j = moments.levels();
    let covariance = DMatrix::from_fn(j, j, |a, b| d[a] * moments.covariance[(a, b)] * d[b]);
    WvMoments {
        covariance,
        ..moments.clone()
    }
}

fn finish(
    par: &Parametrization,
    moments: &WvMoments,
    weight: &Weight,
    best: Solved,
    iterations: usize,
    floor: &[f64],
    config: &GmwmConfig,
) -> Result<GmwmFit> {
    let (p, levels, dt) = (par.len(), moments.levels(), moments.dt);
    let problem = Problem {
        par,
        nu_hat: &moments.wv,
        weight,
        dt,
    };
    let theta = problem.natural(&best.u);
    let model = par.model(&theta)?;
    let (fitted, a) = wv_and_jacobian(par, &theta, levels, dt)?;
    let omega = weight.omega();
    let sw = sandwich(&a, &omega, &moments.covariance);
    let mut warnings = Vec::new();
    if !best.outcome.converged {
        warnings.push(FitWarning::NotConverged {
            iterations: best.outcome.iterations,
            gradient_norm: best.outcome.gradient_norm,
        });
    }
    // Beyond 1e8 the unit-diagonal information matrix loses half the digits of its inverse.
    if sw.condition_number > 1e8 {
        warnings.push(FitWarning::IllConditioned {
            condition_number: sw.condition_number,
        });
    }
    let j_test = if !moments.full_covariance {
        warnings.push(FitWarning::DiagonalCovarianceOnly);
        None
    } else if levels == p {
        warnings.push(FitWarning::NoDegreesOfFreedom { params: p, levels });
        None
    } else {
        j_statistic(par, moments, weight, &best, config)?.map(|stat| JTest {
            stat,
            df: levels - p,
            p_value: chi_square_sf(stat, levels - p),
        })
    };
    let z = normal_quantile(1.0 - config.alpha / 2.0);
    let components = estimates(par, &theta, &sw.covariance, z, dt);
    correlation_warnings(par, &theta, dt, &mut warnings);
    warnings.extend(
        equivalences(&model, &a, &sw.covariance, z, dt, moments.n)
            .into_iter()
            .map(FitWarning::NotIdentified),
    );
    for (c, &i) in par.amplitudes().iter().enumerate() {
        // Within a factor 100 of the start floor (1e-8 of the largest admissible amplitude).
        if theta[i] <= 100.0 * floor[i] {
            warnings.push(FitWarning::Negligible {
                component: c,
                name: par.kinds()[c].name(),
            });
        }
    }
    Ok(GmwmFit {
        model,
        components,
        objective: best.outcome.objective,
        j_test,
        wic: best.outcome.objective + sw.optimism,
        converged: best.outcome.converged,
        iterations,
        gradient_norm: best.outcome.gradient_norm,
        warnings,
        covariance: sw.covariance,
        condition_number: sw.condition_number,
        weighting: weight.kind(),
        wv_covariance: moments.covariance.clone(),
        weight_covariance: moments.covariance.clone(),
        empirical_wv: moments.wv.clone(),
        fitted_wv: fitted,
        dt,
        n: moments.n,
        alpha: config.alpha,
        covariance_source: config.covariance,
    })
}

/// T of the J-test: the Wilson–Hilferty form at θ̂ ([`cube_root_j_statistic`]), whose χ²_{J−p}
/// law holds down to single-coefficient levels; the raw min_θ Q_{V̂⁻¹}(θ) by LM where it fails
/// (V̂ not positive definite on the transformed scale cannot happen when it is on the raw one,
/// but a zero fitted level can).
fn j_statistic(
    par: &Parametrization,
    moments: &WvMoments,
    weight: &Weight,
    best: &Solved,
    config: &GmwmConfig,
) -> Result<Option<f64>> {
    let theta = {
        let mut t = vec![0.0; best.u.len()];
        par.to_natural(&best.u, &mut t, None);
        t
    };
    let (nu, a) = wv_and_jacobian(par, &theta, moments.levels(), moments.dt)?;
    if let Some(t) = cube_root_j_statistic(&a, &nu, &moments.wv, &moments.covariance) {
        return Ok(Some(t));
    }
    if weight.kind() == Weighting::Efficient {
        return Ok(Some(best.outcome.objective));
    }
    let Ok(efficient) = Weight::new(&moments.covariance, Weighting::Efficient) else {
        return Ok(None);
    };
    let problem = Problem {
        par,
        nu_hat: &moments.wv,
        weight: &efficient,
        dt: moments.dt,
    };
    // The J-test's solve is not part of the estimate's work count.
    Ok(local(&problem, &best.u, config, &mut 0).map(|o| o.objective))
}

/// Parameters kept positive by their transform (variances, DR slope, GM β).
const POSITIVE: [&str; 5] = ["sigma2", "q2", "gamma2", "omega", "beta"];

/// Interval of a positive parameter on the log scale, θ̂·exp(±z·se/θ̂) (se by the delta
/// method is unchanged): amplitudes and rates of the coarse-scale terms are right-skewed
/// (chi-square-like ν̂ with few degrees of freedom), which a symmetric interval undercovers.
fn positive_estimate(name: &str, value: f64, se: f64, z: f64) -> ParamEstimate {
    if !(value > 0.0 && se.is_finite()) {
        return estimate(name, value, se, z);
    }
    let factor = (z * se / value).exp();
    ParamEstimate {
        name: name.to_string(),
        value,
        se,
        ci_low: value / factor,
        ci_high: value * factor,
    }
}

/// Parameters in (−1, 1) by their transform (AR1 φ, MA1 θ, ARMA11 φ and θ).
const UNIT: [&str; 2] = ["phi", "theta"];

/// Interval of a parameter in (−1, 1) on the Fisher scale, tanh(atanh θ̂ ± z·se/(1 − θ̂²)):
/// it stays inside the domain (a symmetric interval of a φ near 1 runs past it), and the
/// delta-method se is unchanged.
fn unit_estimate(name: &str, value: f64, se: f64, z: f64) -> ParamEstimate {
    if !(value.abs() < 1.0 && se.is_finite()) {
        return estimate(name, value, se, z);
    }
    let (centre, half) = (value.atanh(), z * se / (1.0 - value * value));
    ParamEstimate {
        name: name.to_string(),
        value,
        se,
        ci_low: (centre - half).tanh(),
        ci_high: (centre + half).tanh(),
    }
}

fn estimate(name: &str, value: f64, se: f64, z: f64) -> ParamEstimate {
    ParamEstimate {
        name: name.to_string(),
        value,
        se,
        ci_low: value - z * se,
        ci_high: value + z * se,
    }
}

/// A monotone increasing g of one parameter: interval = g(endpoints), se by the delta method.
fn monotone(name: &str, base: &ParamEstimate, g: impl Fn(f64) -> f64, dg: f64) -> ParamEstimate {
    let se = (dg * base.se).abs();
    ParamEstimate {
        name: name.to_string(),
        value: g(base.value),
        se: if se.is_finite() { se } else { f64::INFINITY },
        ci_low: g(base.ci_low.max(0.0)),
        ci_high: g(base.ci_high.max(0.0)),
    }
}

fn estimates(
    par: &Parametrization,
    theta: &[f64],
    cov: &DMatrix<f64>,
    z: f64,
    dt: f64,
) -> Vec<ComponentEstimate> {
    let se = standard_errors(cov);
    par.kinds()
        .iter()
        .zip(par.offsets())
        .map(|(&kind, &start)| {
            let names = kind.param_names();
            let params: Vec<ParamEstimate> = names
                .iter()
                .enumerate()
                .map(|(k, name)| {
                    let (value, s) = (theta[start + k], se[start + k]);
                    if POSITIVE.contains(&name.as_str()) {
                        positive_estimate(name, value, s, z)
                    } else if UNIT.contains(&name.as_str()) {
                        unit_estimate(name, value, s, z)
                    } else {
                        estimate(name, value, s, z)
                    }
                })
                .collect();
            let mut derived = Vec::new();
            match kind {
                ProcessKind::Wn => {
                    let v = params[0].value;
                    derived.push(monotone(
                        "N",
                        &params[0],
                        |s| (s * dt).sqrt(),
                        dt / (2.0 * (v * dt).sqrt()),
                    ));
                }
                ProcessKind::Qn => {
                    let v = params[0].value;
                    derived.push(monotone(
                        "Q",
                        &params[0],
                        |s| s.sqrt() * dt,
                        dt / (2.0 * v.sqrt()),
                    ));
                }
                ProcessKind::Rw => {
                    let v = params[0].value;
                    derived.push(monotone(
                        "K",
                        &params[0],
                        |s| (s / dt).sqrt(),
                        1.0 / (2.0 * (v * dt).sqrt()),
                    ));
                }
                ProcessKind::Dr => {
                    derived.push(monotone("R", &params[0], |w| w / dt, 1.0 / dt));
                }
                ProcessKind::Gm => {
                    let beta = params[0].value;
                    let g = -1.0 / (beta * beta);
                    let s = delta_se(cov, &[start], &[g]);
                    // On the log scale like β: the interval is exactly [1/β_high, 1/β_low].
                    derived.push(positive_estimate("correlation_time", 1.0 / beta, s, z));
                }
                ProcessKind::Ar1 => {
                    let (phi, s2) = (params[0].value, params[1].value);
                    let one = 1.0 - phi * phi;
                    let grad = [2.0 * phi * s2 / (one * one), 1.0 / one];
                    let s = delta_se(cov, &[start, start + 1], &grad);
                    derived.push(positive_estimate("stationary_sigma2", s2 / one, s, z));
                    if phi > 0.0 {
                        let ln = phi.ln();
                        let tc = -dt / ln;
                        let s = delta_se(cov, &[start], &[dt / (phi * ln * ln)]);
                        derived.push(positive_estimate("correlation_time", tc, s, z));
                    }
                }
                _ => {}
            }
            ComponentEstimate {
                name: kind.name(),
                kind,
                params,
                derived,
            }
        })
        .collect()
}

fn correlation_time(kind: ProcessKind, theta: &[f64], start: usize, dt: f64) -> Option<f64> {
    match kind {
        ProcessKind::Gm => Some(1.0 / theta[start]),
        ProcessKind::Ar1 if theta[start] > 0.0 => Some(-dt / theta[start].ln()),
        _ => None,
    }
}

fn correlation_warnings(
    par: &Parametrization,
    theta: &[f64],
    dt: f64,
    warnings: &mut Vec<FitWarning>,
) {
    let times: Vec<(usize, f64)> = par
        .kinds()
        .iter()
        .zip(par.offsets())
        .enumerate()
        .filter_map(|(c, (&k, &s))| correlation_time(k, theta, s, dt).map(|t| (c, t)))
        .collect();
    for (i, &(a, ta)) in times.iter().enumerate() {
        for &(b, tb) in &times[i + 1..] {
            let ratio = ta.max(tb) / ta.min(tb);
            if ratio < 2.0 {
                warnings.push(FitWarning::CloseCorrelationTimes {
                    components: (a, b),
                    ratio,
                });
            }
        }
    }
}
