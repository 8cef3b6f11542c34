//! Equivalent models: the limits in which a component imitates another (or nothing), decided
//! by the record's own precision (docs/theory.md §5.7).
//!
//! ```text
//! c is not identified  ⇔  max_j |ν_c,j(θ̂_c) − ν_L,j| / b_j < 1,   b_j = z_{1−α/2}·sqrt((A·Σ̂·A')_jj)
//! ```
//!
//! with ν_c the WV of component c at its estimate, ν_L that of its limit L (zero when the
//! limit is the component's removal), A = ∂ν/∂θ' at θ̂ and Σ̂ the sandwich Var(θ̂): b_j is the
//! half-width of the fit's own interval for its WV at level j. The record cannot tell the
//! fitted model from the one with c replaced by L when their WVs differ by less than that
//! half-width at every level used. Why this yardstick and not ν̂_j's own interval: the fit pools
//! the levels, so its band is far narrower at the coarse scales, where a single level has a
//! handful of coefficients; a component that dominates one level with amplitude a and
//! relative standard error s has ratio ≈ 1/(z·s) there, so it is kept exactly when its
//! amplitude is about z standard errors from its limit, whatever J (for a drift, seen through
//! ω², when 2·s(ω) < 1/z; docs/gmwm_monte_carlo.md's design rule s ≤ 0.25 is that bound).
//!
//! The limits (per-sample parameters; Δt the sampling interval):
//!
//! | component | limit | equivalent |
//! |---|---|---|
//! | any | amplitude → 0 | removed (also a random constant: a GM much longer than the record with a vanishing innovation) |
//! | AR1(φ, σ²_w) | φ → 0 (correlation time ≪ Δt) | WN(σ²_w/(1 − φ)²): the same low-frequency density |
//! | AR1(φ, σ²_w) | φ → 1 (correlation time ≫ record) | RW(σ²_w): the increments of x_k = φx_{k−1} + w_k |
//! | GM(β, σ²) | as AR1 with φ = e^(−βΔt), σ²_w = σ²(1 − φ²) | WN(σ²(1 + φ)/(1 − φ)), RW(σ²(1 − φ²)) |
//! | MA1(θ, σ²) | θ → 0 | WN(σ²(1 + θ)²) |
//! | ARMA11(φ, θ, σ²) | θ → 0 / φ → 0 | AR1(φ, σ²) / MA1(θ, σ²) |
//!
//! For the random-walk limit of an AR1/GM the test uses only the levels whose own interval
//! half-width z·sqrt(2/η_j) is below a half (`SHAPE_PRECISION`): what tells the two apart is
//! the correlated term's turnover, and where it falls within the coarsest levels (a handful
//! of equivalent degrees of freedom, one low-frequency realisation shared between them) the
//! fit's band only extrapolates the fitted shape. A GM with a correlation time near a tenth of
//! the record, which follows a dip of those levels, is then the random walk it imitates.
//!
//! A model in such a limit is refitted as its reduced equivalent ([`reduced_structure`]): the
//! limit replaces the component, and repeated WN, QN, RW or DR terms merge (their WVs add).

use std::fmt;

use nalgebra::{DMatrix, DVector};
use so_core::{Model, ModelSpec, Process, ProcessKind, TermSpec};
use so_wavelet::theory::{model_wv, wv_theoretical};
use so_wavelet::wv::{coefficient_count, eta3};

use crate::start::nnls;

/// What a component is indistinguishable from.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Limit {
    /// Nothing: its amplitude is not distinguishable from zero.
    Absent,
    /// A white noise of this per-sample variance.
    WhiteNoise {
        /// σ² of the equivalent WN.
        sigma2: f64,
    },
    /// A random walk of this innovation variance.
    RandomWalk {
        /// γ² of the equivalent RW.
        gamma2: f64,
    },
    /// An AR1 (an ARMA11 with θ → 0).
    Ar1 {
        /// φ.
        phi: f64,
        /// Innovation variance.
        sigma2: f64,
    },
    /// An MA1 (an ARMA11 with φ → 0).
    Ma1 {
        /// θ.
        theta: f64,
        /// Innovation variance.
        sigma2: f64,
    },
}

impl Limit {
    /// The equivalent process (`None` for [`Limit::Absent`]).
    fn process(&self) -> Option<Process> {
        let (kind, params) = match *self {
            Limit::Absent => return None,
            Limit::WhiteNoise { sigma2 } => (ProcessKind::Wn, vec![sigma2]),
            Limit::RandomWalk { gamma2 } => (ProcessKind::Rw, vec![gamma2]),
            Limit::Ar1 { phi, sigma2 } => (ProcessKind::Ar1, vec![phi, sigma2]),
            Limit::Ma1 { theta, sigma2 } => (ProcessKind::Ma1, vec![theta, sigma2]),
        };
        Process::from_params(kind, &params).ok()
    }

    /// The kind that replaces the component (`None`: removed).
    pub fn kind(&self) -> Option<ProcessKind> {
        match self {
            Limit::Absent => None,
            Limit::WhiteNoise { .. } => Some(ProcessKind::Wn),
            Limit::RandomWalk { .. } => Some(ProcessKind::Rw),
            Limit::Ar1 { .. } => Some(ProcessKind::Ar1),
            Limit::Ma1 { .. } => Some(ProcessKind::Ma1),
        }
    }
}

impl fmt::Display for Limit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.process() {
            None => write!(f, "its absence"),
            Some(p) => {
                let model = Model::new(vec![p]).map_err(|_| fmt::Error)?;
                write!(f, "{model}")
            }
        }
    }
}

/// A component the record cannot tell from its [`Limit`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Equivalence {
    /// Component index (0-based, model order).
    pub component: usize,
    /// Its kind.
    pub kind: ProcessKind,
    /// What it is indistinguishable from.
    pub limit: Limit,
    /// max_j |ν_c,j − ν_L,j| / b_j (< 1).
    pub ratio: f64,
    /// The level j (1-based) where that maximum is reached.
    pub level: usize,
}

impl fmt::Display for Equivalence {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "component {} ({}) is not identified by this record: its wavelet variance is within the fit's interval band of {} at every level{} (largest difference {:.2} of the band's half-width, at level {})",
            self.component,
            self.kind.name(),
            self.limit,
            if matches!(self.limit, Limit::RandomWalk { .. }) {
                " whose own interval is within ±50 %"
            } else {
                ""
            },
            self.ratio,
            self.level
        )
    }
}

/// (φ, σ²_w) of an AR1, or of a GM sampled at Δt (φ = e^(−βΔt), σ²_w = σ²(1 − φ²)).
fn ar1_form(process: &Process, dt: f64) -> Option<(f64, f64)> {
    match process {
        Process::Ar1(p) => Some((p.phi(), p.sigma2())),
        Process::GaussMarkov(p) => {
            let phi = (-p.beta() * dt).exp();
            Some((phi, p.sigma2() * (1.0 - phi * phi)))
        }
        _ => None,
    }
}

/// σ² of the white noise with the same low-frequency (f → 0) density as `process`, for the
/// stationary short-memory kinds: S(0) = σ²_w·(1 + θ)²/(1 − φ)² per sample (ARMA11; AR1 and
/// GM with θ = 0, MA1 with φ = 0, WN itself), σ²_w/(1 − Σφ_i)² for AR(p).
pub fn white_equivalent(process: &Process, dt: f64) -> Option<f64> {
    match process {
        Process::WhiteNoise(p) => Some(p.sigma2()),
        Process::Ar(p) => Some(p.sigma2() / (1.0 - p.phi().iter().sum::<f64>()).powi(2)),
        Process::Ma1(p) => Some(p.sigma2() * (1.0 + p.theta()).powi(2)),
        Process::Arma11(p) => {
            Some(p.sigma2() * (1.0 + p.theta()).powi(2) / (1.0 - p.phi()).powi(2))
        }
        _ => ar1_form(process, dt).map(|(phi, s2w)| s2w / ((1.0 - phi) * (1.0 - phi))),
    }
}

/// γ² of the random walk that `process` is over scales much shorter than its correlation
/// time: RW itself, and an AR1 or GM (x_k − x_{k−1} = w_k − (1 − φ)·x_{k−1} → w_k as φ → 1).
pub fn walk_equivalent(process: &Process, dt: f64) -> Option<f64> {
    match process {
        Process::RandomWalk(p) => Some(p.gamma2()),
        _ => ar1_form(process, dt).map(|(_, s2w)| s2w),
    }
}

/// The limits a process can be in (removal first).
fn limits(process: &Process, dt: f64) -> Vec<Limit> {
    let mut out = vec![Limit::Absent];
    match process {
        Process::Ar1(_) | Process::GaussMarkov(_) | Process::Ma1(_) => {
            out.extend(white_equivalent(process, dt).map(|sigma2| Limit::WhiteNoise { sigma2 }));
            if !matches!(process, Process::Ma1(_)) {
                out.extend(walk_equivalent(process, dt).map(|gamma2| Limit::RandomWalk { gamma2 }));
            }
        }
        Process::Arma11(p) => {
            out.push(Limit::Ar1 {
                phi: p.phi(),
                sigma2: p.sigma2(),
            });
            out.push(Limit::Ma1 {
                theta: p.theta(),
                sigma2: p.sigma2(),
            });
        }
        _ => {}
    }
    out
}

/// `process` with its amplitude (the last parameter: σ², q2, γ², ω, …) set to 1; the WV is
/// linear in it (in ω² for a drift, whose unit ω is a unit ω²).
fn unit(process: &Process) -> Option<Process> {
    let mut params = process.params();
    *params.last_mut()? = 1.0;
    Process::from_params(process.kind(), &params).ok()
}

/// The WV closest to `target` (weights 1/b_j²) among the models made of `others` and `limit`
/// with their shapes fixed and their amplitudes free (non-negative least squares): whether the
/// reduced model can reproduce the fit once the remaining components take up what the removed
/// one carried (a white noise absorbs most of a quantization noise at the finest level). The
/// limit comes back with its least-squares amplitude.
fn closest(
    target: &[f64],
    others: &[Process],
    limit: Limit,
    b: &[f64],
    dt: f64,
) -> Option<(Limit, Vec<f64>)> {
    let levels = target.len();
    let weight: Vec<f64> = b
        .iter()
        .map(|b| {
            if b.is_finite() && *b > 0.0 {
                1.0 / b
            } else {
                0.0
            }
        })
        .collect();
    let mut shapes = Vec::new();
    for p in others.iter().chain(limit.process().as_ref()) {
        shapes.push(wv_theoretical(&unit(p)?, levels, dt).ok()?);
    }
    let design = DMatrix::from_fn(levels, shapes.len(), |j, k| weight[j] * shapes[k][j]);
    let y = DVector::from_fn(levels, |j, _| weight[j] * target[j]);
    let (amplitudes, _) = nnls(&design, &y);
    let nu = (0..levels)
        .map(|j| {
            (0..shapes.len())
                .map(|k| amplitudes[k] * shapes[k][j])
                .sum()
        })
        .collect();
    let own = amplitudes.get(others.len()).copied().unwrap_or(0.0);
    let limit = match limit {
        Limit::Absent => Limit::Absent,
        Limit::WhiteNoise { .. } => Limit::WhiteNoise { sigma2: own },
        Limit::RandomWalk { .. } => Limit::RandomWalk { gamma2: own },
        Limit::Ar1 { phi, .. } => Limit::Ar1 { phi, sigma2: own },
        Limit::Ma1 { theta, .. } => Limit::Ma1 { theta, sigma2: own },
    };
    Some((limit, nu))
}

/// Half-widths b_j = z·sqrt((A·Σ̂·A')_jj) of the fit's interval for its WV.
fn band(a: &DMatrix<f64>, covariance: &DMatrix<f64>, z: f64) -> Vec<f64> {
    let spread = a * covariance;
    (0..a.nrows())
        .map(|j| z * spread.row(j).dot(&a.row(j)).max(0.0).sqrt())
        .collect()
}

/// Largest relative half-width z·sqrt(2/η_j) of a level's own chi-square interval at which the
/// level can still tell a correlated term's turnover from a random walk's straight rise: the
/// two differ by a factor of about 2 within an octave of the turnover.
const SHAPE_PRECISION: f64 = 0.5;

/// The band `b` with the levels whose own interval is wider than [`SHAPE_PRECISION`]
/// (η_j < 8z², the coarsest few) made uninformative (infinite half-width): the fit's band
/// there is the fitted shape's extrapolation from the finer levels, not evidence of a turnover.
/// Used for the AR1/GM → RW limit only: other limits differ in amplitude, which the coarse
/// levels do measure.
fn shape_levels(b: &[f64], n: usize, z: f64) -> Vec<f64> {
    b.iter()
        .enumerate()
        .map(|(i, &half)| {
            let j = i + 1;
            let eta = eta3(coefficient_count(n, j), j);
            if z * (2.0 / eta).sqrt() < SHAPE_PRECISION {
                half
            } else {
                f64::INFINITY
            }
        })
        .collect()
}

/// max_j |d_j|/b_j and its level (1-based); a level of infinite (or NaN) half-width cannot
/// tell anything apart and is skipped, a zero half-width with d_j ≠ 0 tells them apart.
fn worst(d: &[f64], b: &[f64]) -> (f64, usize) {
    d.iter()
        .zip(b)
        .enumerate()
        .filter(|(_, (_, b))| b.is_finite())
        .map(|(j, (d, b))| {
            let r = if d.abs() == 0.0 { 0.0 } else { d.abs() / b };
            (if r.is_nan() { f64::INFINITY } else { r }, j + 1)
        })
        .fold((0.0, 1), |acc, x| if x.0 > acc.0 { x } else { acc })
}

/// The components of `model` (fitted, with Jacobian `a` of its WV at `levels` levels and
/// sandwich `covariance`) that the record cannot tell from one of their limits: for each, the
/// limit with the smallest ratio. The reduced model's WV is the closest one with the other
/// components' shapes kept and every amplitude free (see `closest`). A model's only component
/// is never reported as absent. `n` is the record's length, which sets each level's η for the
/// random-walk limit (module doc).
pub fn equivalences(
    model: &Model,
    a: &DMatrix<f64>,
    covariance: &DMatrix<f64>,
    z: f64,
    dt: f64,
    n: usize,
) -> Vec<Equivalence> {
    let levels = a.nrows();
    let b = band(a, covariance, z);
    let shape_band = shape_levels(&b, n, z);
    let Ok(target) = model_wv(model, levels, dt) else {
        return Vec::new();
    };
    let components = model.components();
    components
        .iter()
        .enumerate()
        .filter_map(|(c, process)| {
            let others: Vec<Process> = components
                .iter()
                .enumerate()
                .filter(|(k, _)| *k != c)
                .map(|(_, p)| p.clone())
                .collect();
            limits(process, dt)
                .into_iter()
                .filter(|l| !(others.is_empty() && *l == Limit::Absent))
                .filter_map(|limit| {
                    let b = match limit {
                        Limit::RandomWalk { .. } => &shape_band,
                        _ => &b,
                    };
                    let (limit, nu) = closest(&target, &others, limit, b, dt)?;
                    let d: Vec<f64> = target.iter().zip(&nu).map(|(x, y)| x - y).collect();
                    let (ratio, level) = worst(&d, b);
                    (ratio < 1.0).then_some(Equivalence {
                        component: c,
                        kind: process.kind(),
                        limit,
                        ratio,
                        level,
                    })
                })
                .min_by(|x, y| x.ratio.total_cmp(&y.ratio))
        })
        .collect()
}

/// Kinds that a model holds at most once: two of them add up to one of the same kind.
fn merges(kind: ProcessKind) -> bool {
    matches!(
        kind,
        ProcessKind::Wn | ProcessKind::Qn | ProcessKind::Rw | ProcessKind::Dr
    )
}

/// The structure of `spec` with `equivalence` applied: the component replaced by its limit's
/// kind (or removed), repeated WN, QN, RW, DR merged. `None` when nothing would remain.
pub fn reduced_structure(spec: &ModelSpec, equivalence: &Equivalence) -> Option<ModelSpec> {
    let mut terms: Vec<TermSpec> = Vec::new();
    for (i, term) in spec.terms().iter().enumerate() {
        let kind = if i == equivalence.component {
            match equivalence.limit.kind() {
                Some(k) => k,
                None => continue,
            }
        } else {
            term.kind
        };
        if merges(kind) && terms.iter().any(|t| t.kind == kind) {
            continue;
        }
        terms.push(TermSpec { kind, values: None });
    }
    (!terms.is_empty()).then(|| ModelSpec::new(terms))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reduced_structures_replace_and_merge() {
        let spec: ModelSpec = "QN+AR1+AR1+WN".parse().unwrap();
        let white = Equivalence {
            component: 1,
            kind: ProcessKind::Ar1,
            limit: Limit::WhiteNoise { sigma2: 1.0 },
            ratio: 0.5,
            level: 1,
        };
        assert_eq!(
            reduced_structure(&spec, &white).unwrap().to_string(),
            "QN+WN+AR1"
        );
        let gone = Equivalence {
            component: 0,
            limit: Limit::Absent,
            ..white
        };
        assert_eq!(
            reduced_structure(&spec, &gone).unwrap().to_string(),
            "2*AR1+WN"
        );
        let single: ModelSpec = "WN".parse().unwrap();
        assert!(
            reduced_structure(
                &single,
                &Equivalence {
                    component: 0,
                    ..gone
                }
            )
            .is_none()
        );
    }
}
