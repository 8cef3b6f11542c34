//! Every process as a block of noise states, Van Loan discretization, and the augmented
//! (block-diagonal) model of a composite (docs/theory.md §6).
//!
//! Continuous form $\dot x = F x + G w$, $\operatorname E\lbrack w(t)\\, w(s)^\top\rbrack = Q_c\\,
//! \delta(t - s)$; we store $F$ and the driving spectral density $G Q_c G^\top$ ($n \times n$).
//! Discrete form $x_k = \Phi x_{k-1} + w_k$, $\operatorname{Cov}(w_k) = Q_d$, output
//! $y_k = h x_k$. Units follow docs/theory.md §6.5: per-sample parameters are converted with
//! $\Delta t$ (RW $K^2 = \gamma^2/\Delta t$, ramp slope $a = \omega/\Delta t$, …). White and
//! quantization noise are not states: they are returned as measurement noise (QN approximately,
//! ignoring its lag-1 correlation).

use nalgebra::{DMatrix, DVector};

use crate::error::{CoreError, Result};
use crate::process::{Process, check_dt};
use crate::spec::Model;

/// The state-space block of one process.
#[derive(Debug, Clone, PartialEq)]
pub struct StateBlock {
    /// One name per state, e.g. `GM[1]` or `RR[2].slope`.
    pub names: Vec<String>,
    /// Continuous dynamics matrix $F$, when the process is continuous.
    pub f: Option<DMatrix<f64>>,
    /// Continuous driving spectral density $G Q_c G^\top$ [u²/s per state unit²], with `f`.
    pub qc: Option<DMatrix<f64>>,
    /// Discrete transition $\Phi$ over $\Delta t$.
    pub phi: DMatrix<f64>,
    /// Discrete process-noise covariance $Q_d$.
    pub q: DMatrix<f64>,
    /// Output row $h$ ($1 \times n$): the process value is $h x$.
    pub h: DMatrix<f64>,
    /// Initial state mean.
    pub x0: DVector<f64>,
    /// Initial state covariance (the stationary one for stationary processes).
    pub p0: DMatrix<f64>,
}

/// How a process enters a filter.
#[derive(Debug, Clone, PartialEq)]
pub enum NoiseBlock {
    /// Not a state: white measurement noise of this per-sample variance \[u²\].
    Measurement {
        /// Per-sample variance.
        variance: f64,
    },
    /// A block of states.
    States(Box<StateBlock>),
}

/// The augmented noise-state model of a composite: block-diagonal $\Phi$, $Q_d$, $P_0$, the
/// concatenated output row, and the lumped white measurement noise (docs/theory.md §6.5).
#[derive(Debug, Clone, PartialEq)]
pub struct AugmentedModel {
    /// State names in order.
    pub state_names: Vec<String>,
    /// Continuous $F$ when every block is continuous.
    pub f: Option<DMatrix<f64>>,
    /// Continuous $G Q_c G^\top$ when every block is continuous.
    pub qc: Option<DMatrix<f64>>,
    /// Discrete transition.
    pub phi: DMatrix<f64>,
    /// Discrete process-noise covariance.
    pub q: DMatrix<f64>,
    /// Output row ($1 \times n$).
    pub h: DMatrix<f64>,
    /// Initial mean.
    pub x0: DVector<f64>,
    /// Initial covariance.
    pub p0: DMatrix<f64>,
    /// Per-sample variance of the white measurement noise (WN + QN).
    pub measurement_variance: f64,
    /// Sampling interval \[s\].
    pub dt: f64,
}

/// Van Loan's method (docs/theory.md §6.2, \[VanLoan78\]): with
///
/// $$M = \Delta t \begin{bmatrix} -F & G Q_c G^\top \cr 0 & F^\top \end{bmatrix}, \qquad
/// E = e^{M} = \begin{bmatrix} E_{11} & E_{12} \cr 0 & E_{22} \end{bmatrix},$$
///
/// returns $\Phi = E_{22}^\top = e^{F \Delta t}$ and $Q_d = \Phi E_{12}$. The matrix exponential
/// is nalgebra's scaling-and-squaring Padé approximant; $\Phi$ is taken from $e^{F \Delta t}$
/// directly (same value, better conditioned).
pub fn van_loan(
    f: &DMatrix<f64>,
    g_qc_gt: &DMatrix<f64>,
    dt: f64,
) -> Result<(DMatrix<f64>, DMatrix<f64>)> {
    check_dt(dt)?;
    let n = f.nrows();
    if f.ncols() != n || n == 0 {
        return Err(CoreError::Matrix {
            name: "F",
            reason: format!(
                "must be square and non-empty, is {}x{}",
                f.nrows(),
                f.ncols()
            ),
        });
    }
    if g_qc_gt.shape() != (n, n) {
        return Err(CoreError::Matrix {
            name: "G Q_c G'",
            reason: format!(
                "must be {n}x{n} like F, is {}x{}",
                g_qc_gt.nrows(),
                g_qc_gt.ncols()
            ),
        });
    }
    if f.iter().chain(g_qc_gt.iter()).any(|v| !v.is_finite()) {
        return Err(CoreError::Matrix {
            name: "F",
            reason: "F and G Q_c G' must be finite".into(),
        });
    }
    let scale = g_qc_gt.amax().max(1.0);
    if (g_qc_gt - g_qc_gt.transpose()).amax() > 1e-12 * scale {
        return Err(CoreError::Matrix {
            name: "G Q_c G'",
            reason: "must be symmetric".into(),
        });
    }
    let mut m = DMatrix::<f64>::zeros(2 * n, 2 * n);
    m.view_mut((0, 0), (n, n)).copy_from(&(-f * dt));
    m.view_mut((0, n), (n, n)).copy_from(&(g_qc_gt * dt));
    m.view_mut((n, n), (n, n)).copy_from(&(f.transpose() * dt));
    let e = m.exp();
    // Φ from expm(FΔt) itself: the scaling of the larger matrix M (whose norm includes
    // G Q_c G') costs digits on weak couplings such as the Schuler loop's 1/R (~1e-10 relative),
    // while E22' = e^(FΔt) in exact arithmetic.
    let phi = (f * dt).exp();
    let mut q = &phi * e.view((0, n), (n, n));
    // Q_d is symmetric in exact arithmetic; remove the rounding asymmetry.
    q = (&q + q.transpose()) * 0.5;
    Ok((phi, q))
}

/// Harvey's state-space form of ARMA(p, q) with $r = \max(p, q + 1)$ states: $T$ has $\phi$ in
/// its first column and ones on the superdiagonal, the noise loading is
/// $R = (1, \theta_1, \dots, \theta_{r-1})^\top$, and the process value is the first state.
pub fn arma_state_space(phi: &[f64], theta: &[f64]) -> (DMatrix<f64>, DVector<f64>) {
    let r = phi.len().max(theta.len() + 1);
    let mut transition = DMatrix::zeros(r, r);
    for (i, &c) in phi.iter().enumerate() {
        transition[(i, 0)] = c;
    }
    for i in 0..r - 1 {
        transition[(i, i + 1)] = 1.0;
    }
    let loading = DVector::from_fn(r, |i, _| {
        if i == 0 {
            1.0
        } else {
            theta.get(i - 1).copied().unwrap_or(0.0)
        }
    });
    (transition, loading)
}

/// Solves the discrete Lyapunov equation $P = A P A^\top + Q$ for a stable $A$ by the doubling
/// recursion $P \leftarrow P + A P A^\top$, $A \leftarrow A^2$ (quadratic convergence: $2^k$
/// terms after $k$ steps).
pub fn stationary_covariance(a: &DMatrix<f64>, q: &DMatrix<f64>) -> DMatrix<f64> {
    let mut p = q.clone();
    let mut power = a.clone();
    for _ in 0..80 {
        let increment = &power * &p * power.transpose();
        p += &increment;
        power = &power * &power;
        if increment.amax() <= 1e-17 * p.amax() || power.amax() == 0.0 {
            break;
        }
    }
    (&p + p.transpose()) * 0.5
}

fn scalar(value: f64) -> DMatrix<f64> {
    DMatrix::from_element(1, 1, value)
}

fn continuous_block(
    names: Vec<String>,
    f: DMatrix<f64>,
    qc: DMatrix<f64>,
    h: DMatrix<f64>,
    x0: DVector<f64>,
    p0: DMatrix<f64>,
    dt: f64,
) -> Result<StateBlock> {
    let (phi, q) = van_loan(&f, &qc, dt)?;
    Ok(StateBlock {
        names,
        f: Some(f),
        qc: Some(qc),
        phi,
        q,
        h,
        x0,
        p0,
    })
}

fn arma_block(label: &str, phi: &[f64], theta: &[f64], sigma2: f64) -> StateBlock {
    let (transition, loading) = arma_state_space(phi, theta);
    let r = loading.len();
    let q = &loading * loading.transpose() * sigma2;
    let p0 = stationary_covariance(&transition, &q);
    let mut h = DMatrix::zeros(1, r);
    h[(0, 0)] = 1.0;
    StateBlock {
        names: (0..r).map(|i| format!("{label}.{i}")).collect(),
        f: None,
        qc: None,
        phi: transition,
        q,
        h,
        x0: DVector::zeros(r),
        p0,
    }
}

fn ramp_block(label: &str, slope_mean: f64, slope_variance: f64, dt: f64) -> Result<StateBlock> {
    continuous_block(
        vec![format!("{label}.value"), format!("{label}.slope")],
        DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]),
        DMatrix::zeros(2, 2),
        DMatrix::from_row_slice(1, 2, &[1.0, 0.0]),
        DVector::from_vec(vec![0.0, slope_mean]),
        DMatrix::from_diagonal(&DVector::from_vec(vec![0.0, slope_variance])),
        dt,
    )
}

impl Process {
    /// The noise block of this process sampled every `dt` seconds; `label` names its states.
    pub fn noise_block(&self, label: &str, dt: f64) -> Result<NoiseBlock> {
        self.check_sampling(dt)?;
        let one = || vec![label.to_string()];
        let block = match self {
            Process::WhiteNoise(p) => {
                return Ok(NoiseBlock::Measurement {
                    variance: p.sigma2(),
                });
            }
            Process::QuantizationNoise(p) => {
                return Ok(NoiseBlock::Measurement {
                    variance: 2.0 * p.q2(),
                });
            }
            Process::RandomWalk(p) => continuous_block(
                one(),
                scalar(0.0),
                scalar(p.gamma2() / dt),
                scalar(1.0),
                DVector::zeros(1),
                scalar(0.0),
                dt,
            )?,
            Process::RandomConstant(p) => continuous_block(
                one(),
                scalar(0.0),
                scalar(0.0),
                scalar(1.0),
                DVector::zeros(1),
                scalar(p.sigma2()),
                dt,
            )?,
            Process::Drift(p) => ramp_block(label, p.omega() / dt, 0.0, dt)?,
            Process::RandomRamp(p) => ramp_block(label, 0.0, p.sigma2() / (dt * dt), dt)?,
            Process::GaussMarkov(p) => {
                // Exact scalar discretization: Van Loan's e^(−FΔt) = e^(βΔt) overflows for a
                // correlation time far below Δt (a fitted GM in its white-noise limit), and
                // Φ = e^(−βΔt), Q_d = σ²(1 − e^(−2βΔt)) are what it computes in exact arithmetic.
                check_dt(dt)?;
                let phi = (-p.beta() * dt).exp();
                StateBlock {
                    names: one(),
                    f: Some(scalar(-p.beta())),
                    qc: Some(scalar(2.0 * p.beta() * p.sigma2())),
                    phi: scalar(phi),
                    q: scalar(-p.sigma2() * (-2.0 * p.beta() * dt).exp_m1()),
                    h: scalar(1.0),
                    x0: DVector::zeros(1),
                    p0: scalar(p.sigma2()),
                }
            }
            Process::Ar1(p) => StateBlock {
                names: one(),
                f: None,
                qc: None,
                phi: scalar(p.phi()),
                q: scalar(p.sigma2()),
                h: scalar(1.0),
                x0: DVector::zeros(1),
                p0: scalar(p.stationary_variance()),
            },
            Process::Ma1(p) => arma_block(label, &[], &[p.theta()], p.sigma2()),
            Process::Arma11(p) => arma_block(label, &[p.phi()], &[p.theta()], p.sigma2()),
            Process::Ar(p) => arma_block(label, p.phi(), &[], p.sigma2()),
            Process::Arma(p) => arma_block(label, p.phi(), p.theta(), p.sigma2()),
            Process::Sinusoid(p) => {
                let w0 = std::f64::consts::TAU * p.freq_hz();
                let power = 0.5 * p.amplitude() * p.amplitude();
                continuous_block(
                    vec![format!("{label}.value"), format!("{label}.rate")],
                    DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -w0 * w0, 0.0]),
                    DMatrix::zeros(2, 2),
                    DMatrix::from_row_slice(1, 2, &[1.0, 0.0]),
                    DVector::zeros(2),
                    DMatrix::from_diagonal(&DVector::from_vec(vec![power, w0 * w0 * power])),
                    dt,
                )?
            }
            Process::BiasInstability(p) => {
                let gms = p.gauss_markovs();
                let betas = DVector::from_iterator(gms.len(), gms.iter().map(|g| g.beta()));
                let densities = DVector::from_iterator(
                    gms.len(),
                    gms.iter().map(|g| 2.0 * g.beta() * g.sigma2()),
                );
                let variances = DVector::from_iterator(gms.len(), gms.iter().map(|g| g.sigma2()));
                continuous_block(
                    (0..gms.len()).map(|i| format!("{label}.{i}")).collect(),
                    DMatrix::from_diagonal(&(-betas)),
                    DMatrix::from_diagonal(&densities),
                    DMatrix::from_element(1, gms.len(), 1.0),
                    DVector::zeros(gms.len()),
                    DMatrix::from_diagonal(&variances),
                    dt,
                )?
            }
        };
        Ok(NoiseBlock::States(Box::new(block)))
    }
}

fn block_diagonal(blocks: &[&DMatrix<f64>]) -> DMatrix<f64> {
    let n: usize = blocks.iter().map(|b| b.nrows()).sum();
    let mut out = DMatrix::zeros(n, n);
    let mut at = 0;
    for b in blocks {
        out.view_mut((at, at), b.shape()).copy_from(b);
        at += b.nrows();
    }
    out
}

impl Model {
    /// The augmented noise-state model of the composite at sampling interval `dt`
    /// (docs/theory.md §6.5). Component `i` of kind `K` labels its states `K[i]`.
    pub fn state_space(&self, dt: f64) -> Result<AugmentedModel> {
        let mut blocks = Vec::new();
        let mut measurement_variance = 0.0;
        for (i, component) in self.components().iter().enumerate() {
            match component.noise_block(&format!("{}[{i}]", component.name()), dt)? {
                NoiseBlock::Measurement { variance } => measurement_variance += variance,
                NoiseBlock::States(block) => blocks.push(*block),
            }
        }
        let collect = |pick: fn(&StateBlock) -> &DMatrix<f64>| {
            block_diagonal(&blocks.iter().map(pick).collect::<Vec<_>>())
        };
        let all_continuous = blocks.iter().all(|b| b.f.is_some());
        let optional = |pick: fn(&StateBlock) -> Option<&DMatrix<f64>>| {
            all_continuous.then(|| {
                block_diagonal(
                    &blocks
                        .iter()
                        .map(|b| pick(b).expect("checked"))
                        .collect::<Vec<_>>(),
                )
            })
        };
        let n: usize = blocks.iter().map(|b| b.names.len()).sum();
        let mut h = DMatrix::zeros(1, n);
        let mut x0 = DVector::zeros(n);
        let mut at = 0;
        for b in &blocks {
            let k = b.names.len();
            h.view_mut((0, at), (1, k)).copy_from(&b.h);
            x0.rows_mut(at, k).copy_from(&b.x0);
            at += k;
        }
        Ok(AugmentedModel {
            state_names: blocks.iter().flat_map(|b| b.names.clone()).collect(),
            f: optional(|b| b.f.as_ref()),
            qc: optional(|b| b.qc.as_ref()),
            phi: collect(|b| &b.phi),
            q: collect(|b| &b.q),
            h,
            x0,
            p0: collect(|b| &b.p0),
            measurement_variance,
            dt,
        })
    }
}
