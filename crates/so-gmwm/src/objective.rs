//! The GMWM objective (docs/theory.md §5.1–5.2) as a weighted least-squares problem.
//!
//! ```text
//! Q(θ) = (ν̂ − ν(θ))'·Ω·(ν̂ − ν(θ)) = ‖r‖²,   r = W·(ν̂ − ν(θ)),   Ω = W'W
//! ```
//!
//! Diagonal Ω = diag(1/V̂_jj) gives W = diag(1/sd_j): every level's residual in units of its
//! own standard error, which also scales the problem (ν̂ spans many decades). The efficient
//! Ω = V̂⁻¹ is factored on the correlation scale, V̂ = D·R·D, R = L·L' (Cholesky), so that
//! W = L⁻¹·D⁻¹ never forms an explicit inverse of a badly scaled matrix.

use nalgebra::{DMatrix, DVector};
use so_wavelet::theory::{model_wv, model_wv_and_jacobian};

use crate::error::{GmwmError, Result};
use crate::param::Parametrization;

/// The weighting matrix Ω of the objective.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum Weighting {
    /// Ω = diag(1/Var̂(ν̂²_j)) (default, docs/theory.md §5.2).
    #[default]
    Diagonal,
    /// Two-step efficient Ω = Ṽ⁻¹, Ṽ the full V̂ of the moments re-levelled at the first-step
    /// (diagonal) fit.
    Efficient,
}

/// Ω through its whitening factor W (Ω = W'W).
#[derive(Debug, Clone)]
pub struct Weight {
    whitening: DMatrix<f64>,
    kind: Weighting,
}

impl Weight {
    /// Ω of `kind` from V̂.
    ///
    /// # Errors
    /// [`GmwmError::SingularCovariance`] when V̂ is not positive definite (efficient only).
    pub fn new(covariance: &DMatrix<f64>, kind: Weighting) -> Result<Self> {
        let j = covariance.nrows();
        let sd = DVector::from_fn(j, |i, _| covariance[(i, i)].sqrt());
        let whitening = match kind {
            Weighting::Diagonal => DMatrix::from_diagonal(&sd.map(|s| 1.0 / s)),
            Weighting::Efficient => {
                let corr = DMatrix::from_fn(j, j, |a, b| covariance[(a, b)] / (sd[a] * sd[b]));
                let chol = corr.cholesky().ok_or(GmwmError::SingularCovariance)?;
                let l_inv = chol
                    .l()
                    .solve_lower_triangular(&DMatrix::identity(j, j))
                    .ok_or(GmwmError::SingularCovariance)?;
                let w = DMatrix::from_fn(j, j, |a, b| l_inv[(a, b)] / sd[b]);
                if w.iter().any(|v| !v.is_finite()) {
                    return Err(GmwmError::SingularCovariance);
                }
                w
            }
        };
        Ok(Self { whitening, kind })
    }

    /// The kind of weighting.
    pub fn kind(&self) -> Weighting {
        self.kind
    }

    /// W (Ω = W'W).
    pub fn whitening(&self) -> &DMatrix<f64> {
        &self.whitening
    }

    /// Ω = W'W.
    pub fn omega(&self) -> DMatrix<f64> {
        self.whitening.transpose() * &self.whitening
    }

    /// (ν̂ − ν)'Ω(ν̂ − ν).
    pub fn quadratic(&self, diff: &[f64]) -> f64 {
        (&self.whitening * DVector::from_column_slice(diff)).norm_squared()
    }
}

/// Theoretical WV ν(θ) and its Jacobian A = ∂ν/∂θ' (J × p) at natural θ.
///
/// # Errors
/// [`GmwmError::Core`] / [`GmwmError::Wavelet`] when θ is not a valid model.
pub fn wv_and_jacobian(
    par: &Parametrization,
    theta: &[f64],
    levels: usize,
    dt: f64,
) -> Result<(Vec<f64>, DMatrix<f64>)> {
    let model = par.model(theta)?;
    let (nu, jac) = model_wv_and_jacobian(&model, levels, dt)?;
    let a = DMatrix::from_fn(levels, theta.len(), |j, p| jac[p][j]);
    Ok((nu, a))
}

/// The objective of one structure, one ν̂ and one Ω, in the unconstrained coordinates u.
pub struct Problem<'a> {
    /// Parametrisation θ = T(u).
    pub par: &'a Parametrization,
    /// ν̂.
    pub nu_hat: &'a [f64],
    /// Ω.
    pub weight: &'a Weight,
    /// Δt (s).
    pub dt: f64,
}

impl Problem<'_> {
    fn levels(&self) -> usize {
        self.nu_hat.len()
    }

    /// θ = T(u).
    pub fn natural(&self, u: &[f64]) -> Vec<f64> {
        let mut theta = vec![0.0; u.len()];
        self.par.to_natural(u, &mut theta, None);
        theta
    }

    /// Weighted residual r(u); `None` where the model is invalid or not finite.
    pub fn residual(&self, u: &[f64]) -> Option<DVector<f64>> {
        let theta = self.natural(u);
        let model = self.par.model(&theta).ok()?;
        let nu = model_wv(&model, self.levels(), self.dt).ok()?;
        let diff = DVector::from_iterator(
            self.levels(),
            self.nu_hat.iter().zip(&nu).map(|(a, b)| a - b),
        );
        let r = self.weight.whitening() * diff;
        r.iter().all(|v| v.is_finite()).then_some(r)
    }

    /// r(u) and ∂r/∂u' = −W·A·∂θ/∂u'.
    pub fn residual_and_jacobian(&self, u: &[f64]) -> Option<(DVector<f64>, DMatrix<f64>)> {
        let p = u.len();
        let mut theta = vec![0.0; p];
        let mut dtheta = DMatrix::zeros(p, p);
        self.par.to_natural(u, &mut theta, Some(&mut dtheta));
        let (nu, a) = wv_and_jacobian(self.par, &theta, self.levels(), self.dt).ok()?;
        let diff = DVector::from_iterator(
            self.levels(),
            self.nu_hat.iter().zip(&nu).map(|(x, y)| x - y),
        );
        let r = self.weight.whitening() * diff;
        let jr = -(self.weight.whitening() * a * dtheta);
        (r.iter().chain(jr.iter()).all(|v| v.is_finite())).then_some((r, jr))
    }

    /// Q at natural θ (∞ if invalid).
    pub fn objective_natural(&self, theta: &[f64]) -> f64 {
        let Ok(model) = self.par.model(theta) else {
            return f64::INFINITY;
        };
        match model_wv(&model, self.levels(), self.dt) {
            Ok(nu) => {
                let diff: Vec<f64> = self.nu_hat.iter().zip(&nu).map(|(a, b)| a - b).collect();
                let q = self.weight.quadratic(&diff);
                if q.is_finite() { q } else { f64::INFINITY }
            }
            Err(_) => f64::INFINITY,
        }
    }
}
