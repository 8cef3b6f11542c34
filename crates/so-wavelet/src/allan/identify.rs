//! IEEE Std 952 / 1554 noise coefficients from the Allan deviation (docs/theory.md §2.13, §0.5).
//!
//! `AVAR(τ) = 3Q²/τ² + N²/τ + (2 ln 2/π)·B² + K²τ/3 + R²τ²/2`, i.e. log-log slopes of
//! σ(τ) of −1 (quantization Q), −1/2 (angle/velocity random walk N), 0 (bias instability
//! B, σ = 0.664·B), +1/2 (rate random walk K) and +1 (rate ramp R).
//!
//! Read-out ([`identify`]): (1) the whole model is fitted to the overlapping AVAR over all τ
//! by non-negative least squares weighted by the inverse variance of each AVAR estimate,
//! `EDF/(2·AVAR²)` (docs/theory.md §4.5), with AVAR taken from the fit itself (iterated); the
//! coefficients' standard errors and chi-square (Satterthwaite) intervals come from that
//! fit; (2) a term is reported only where it carries at least half of the fitted AVAR over
//! some τ range and is significant; (3) over that range the §2.13 robust fixed-slope fit
//! `log10 σ = log10 c + s·log10 τ` of σ with the *other* fitted terms removed is reported
//! beside it, converted with the table's factor (N = c, Q = c/√3, K = c·√3, R = c·√2,
//! B = c/0.664).
//!
//! Units: those of the input rate `u` with τ in s — N (`u·s^½`), B (`u`), K (`u·s^−½`), Q (`u·s`),
//! R (`u/s`); [`IeeeCoefficients::to_gyro_hour_units`] converts deg/s-based values to the
//! datasheet units of §0.5.

use crate::WaveletError;
use crate::allan::ci::chi_square_interval;
use crate::allan::{
    AllanKind, AllanParams, AllanPoint, DEFAULT_CI_LEVEL, DataType, NoiseModel, TauGrid, allan,
};

/// Share of the fitted AVAR a term must carry at a τ for that τ to join its read-out range.
pub const DOMINANCE: f64 = 0.5;

/// One IEEE term.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum IeeeTerm {
    /// Quantization noise Q (slope −1).
    Quantization,
    /// Angle / velocity random walk N (slope −1/2).
    RandomWalkAngle,
    /// Bias instability B (slope 0).
    BiasInstability,
    /// Rate random walk K (slope +1/2).
    RateRandomWalk,
    /// Rate ramp R (slope +1).
    RateRamp,
}

impl IeeeTerm {
    /// The five terms in slope order.
    pub const ALL: [IeeeTerm; 5] = [
        IeeeTerm::Quantization,
        IeeeTerm::RandomWalkAngle,
        IeeeTerm::BiasInstability,
        IeeeTerm::RateRandomWalk,
        IeeeTerm::RateRamp,
    ];

    /// Log-log slope of σ(τ).
    pub fn slope(self) -> f64 {
        match self {
            IeeeTerm::Quantization => -1.0,
            IeeeTerm::RandomWalkAngle => -0.5,
            IeeeTerm::BiasInstability => 0.0,
            IeeeTerm::RateRandomWalk => 0.5,
            IeeeTerm::RateRamp => 1.0,
        }
    }

    /// Coefficient = factor · c, with σ(τ) = c·τ^slope (docs/theory.md §2.13); for B,
    /// 1/0.664 = 1/√(2 ln2/π), c being the Allan-deviation floor.
    pub fn factor(self) -> f64 {
        match self {
            IeeeTerm::Quantization => 1.0 / 3f64.sqrt(),
            IeeeTerm::RandomWalkAngle => 1.0,
            IeeeTerm::BiasInstability => {
                1.0 / (2.0 * std::f64::consts::LN_2 / std::f64::consts::PI).sqrt()
            }
            IeeeTerm::RateRandomWalk => 3f64.sqrt(),
            IeeeTerm::RateRamp => 2f64.sqrt(),
        }
    }

    /// τ of the classical single-point read-out (σ at 1 s for N, √3 s for Q, 3 s for K, √2 s
    /// for R); B is read at the minimum of σ instead (`None`).
    pub fn classical_tau(self) -> Option<f64> {
        match self {
            IeeeTerm::Quantization => Some(3f64.sqrt()),
            IeeeTerm::RandomWalkAngle => Some(1.0),
            IeeeTerm::BiasInstability => None,
            IeeeTerm::RateRandomWalk => Some(3.0),
            IeeeTerm::RateRamp => Some(2f64.sqrt()),
        }
    }

    /// The IEEE letter.
    pub fn letter(self) -> &'static str {
        match self {
            IeeeTerm::Quantization => "Q",
            IeeeTerm::RandomWalkAngle => "N",
            IeeeTerm::BiasInstability => "B",
            IeeeTerm::RateRandomWalk => "K",
            IeeeTerm::RateRamp => "R",
        }
    }

    /// Basis function of the AVAR model: AVAR contribution per unit squared coefficient.
    fn basis(self, tau: f64) -> f64 {
        match self {
            IeeeTerm::Quantization => 3.0 / (tau * tau),
            IeeeTerm::RandomWalkAngle => 1.0 / tau,
            IeeeTerm::BiasInstability => 2.0 * std::f64::consts::LN_2 / std::f64::consts::PI,
            IeeeTerm::RateRandomWalk => tau / 3.0,
            IeeeTerm::RateRamp => tau * tau / 2.0,
        }
    }
}

/// A read-out coefficient.
#[derive(Debug, Clone, PartialEq)]
pub struct IeeeValue {
    /// The coefficient from the joint weighted five-term fit (units in the module doc).
    pub value: f64,
    /// Confidence interval of the coefficient at [`DEFAULT_CI_LEVEL`]: the chi-square
    /// interval of its square with Satterthwaite's degrees of freedom `2·(c/sd)²` from the
    /// joint fit's standard error `sd`, which accounts for the correlation of the AVAR
    /// estimates across τ (see [`identify`]).
    pub interval: (f64, f64),
    /// τ range (s) where the term carries at least [`DOMINANCE`] of the fitted AVAR.
    pub tau_range: (f64, f64),
    /// Where the read-out applies: the classical τ (1 s for N, …), or for B the τ of the
    /// smallest σ in the range.
    pub tau_read: f64,
    /// Number of τ points in `tau_range`.
    pub n_points: usize,
    /// The §2.13 fixed-slope read-out over `tau_range` (other terms removed), for
    /// comparison; `None` if fewer than two τ are left after removing the other terms.
    pub fixed_slope: Option<f64>,
}

/// Result of [`identify`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct IeeeCoefficients {
    /// Quantization Q (`u·s`).
    pub q: Option<IeeeValue>,
    /// Random walk N (`u·s^½`).
    pub n: Option<IeeeValue>,
    /// Bias instability B (`u`).
    pub b: Option<IeeeValue>,
    /// Rate random walk K (`u·s^−½`).
    pub k: Option<IeeeValue>,
    /// Rate ramp R (`u/s`).
    pub r: Option<IeeeValue>,
    /// Why a term is absent, and other notes.
    pub warnings: Vec<String>,
}

impl IeeeCoefficients {
    /// The entry of `term`.
    pub fn get(&self, term: IeeeTerm) -> Option<&IeeeValue> {
        match term {
            IeeeTerm::Quantization => self.q.as_ref(),
            IeeeTerm::RandomWalkAngle => self.n.as_ref(),
            IeeeTerm::BiasInstability => self.b.as_ref(),
            IeeeTerm::RateRandomWalk => self.k.as_ref(),
            IeeeTerm::RateRamp => self.r.as_ref(),
        }
    }

    fn slot(&mut self, term: IeeeTerm) -> &mut Option<IeeeValue> {
        match term {
            IeeeTerm::Quantization => &mut self.q,
            IeeeTerm::RandomWalkAngle => &mut self.n,
            IeeeTerm::BiasInstability => &mut self.b,
            IeeeTerm::RateRandomWalk => &mut self.k,
            IeeeTerm::RateRamp => &mut self.r,
        }
    }

    /// Every value and interval multiplied by `k` (unit change of the rate, e.g. rad → deg
    /// is `180/π`).
    pub fn scaled(&self, k: f64) -> IeeeCoefficients {
        self.map(|_| k)
    }

    /// From an input in deg/s (gyro) to datasheet units (docs/theory.md §0.5): N in deg/√h (×60),
    /// B in deg/h (×3600), K in deg/h/√h (×216000), Q in deg (×1), R in deg/h² (×3600²).
    /// The same factors take m/s² accelerometer values to m/s/√h, m/s²·(s/h)…; for g-based
    /// accelerometer datasheets use [`IeeeCoefficients::scaled`] first.
    pub fn to_gyro_hour_units(&self) -> IeeeCoefficients {
        self.map(|t| match t {
            IeeeTerm::Quantization => 1.0,
            IeeeTerm::RandomWalkAngle => DEG_PER_SQRT_S_TO_DEG_PER_SQRT_H,
            IeeeTerm::BiasInstability => DEG_PER_S_TO_DEG_PER_H,
            IeeeTerm::RateRandomWalk => DEG_PER_S_SQRT_S_TO_DEG_PER_H_SQRT_H,
            IeeeTerm::RateRamp => DEG_PER_S2_TO_DEG_PER_H2,
        })
    }

    fn map(&self, factor: impl Fn(IeeeTerm) -> f64) -> IeeeCoefficients {
        let mut out = self.clone();
        for t in IeeeTerm::ALL {
            let f = factor(t);
            if let Some(v) = out.slot(t) {
                v.value *= f;
                v.fixed_slope = v.fixed_slope.map(|c| c * f);
                v.interval = (v.interval.0 * f, v.interval.1 * f);
            }
        }
        out
    }
}

/// deg/√s → deg/√h (docs/theory.md §0.5).
pub const DEG_PER_SQRT_S_TO_DEG_PER_SQRT_H: f64 = 60.0;
/// deg/s → deg/h.
pub const DEG_PER_S_TO_DEG_PER_H: f64 = 3600.0;
/// deg/s/√s → deg/h/√h.
pub const DEG_PER_S_SQRT_S_TO_DEG_PER_H_SQRT_H: f64 = 216_000.0;
/// deg/s² → deg/h².
pub const DEG_PER_S2_TO_DEG_PER_H2: f64 = 3600.0 * 3600.0;

/// Cluster sizes ≈ 2^(i/4) (four per octave), distinct, up to `max`.
fn dense_grid(max: usize) -> Vec<usize> {
    let mut ms: Vec<usize> = (0..)
        .map(|i| 2f64.powf(i as f64 / 4.0).round() as usize)
        .take_while(|&m| m <= max)
        .collect();
    ms.dedup();
    ms
}

/// IEEE 952 read-out from rate samples at interval `dt`: overlapping AVAR on four τ per
/// octave up to N/10 (at least ~10 clusters), then [`identify`].
pub fn identify_series(y: &[f64], dt: f64) -> Result<IeeeCoefficients, WaveletError> {
    let max = (y.len() / 10).min(AllanKind::Overlapping.max_cluster(y.len() + 1));
    if max < 4 {
        return Err(WaveletError::TooShort {
            n: y.len(),
            needed: 40,
            what: "the IEEE 952 read-out",
        });
    }
    let params = AllanParams {
        kind: AllanKind::Overlapping,
        taus: TauGrid::List(dense_grid(max)),
        data_type: DataType::Rate,
        dt,
        // The read-out's weights and intervals want honest EDFs at the largest τ, not
        // Stable32's few-mean identification (see NoiseModel::IdentifyRobust).
        noise: NoiseModel::IdentifyRobust,
        ..Default::default()
    };
    Ok(identify(&allan(y, &params)?.points))
}

/// Weighted least squares with non-negative coefficients on a handful of basis columns:
/// every subset of columns is solved unconstrained (normal equations, ≤ 5 unknowns) and
/// the feasible solution of least residual wins — exact for this size.
fn nnls(columns: &[Vec<f64>], target: &[f64], weights: &[f64]) -> Vec<f64> {
    let k = columns.len();
    let mut best = (f64::INFINITY, vec![0.0; k]);
    for mask in 1u32..(1 << k) {
        let idx: Vec<usize> = (0..k).filter(|i| mask & (1 << i) != 0).collect();
        let p = idx.len();
        let mut a = vec![vec![0.0; p + 1]; p];
        for (r, &i) in idx.iter().enumerate() {
            for (c, &j) in idx.iter().enumerate() {
                a[r][c] = (0..target.len())
                    .map(|t| weights[t] * columns[i][t] * columns[j][t])
                    .sum();
            }
            a[r][p] = (0..target.len())
                .map(|t| weights[t] * columns[i][t] * target[t])
                .sum();
        }
        let Some(sol) = solve(a) else { continue };
        if sol.iter().any(|&v| v <= 0.0) {
            continue;
        }
        let mut full = vec![0.0; k];
        for (s, &i) in sol.iter().zip(&idx) {
            full[i] = *s;
        }
        let res: f64 = (0..target.len())
            .map(|t| {
                let fit: f64 = (0..k).map(|i| full[i] * columns[i][t]).sum();
                weights[t] * (target[t] - fit).powi(2)
            })
            .sum();
        if res < best.0 {
            best = (res, full);
        }
    }
    best.1
}

/// Gaussian elimination with partial pivoting on an augmented matrix (`None` when
/// singular or not finite).
pub(crate) fn solve(mut a: Vec<Vec<f64>>) -> Option<Vec<f64>> {
    let p = a.len();
    for col in 0..p {
        let piv = (col..p).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[piv][col].abs() < 1e-300 {
            return None;
        }
        a.swap(col, piv);
        let (top, bottom) = a.split_at_mut(col + 1);
        let pivot = &top[col];
        for row in bottom {
            let f = row[col] / pivot[col];
            for (x, pv) in row[col..].iter_mut().zip(&pivot[col..]) {
                *x -= f * pv;
            }
        }
    }
    let mut x = vec![0.0; p];
    for r in (0..p).rev() {
        let s: f64 = (r + 1..p).map(|c| a[r][c] * x[c]).sum();
        x[r] = (a[r][p] - s) / a[r][r];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// Largest number of reweighting passes of the joint fit (it settles in a handful).
const MAX_REWEIGHTS: usize = 50;

/// A term is read out only if its joint-fit coefficient is at least this many standard
/// errors above zero (otherwise a noise wiggle at the last τ, e.g. a spurious rate ramp,
/// could "dominate" two points).
pub const DETECTION_Z: f64 = 2.0;

/// Joint weighted five-term fit: coefficients (squared IEEE coefficients, AVAR units per
/// basis), their covariance, and the fitted AVAR at every τ.
struct JointFit {
    coef: [f64; 5],
    cov: [[f64; 5]; 5],
    fitted: Vec<f64>,
}

/// Power-law noise behind a term, for the correlation of AVAR estimates between τ values:
/// the exponent of the two-sided rate PSD `S(f) ∝ |f|^β` (QN β = 2, WN 0, BI −1, RW −2; the
/// deterministic ramp has no variance of its own and takes the RW value).
fn psd_exponent(i: usize) -> i32 {
    [2, 0, -1, -2, -2][i]
}

/// Correlation of overlapping AVAR estimates at τ and `2^octaves·τ` for `S(f) ∝ |f|^β`.
///
/// For a Gaussian process the squared Allan differences z_τ have (Isserlis)
/// `Cov(z₁²(t), z₂²(s)) = 2·C₁₂(t−s)²`, so averaging over a record of length T gives
/// `Cov(AVAR̂₁, AVAR̂₂) ≈ (2/T)·∫ S(f)²|H₁(f)|²|H₂(f)|² df`, `|H_τ(f)|² = 2 sin⁴(πfτ)/(πfτ)²`
/// (the AVAR transfer function, docs/theory.md §0.4). The correlation is that integral over the
/// geometric mean of the two variances; it depends only on the τ ratio for β ≤ 0. It is
/// evaluated on a log-frequency grid, with sin⁴ replaced by its mean 3/8 where fτ > 8 (the
/// tail then carries < 0.1 % of the integral). For β = 2 (QN) the integral is dominated by
/// frequencies near Nyquist, where it tends to ⟨sin⁴a·sin⁴b⟩/⟨sin⁸⟩ = (9/64)/(35/128) ≈ 0.51
/// for unrelated phases: that limit is used.
fn avar_correlation(beta: i32, octaves: f64) -> f64 {
    if octaves == 0.0 {
        return 1.0;
    }
    if beta == 2 {
        return 18.0 / 35.0;
    }
    let t2 = 2f64.powf(octaves);
    let g = |f: f64, tau: f64| {
        let x = std::f64::consts::PI * f * tau;
        let s4 = if f * tau > 8.0 {
            0.375
        } else {
            x.sin().powi(4)
        };
        s4 / (x * x)
    };
    // u = ln f from 1e-3/τ₂ to 1e3/τ₁ (τ₁ = 1), 400 points per decade.
    let (u0, u1) = ((1e-3 / t2).ln(), 1e3f64.ln());
    let steps = ((u1 - u0) / std::f64::consts::LN_10 * 400.0).ceil() as usize;
    let du = (u1 - u0) / steps as f64;
    let (mut c12, mut v1, mut v2) = (0.0, 0.0, 0.0);
    for k in 0..=steps {
        let f = (u0 + k as f64 * du).exp();
        // S² df = f^(2β)·f du.
        let w = f.powi(2 * beta + 1);
        let (g1, g2) = (g(f, 1.0), g(f, t2));
        c12 += w * g1 * g2;
        v1 += w * g1 * g1;
        v2 += w * g2 * g2;
    }
    c12 / (v1 * v2).sqrt()
}

/// [`avar_correlation`] at `steps`/32 octaves: it varies slowly with the τ ratio and depends
/// on nothing else, so it is computed once per (β, 1/32 octave) for the process (every
/// read-out of every channel asks for the same few dozen).
fn memoised_avar_correlation(beta: i32, steps: i64) -> f64 {
    use std::collections::HashMap;
    use std::sync::{Mutex, OnceLock};
    static MEMO: OnceLock<Mutex<HashMap<(i32, i64), f64>>> = OnceLock::new();
    let memo = MEMO.get_or_init(|| Mutex::new(HashMap::new()));
    if let Some(&r) = memo
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .get(&(beta, steps))
    {
        return r;
    }
    let r = avar_correlation(beta, steps as f64 / 32.0);
    memo.lock()
        .unwrap_or_else(|e| e.into_inner())
        .insert((beta, steps), r);
    r
}

/// Iteratively reweighted NNLS of `AVAR(τ) = Σ c_i·basis_i(τ)` with weights
/// `1/Var(AVAR̂) = EDF/(2·AVAR(τ)²)` taken from the *fitted* curve (weights from the
/// estimates themselves would favour the low ones and bias every coefficient down).
///
/// The coefficients' covariance is the sandwich `G·Σ·Gᵀ`, `G = (AᵀWA)⁻¹AᵀW` over the
/// active terms, where `Σ_jk = ρ_jk·sd_j·sd_k`, `sd_j = fit_j·sqrt(2/EDF_j)`, and ρ_jk the
/// correlation of AVAR estimates at τ_j, τ_k ([`avar_correlation`]) of each term's noise,
/// averaged with weights √(share_j·share_k) of the terms in the fit: neighbouring τ of a dense grid are nearly fully
/// correlated, and for RW all τ share the same low frequencies, so a diagonal Σ would
/// understate the error several times.
fn reweighted_fit(taus: &[f64], avar: &[f64], edf: &[f64]) -> Reweighted {
    let n = taus.len();
    let raw: Vec<Vec<f64>> = IeeeTerm::ALL
        .iter()
        .map(|t| taus.iter().map(|&tau| t.basis(tau)).collect())
        .collect();
    // Scale each column to unit size at the data so that the normal equations stay
    // well conditioned over many decades of τ.
    let scale: Vec<f64> = raw
        .iter()
        .map(|c| {
            (c.iter()
                .zip(avar)
                .map(|(b, y)| y / b)
                .fold(f64::INFINITY, f64::min))
            .max(f64::MIN_POSITIVE)
        })
        .collect();
    let cols: Vec<Vec<f64>> = raw
        .iter()
        .zip(&scale)
        .map(|(c, s)| c.iter().map(|v| v * s).collect())
        .collect();
    let model_at = |c: &[f64], t: usize| -> f64 { (0..5).map(|i| c[i] * cols[i][t]).sum() };
    let mut weights: Vec<f64> = (0..n).map(|t| edf[t] / (2.0 * avar[t] * avar[t])).collect();
    let mut c = nnls(&cols, avar, &weights);
    for _ in 0..MAX_REWEIGHTS {
        weights = (0..n)
            .map(|t| {
                let f = model_at(&c, t).max(f64::MIN_POSITIVE);
                edf[t] / (2.0 * f * f)
            })
            .collect();
        let next = nnls(&cols, avar, &weights);
        let moved = next
            .iter()
            .zip(&c)
            .map(|(a, b)| (a - b).abs() / a.abs().max(b.abs()).max(f64::MIN_POSITIVE))
            .fold(0.0, f64::max);
        c = next;
        if moved < 1e-9 {
            break;
        }
    }
    let fitted: Vec<f64> = (0..n).map(|t| model_at(&c, t)).collect();
    Reweighted {
        cols,
        scale,
        c,
        weights,
        fitted,
    }
}

/// The reweighted NNLS of [`reweighted_fit`]: scaled columns, their scales, the coefficients
/// on them, the final weights and the fitted AVAR.
struct Reweighted {
    cols: Vec<Vec<f64>>,
    scale: Vec<f64>,
    c: Vec<f64>,
    weights: Vec<f64>,
    fitted: Vec<f64>,
}

/// [`JointFit`] of `fit` (the [`reweighted_fit`] of these τ and EDFs): its coefficients with
/// their sandwich covariance (doc of [`reweighted_fit`]).
fn joint_fit(taus: &[f64], edf: &[f64], fit: Reweighted) -> JointFit {
    let n = taus.len();
    let Reweighted {
        cols,
        scale,
        c,
        weights,
        fitted,
    } = fit;
    let active: Vec<usize> = (0..5).filter(|&i| c[i] > 0.0).collect();
    let p = active.len();
    // G = (AᵀWA)⁻¹AᵀW; (AᵀWA)⁻¹ column by column (it is symmetric, so the columns serve
    // as rows). A singular information matrix leaves a zero column: no interval then.
    let info: Vec<Vec<f64>> = active
        .iter()
        .map(|&i| {
            active
                .iter()
                .map(|&j| (0..n).map(|t| weights[t] * cols[i][t] * cols[j][t]).sum())
                .collect()
        })
        .collect();
    let inv: Vec<Vec<f64>> = (0..p)
        .map(|k| {
            let a = info
                .iter()
                .enumerate()
                .map(|(r, row)| {
                    let mut row = row.clone();
                    row.push(if r == k { 1.0 } else { 0.0 });
                    row
                })
                .collect();
            solve(a).unwrap_or_else(|| vec![0.0; p])
        })
        .collect();
    let g: Vec<Vec<f64>> = (0..p)
        .map(|r| {
            (0..n)
                .map(|t| (0..p).map(|s| inv[r][s] * cols[active[s]][t]).sum::<f64>() * weights[t])
                .collect()
        })
        .collect();
    let sd: Vec<f64> = (0..n).map(|t| fitted[t] * (2.0 / edf[t]).sqrt()).collect();
    // Share of each term in the fitted AVAR at every τ.
    let share: Vec<[f64; 5]> = (0..n)
        .map(|t| {
            let mut sh = [0.0; 5];
            for (i, v) in sh.iter_mut().enumerate() {
                *v = c[i] * cols[i][t] / fitted[t].max(f64::MIN_POSITIVE);
            }
            sh
        })
        .collect();
    let mut cov = [[0.0; 5]; 5];
    for j in 0..n {
        for k in j..n {
            let steps = ((taus[k] / taus[j]).log2().abs() * 32.0).round() as i64;
            // Mixed noise: the terms' correlations weighted by √(share_j·share_k), so a
            // pure term gets its own and a crossover a blend of both.
            let (mut num, mut den) = (0.0, 0.0);
            for (i, (sj, sk)) in share[j].iter().zip(&share[k]).enumerate() {
                let w = (sj * sk).sqrt();
                if w > 0.0 {
                    let beta = psd_exponent(i);
                    let r = memoised_avar_correlation(beta, steps);
                    num += w * r;
                    den += w;
                }
            }
            let rho = if den > 0.0 { num / den } else { 0.0 };
            // j ≠ k stands for both (j, k) and (k, j).
            let sigma = rho * sd[j] * sd[k] * if j == k { 1.0 } else { 2.0 };
            for r in 0..p {
                for s in 0..p {
                    let term = 0.5 * (g[r][j] * g[s][k] + g[r][k] * g[s][j]);
                    cov[active[r]][active[s]] += term * sigma * scale[active[r]] * scale[active[s]];
                }
            }
        }
    }
    let mut coef = [0.0; 5];
    for i in 0..5 {
        coef[i] = c[i] * scale[i];
    }
    JointFit { coef, cov, fitted }
}

/// Longest run of consecutive indices where `share ≥ DOMINANCE`, as a half-open range.
fn dominant_run(share: &[f64]) -> std::ops::Range<usize> {
    let (mut best, mut start) = (0..0, None::<usize>);
    for t in 0..=share.len() {
        let inside = share.get(t).is_some_and(|&s| s >= DOMINANCE);
        match (inside, start) {
            (true, None) => start = Some(t),
            (false, Some(s)) => {
                if t - s > best.len() {
                    best = s..t;
                }
                start = None;
            }
            _ => {}
        }
    }
    best
}

/// §2.13 fixed-slope read-out of `term` over `range`: σ of the term alone (AVAR minus the
/// other fitted terms; points where that is not positive are skipped), fitted by
/// `log10 σ = log10 c + s·log10 τ` with each τ weighted by its EDF (Var(log σ̂) ≈ 1/(2·EDF)).
/// Returns the coefficient, the number of points used and the τ of the smallest σ.
fn fixed_slope(
    term: IeeeTerm,
    pts: &[&AllanPoint],
    other: impl Fn(usize) -> f64,
    range: std::ops::Range<usize>,
) -> Option<(f64, usize, f64)> {
    let mut logs = Vec::new();
    let mut min_sigma = (f64::INFINITY, pts[range.start].tau);
    for t in range {
        let own = pts[t].avar - other(t);
        if own <= 0.0 {
            continue;
        }
        logs.push((
            own.sqrt().log10() - term.slope() * pts[t].tau.log10(),
            pts[t].edf,
        ));
        if pts[t].adev < min_sigma.0 {
            min_sigma = (pts[t].adev, pts[t].tau);
        }
    }
    if logs.len() < 2 {
        return None;
    }
    let wsum: f64 = logs.iter().map(|l| l.1).sum();
    let c = 10f64.powf(logs.iter().map(|l| l.0 * l.1).sum::<f64>() / wsum);
    Some((c * term.factor(), logs.len(), min_sigma.1))
}

/// A leading point is attenuated when it lies this many of its standard errors below the
/// joint fit: no non-negative five-term curve goes below the white-noise line at short τ, so
/// such a point is the signature of a low-pass stage in the sensor (anti-alias filter,
/// internal averaging), not noise.
pub const ATTENUATION_Z: f64 = 3.0;

/// Fewest points the joint fit keeps when it drops attenuated ones.
const MIN_FIT_POINTS: usize = 6;

/// The joint fit on `pts` after dropping, from the shortest τ on, the points a low-pass stage
/// attenuated ([`ATTENUATION_Z`] standard errors `fit·√(2/EDF)` below the refitted curve, one
/// at a time): weighted by their large EDFs, they would otherwise pull N down to a
/// compromise between the filtered and the white part (ADIS16405 gyro_x: 0.0372 against the
/// 0.0405–0.0413 plateau of σ(τ)·√τ from 0.16 s to 10 s when the first 4 octaves are kept,
/// 0.0403 without them; a white noise through a 4-tap average is read as a bias
/// instability with no N at all). A warning names the dropped range and the largest
/// shortfall.
fn without_attenuated_start<'a>(
    mut pts: Vec<&'a AllanPoint>,
    warnings: &mut Vec<String>,
) -> (Vec<&'a AllanPoint>, JointFit) {
    let mut dropped: Vec<(f64, f64)> = Vec::new();
    loop {
        let taus: Vec<f64> = pts.iter().map(|p| p.tau).collect();
        let avar: Vec<f64> = pts.iter().map(|p| p.avar).collect();
        let edf: Vec<f64> = pts.iter().map(|p| p.edf).collect();
        // Only the fitted curve decides a drop; the covariance is computed once, at the end.
        let fit = reweighted_fit(&taus, &avar, &edf);
        let sd = fit.fitted[0] * (2.0 / edf[0]).sqrt();
        if pts.len() > MIN_FIT_POINTS && avar[0] < fit.fitted[0] - ATTENUATION_Z * sd {
            dropped.push((taus[0], 1.0 - avar[0] / fit.fitted[0]));
            pts.remove(0);
            continue;
        }
        if let (Some(first), Some(last)) = (dropped.first(), dropped.last()) {
            let worst = dropped.iter().map(|d| d.1).fold(0.0, f64::max);
            warnings.push(format!(
                "τ = {:.3e}–{:.3e} s lie below every five-term curve (by up to {:.0} % in AVAR): the signature of a low-pass stage in the sensor (anti-alias filter or internal averaging); the read-out starts at τ = {:.3e} s",
                first.0,
                last.0,
                100.0 * worst,
                pts[0].tau
            ));
        }
        return (pts, joint_fit(&taus, &edf, fit));
    }
}

/// IEEE 952 read-out from Allan-variance points (overlapping AVAR of rate data, τ in s,
/// with the EDF of each point); intervals at [`DEFAULT_CI_LEVEL`].
///
/// 0. Leading τ that a low-pass stage attenuated below every five-term curve are dropped
///    (with a warning; `without_attenuated_start`).
/// 1. Joint fit: the five-term model is fitted to the AVAR by non-negative weighted least
///    squares, reweighted until the weights `EDF/(2·fit²)` (the inverse variance of each
///    AVAR estimate) agree with the fit. A term's coefficient (e.g. K²) has the standard
///    error `sd` from the sandwich covariance of the fit, with the AVAR estimates' covariance
///    across τ from Isserlis' theorem for the power-law noises of the terms, blended by
///    their shares of the fit at the two τ;
///    its interval is the chi-square interval with Satterthwaite's `ν = 2·(K²/sd)²` degrees
///    of freedom, square-rooted.
/// 2. A term is reported only if it is at least [`DETECTION_Z`] standard errors above zero
///    and carries at least [`DOMINANCE`] of the fitted AVAR over two or more consecutive τ
///    (its `tau_range`); otherwise it is `None` with a warning.
/// 3. The §2.13 fixed-slope read-out over that range is kept beside it
///    ([`IeeeValue::fixed_slope`]).
pub fn identify(points: &[AllanPoint]) -> IeeeCoefficients {
    let mut out = IeeeCoefficients::default();
    let pts: Vec<&AllanPoint> = points
        .iter()
        .filter(|p| p.avar.is_finite() && p.avar > 0.0 && p.edf.is_finite() && p.edf > 0.0)
        .collect();
    if pts.len() < 3 {
        out.warnings.push(format!(
            "only {} usable τ points; no IEEE read-out",
            pts.len()
        ));
        return out;
    }
    let (pts, fit) = without_attenuated_start(pts, &mut out.warnings);
    let taus: Vec<f64> = pts.iter().map(|p| p.tau).collect();
    let contribution = |i: usize, t: usize| fit.coef[i] * IeeeTerm::ALL[i].basis(taus[t]);

    for (i, term) in IeeeTerm::ALL.into_iter().enumerate() {
        let name = term.letter();
        let (c, sd) = (fit.coef[i], fit.cov[i][i].max(0.0).sqrt());
        if c <= 0.0 {
            out.warnings.push(format!(
                "{name}: the record does not show this term (the five-term fit does not need it)"
            ));
            continue;
        }
        if c < DETECTION_Z * sd {
            out.warnings.push(format!(
                "{name}: not significant in the five-term fit ({name}² = {c:.3e} ± {sd:.3e}, below {DETECTION_Z} standard errors); not read out"
            ));
            continue;
        }
        let share: Vec<f64> = (0..taus.len())
            .map(|t| contribution(i, t) / fit.fitted[t])
            .collect();
        let range = dominant_run(&share);
        if range.len() < 2 {
            let (tmax, smax) = share
                .iter()
                .enumerate()
                .fold((0, 0.0), |a, (t, &s)| if s > a.1 { (t, s) } else { a });
            out.warnings.push(format!(
                "{name}: present in the fit but never dominant (largest share {:.0} % at τ = {:.3e} s); not read out",
                100.0 * smax,
                taus[tmax]
            ));
            continue;
        }
        let other = |t: usize| fit.fitted[t] - contribution(i, t);
        let slope = fixed_slope(term, &pts, other, range.clone());
        let value = c.sqrt();
        // Satterthwaite: c·ν/χ²_ν with ν = 2c²/sd²; sd = 0 (exact data) gives a point.
        let interval = if sd > 0.0 {
            chi_square_interval(c, 2.0 * (c / sd).powi(2), DEFAULT_CI_LEVEL)
                .map(|(lo, hi)| (lo.sqrt(), hi.sqrt()))
                .unwrap_or((value, value))
        } else {
            (value, value)
        };
        let tau_read = term
            .classical_tau()
            .or(slope.map(|s| s.2))
            .unwrap_or(taus[range.start]);
        if slope.is_none() {
            out.warnings.push(format!(
                "{name}: too few τ left after removing the other terms for the fixed-slope read-out"
            ));
        }
        *out.slot(term) = Some(IeeeValue {
            value,
            interval,
            tau_range: (taus[range.start], taus[range.end - 1]),
            tau_read,
            n_points: range.len(),
            fixed_slope: slope.map(|s| s.0),
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn avar_correlation_decays_and_is_widest_for_random_walk() {
        for beta in [0, -1, -2] {
            let rho: Vec<f64> = [0.0, 0.25, 1.0, 3.0, 6.0]
                .iter()
                .map(|&o| avar_correlation(beta, o))
                .collect();
            eprintln!("β = {beta}: ρ at 0, ¼, 1, 3, 6 octaves = {rho:.3?}");
            assert_eq!(rho[0], 1.0);
            assert!(rho.windows(2).all(|w| w[1] < w[0] && w[1] > 0.0), "{rho:?}");
            // A quarter octave apart the estimates are nearly the same number.
            assert!(rho[1] > 0.9);
        }
        // RW: every τ sees the same low frequencies (the reason for the sandwich covariance).
        assert!(avar_correlation(-2, 3.0) > avar_correlation(0, 3.0));
    }
}
