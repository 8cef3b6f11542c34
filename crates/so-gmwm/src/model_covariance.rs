//! Model-implied covariance V(θ) of the Haar WV estimator ν̂ (docs/theory.md §4.6, §5.2), exact in
//! finite samples for a Gaussian model, with the quantization noise's fourth cumulant.
//!
//! ```text
//! Cov(ν̂²_j, ν̂²_k) = (1/(M_j·M_k))·Σ_τ c_jk(τ)·[2·γ_jk(τ)² + 4·μ_j·μ_k·γ_jk(τ)] + κ-term(QN)
//! γ_jk(τ) = Cov(W̃_{j,t}, W̃_{k,t−τ}) = −(1/(8·m_j·m_k))·Σ_{a,b=0}^{2} c_a·c_b·V(|τ − a·m_j + b·m_k|)
//! ```
//!
//! * c_jk(τ) counts the boundary-free pairs (t, s = t − τ), t ∈ [L_j, N], s ∈ [L_k, N];
//!   M_j = N − L_j + 1, m_j = 2^(j−1), L_j = 2·m_j (§0.3).
//! * The Haar coefficient is a second difference of the partial sums C_t = Σ_{i≤t} x_i,
//!   W̃_{j,t} = (C_t − 2·C_{t−m} + C_{t−2m})/(2m), c = (1, −2, 1); since Σ c_a = 0 only the
//!   variogram of C enters: V(n) = Var(C_{t} − C_{t−n}) = Σ_{|k|<n}(n − |k|)·γ(k) for a stationary
//!   component, −γ²·(n³ − n)/6 for RW (its generalized covariance: the RW's Haar coefficients
//!   are stationary although the RW is not; this gives ν²_RW = γ²(2m² + 1)/(12m), §2.3).
//! * A drift ω gives the deterministic coefficient mean μ_j = ω·m_j/2 (ν²_DR = μ_j², §2.4), hence
//!   E\[W²_a W²_b\] − E\[W²_a\]E\[W²_b\] = 2γ_ab² + 4μ_aμ_bγ_ab for Gaussian noise.
//! * QN's angle error e is uniform (§2.2), excess kurtosis −6/5: κ₄ = −(6/5)·q2². Its Haar
//!   coefficient is (e_t − 2e_{t−m} + e_{t−2m})/(2m), so the cumulant adds
//!   κ₄/(M_j M_k)·Σ_i a_j(i)·a_k(i), a_j(i) = Σ_t d_{j,t−i}² (weights (1, 4, 1)/(4m_j²)).
//!
//! This is the large-sample PW00 §8.3 covariance (2/M)∫|H_j|²|H_k|²S² df without its
//! large-M approximation, which fails at the coarse levels where M_j is comparable to the
//! filter width (M_J = 1 for J = log2 N): there ν̂_J is a single squared coefficient with
//! variance 2ν⁴, not (2/M)Σγ².
//!
//! Cost: one variogram table out to twice the longest support among the stationary components
//! (the record only for a component that reaches beyond it), linear beyond, the RW in closed
//! form; then for each pair j ≤ k a sum over the lags where γ_jk ≠ 0, |τ| < L_j + L_k plus the
//! decay length of the slowest AR/GM component (where |γ(k)| falls below 1e−9·γ(0)). Of that
//! range only the ≤ 11 critical lags' neighbourhoods are not polynomials: within the reach of
//! the short-memory components they are summed lag by lag, within a slow exponential's reach
//! in pieces of a 32-node rule (module `node_rule`), and every stretch beyond from 8 nodes;
//! O(1) nodes per pair for a slow exponential, whatever its decay length, and never an N × J
//! matrix. Per-sample units.

use nalgebra::DMatrix;
use so_core::{Model, Process};

use crate::error::{GmwmError, Result};
use crate::node_rule::{NodeRule, piece_log2, sum_in_pieces};

/// Nodes of a polynomial stretch's rule (exact for degree ≤ 7).
const NODES: usize = 8;

/// |γ(k)| below this fraction of γ(0) ends an AR/GM component's support (γ² below 1e−18).
const DECAY: f64 = 1e-9;

/// Lags summed one by one on each side of a critical lag beyond the reach of the components
/// that are tabulated lag by lag (none when every component is a polynomial or a slow
/// exponential there).
const WINDOW: i64 = 64;

/// A single exponential (AR1 with φ > 0, GM) reaching further than this many lags is slow: near
/// the critical lags it is summed in pieces ([`crate::node_rule::sum_in_pieces`]) instead of lag
/// by lag.
const SLOW_REACH: usize = 1024;

/// Reusable buffers of [`ModelCovariance::covariance_into`] (the variogram table).
#[derive(Debug, Clone, Default)]
pub struct ModelCovariance {
    variogram: Variogram,
}

/// V(x) of the noise components: a table of the stationary ones, WN and QN out to where every
/// stationary autocovariance has decayed (twice its support plus a window, or the record),
/// linear beyond it, and the RW's −γ²(x³ − x)/6 in closed form. A slow exponential's support
/// ends far inside a long record, so the table is short (≈ 4·10⁴ values for φ = 0.999, not N).
#[derive(Debug, Clone, Default)]
struct Variogram {
    table: Vec<f64>,
    /// V(x + 1) − V(x) of the tabulated part beyond the table.
    slope: f64,
    /// γ² of the random walks.
    rw: f64,
}

impl Variogram {
    /// The whole table, nothing beyond it (the tests' reference).
    #[cfg(test)]
    fn full(table: Vec<f64>) -> Self {
        Variogram {
            table,
            slope: 0.0,
            rw: 0.0,
        }
    }

    #[inline]
    fn at(&self, x: usize) -> f64 {
        let last = self.table.len() - 1;
        let tabulated = match self.table.get(x) {
            Some(&v) => v,
            None => self.table[last] + (x - last) as f64 * self.slope,
        };
        if self.rw == 0.0 {
            return tabulated;
        }
        let k = x as f64;
        tabulated - self.rw * (k * k * k - k) / 6.0
    }
}

/// A region around every critical lag and how it is summed.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Zone {
    /// Half-width: lags within it of a critical lag.
    half: i64,
    /// log2 of the piece length, `None` for lag by lag.
    piece_log2: Option<u32>,
}

/// What the pair sums need besides the variogram.
#[derive(Debug, Clone)]
struct Terms {
    /// Extra lags beyond the filters' overlap where γ_jk ≠ 0.
    reach: usize,
    /// Nested zones, innermost (lag by lag, around the kinks of the tabulated components) first,
    /// then one per slow exponential (fastest first) where its exponential part is not yet a
    /// polynomial to 1e−9; beyond the last one every stretch is a polynomial.
    zones: Vec<Zone>,
    /// Drift slope ω (per sample), 0 without DR.
    omega: f64,
    /// κ₄ of the QN angle error (≤ 0), 0 without QN.
    kappa4: f64,
}

impl ModelCovariance {
    /// Empty buffers.
    pub fn new() -> Self {
        Self::default()
    }

    /// V(θ) of `model` for `n` samples at `levels` levels, row-major J × J into `out`.
    ///
    /// # Errors
    /// [`GmwmError::InvalidSetting`] for `levels` outside 1..=floor(log2 n) or a wrong `out`
    /// length; [`GmwmError::UnsupportedComponent`] for RC, RR, SIN, BI, ARMA(p, q);
    /// [`GmwmError::Core`] for an invalid Δt.
    pub fn covariance_into(
        &mut self,
        model: &Model,
        n: usize,
        levels: usize,
        dt: f64,
        out: &mut [f64],
    ) -> Result<()> {
        if n < 2 || levels == 0 || levels > n.ilog2() as usize {
            return Err(GmwmError::InvalidSetting {
                name: "levels",
                value: levels as f64,
                reason: "the model covariance needs 1 <= J <= floor(log2 N) levels and N >= 2",
            });
        }
        if out.len() != levels * levels {
            return Err(GmwmError::InvalidSetting {
                name: "out.len()",
                value: out.len() as f64,
                reason: "the covariance output must hold J² entries",
            });
        }
        let terms = self.fill_variogram(model, n, dt)?;
        for a in 0..levels {
            for b in a..levels {
                let value = self.pair(n, a + 1, b + 1, &terms);
                out[a * levels + b] = value;
                out[b * levels + a] = value;
            }
        }
        Ok(())
    }

    /// Calls `f(j, k, c_jk(τ), γ_jk(τ))` for every pair of levels 1 ≤ j ≤ k ≤ `levels` and every
    /// lag τ of the pair where γ_jk can be non-zero (the filters' overlap widened by the
    /// correlation reach), lag by lag: O(J·N) in all. For functions of γ that are not
    /// polynomials (the robust estimator's covariance, [`crate::robust_covariance`]).
    ///
    /// # Errors
    /// As [`ModelCovariance::covariance_into`]; [`GmwmError::UnsupportedComponent`] for DR
    /// (its coefficient mean is not part of γ).
    pub(crate) fn for_each_lag(
        &mut self,
        model: &Model,
        n: usize,
        levels: usize,
        dt: f64,
        mut f: impl FnMut(usize, usize, f64, f64),
    ) -> Result<()> {
        let terms = self.fill_variogram(model, n, dt)?;
        if terms.omega != 0.0 {
            return Err(GmwmError::UnsupportedComponent {
                component: "DR",
                reason: "the robust wavelet variance of a drifting series is not its wavelet variance",
            });
        }
        for j in 1..=levels {
            for k in j..=levels {
                let (sums, low, high, _) = lag_sums(&self.variogram, n, j, k, terms.reach as i64);
                for tau in low..=high {
                    let (count, gamma) = sums.count_and_gamma(tau);
                    f(j, k, count, gamma);
                }
            }
        }
        Ok(())
    }

    /// The variogram table V(0..=n) of the noise components, and the other terms.
    ///
    /// Only γ_jk enters the covariance, a fourth difference of V that annihilates every
    /// polynomial of degree ≤ 2 (Σ c_a = 0, Σ a·c_a = 0). A slow exponential whose support
    /// reaches the record's length (close to a random constant over it) is tabulated as
    /// V(n) − γ(0)·n² = 2γ(0)·Σ_{i<n}(n − i)(φ^i − 1): a sum of terms of one sign, where V itself
    /// would be a small difference of values near γ(0)·n² (a GM of β = 1e−12, σ² = 1.5e7
    /// summed from V gave V_11 × 10⁵).
    fn fill_variogram(&mut self, model: &Model, n: usize, dt: f64) -> Result<Terms> {
        let mut terms = Terms {
            reach: 0,
            zones: Vec::new(),
            omega: 0.0,
            kappa4: 0.0,
        };
        let mut stationary = Vec::new();
        for c in model.components() {
            match c {
                Process::WhiteNoise(_) | Process::QuantizationNoise(_) | Process::RandomWalk(_) => {
                }
                Process::Drift(p) => terms.omega += p.omega(),
                Process::RandomConstant(_)
                | Process::RandomRamp(_)
                | Process::Sinusoid(_)
                | Process::BiasInstability(_)
                | Process::Arma(_) => {
                    return Err(GmwmError::UnsupportedComponent {
                        component: c.name(),
                        reason: "its wavelet-variance covariance is not modelled",
                    });
                }
                other => stationary.push((other, Autocovariance::of(other, n, dt)?)),
            }
        }
        let length = stationary
            .iter()
            .map(|(_, g)| match g.support() {
                s if s >= n => n,
                s => 2 * (s + 1 + WINDOW as usize),
            })
            .fold(2, usize::max)
            .min(n);
        let variogram = &mut self.variogram;
        let v = &mut variogram.table;
        v.clear();
        v.resize(length + 1, 0.0);
        variogram.slope = 0.0;
        variogram.rw = 0.0;
        for c in model.components() {
            match c {
                Process::WhiteNoise(p) => {
                    let s2 = p.sigma2();
                    v.iter_mut()
                        .enumerate()
                        .for_each(|(k, o)| *o += s2 * k as f64);
                    variogram.slope += s2;
                }
                Process::QuantizationNoise(p) => {
                    // x = e_t − e_{t−1}: a sum of n ≥ 1 consecutive values is e_t − e_{t−n}.
                    // V is constant for n ≥ 1: its only kink, at 0, is a critical lag.
                    v.iter_mut().skip(1).for_each(|o| *o += 2.0 * p.q2());
                    terms.reach = terms.reach.max(1);
                    terms.kappa4 += -1.2 * p.q2() * p.q2();
                }
                Process::RandomWalk(p) => variogram.rw += p.gamma2(),
                _ => {}
            }
        }
        // The reach of the components tabulated lag by lag, and the slow exponentials
        // (rate, reach).
        let mut tabulated_reach = 0;
        let mut slow = Vec::new();
        for (process, gamma) in &stationary {
            let support = gamma.support();
            terms.reach = terms.reach.max(support + 1);
            let mut shifted = false;
            match slow_exponential_rate(process, dt) {
                Some(rate) if support + 1 > SLOW_REACH => {
                    slow.push((rate, support + 1));
                    shifted = support >= n;
                }
                _ => tabulated_reach = tabulated_reach.max(support + 1),
            }
            variogram.slope += gamma.add_variogram(v, shifted);
        }
        terms.zones = zones(tabulated_reach, &mut slow);
        Ok(terms)
    }

    /// Cov(ν̂²_j, ν̂²_k), j ≤ k (1-based levels).
    ///
    /// Away from the critical lags (a variogram argument τ + b·m_k − a·m_j crossing 0, or a kink
    /// of c(τ)) by more than the correlation reach, every V term is one polynomial of degree ≤ 3
    /// (WN linear, QN constant, RW cubic, AR/GM linear up to φ^n below 1e−9), so c·γ² is a
    /// polynomial of degree ≤ 7 and its sum over such a stretch is exact from 8 nodes. Around
    /// the ≤ 11 critical lags the tabulated components' reach is summed lag by lag and a slow
    /// exponential's reach in pieces short against its decay length ([`piece_log2`]): O(reach)
    /// per pair for the first, O(1) for the second, never O(N).
    fn pair(&self, n: usize, j: usize, k: usize, terms: &Terms) -> f64 {
        let (sums, low, high, critical) = lag_sums(&self.variogram, n, j, k, terms.reach as i64);
        let (mut squares, mut linear) = (0.0, 0.0);
        for (a, b, zone) in zoned_stretches(low, high, &critical, &terms.zones) {
            let (s2, s1) = match zone.map(|z| (z, terms.zones[z].piece_log2)) {
                Some((_, Some(log2))) => sum_in_pieces(a, b, log2, |tau| sums.at(tau)),
                Some((_, None)) => sums.direct(a, b),
                None => sums.polynomial(a, b),
            };
            squares += s2;
            linear += s1;
        }
        finish_pair(n, j, k, terms, squares, linear)
    }
}

/// A stationary component's autocovariance where it matters, and its support (the last lag
/// with |γ(k)| above [`DECAY`]·γ(0)). A geometric one (AR1, GM, ARMA11) is kept as its
/// recurrence and walked lag by lag over the record, never stored; the others are computed on
/// doubling lengths out to L ≥ 2·(support + 1 + [`WINDOW`]) (or the record), beyond which the
/// variogram is linear to the rounding of its values (the tail there is below DECAY² of γ(0)).
enum Autocovariance {
    Geometric {
        form: so_core::GeometricAutocovariance,
        support: usize,
    },
    Table {
        gamma: Vec<f64>,
        support: usize,
    },
}

impl Autocovariance {
    fn of(process: &Process, n: usize, dt: f64) -> Result<Self> {
        if let Some(form) = process.geometric_autocovariance(dt)? {
            // |γ(k)| decreases from k = 1: the support ends at the first lag at or below DECAY.
            let floor = DECAY * form.gamma0.abs();
            let support = form
                .iter()
                .take(n + 1)
                .skip(1)
                .position(|g| g.abs() <= floor)
                .unwrap_or(n);
            return Ok(Self::Geometric { form, support });
        }
        let mut len = 1024usize.min(n);
        loop {
            let gamma = process.autocovariances(len, dt)?;
            let g0 = gamma[0].abs();
            let support = gamma
                .iter()
                .rposition(|g| g.abs() > DECAY * g0)
                .unwrap_or(0);
            let enough = 2 * (support + 1 + WINDOW as usize);
            if len >= n || len >= enough {
                return Ok(Self::Table { gamma, support });
            }
            len = enough.max(2 * len).min(n);
        }
    }

    fn support(&self) -> usize {
        match self {
            Self::Geometric { support, .. } | Self::Table { support, .. } => *support,
        }
    }

    /// V(k) += Σ_{|i|<k}(k − |i|)·γ(i), k = 1..=n, as V(k) = V(k−1) + γ(0) + 2·Σ_{i=1}^{k−1} γ(i):
    /// only additions of the (mostly positive) autocovariances, no cancellation for φ → 1.
    /// With `shifted`, V(k) − γ(0)·k² = 2γ(0)·Σ_{i=1}^{k−1}(k − i)(ρ(i) − 1), ρ = γ/γ(0) (see
    /// [`ModelCovariance::fill_variogram`]): increments of one sign.
    /// Returns V(L + 1) − V(L) at the table's end L (the slope beyond it).
    fn add_variogram(&self, v: &mut [f64], shifted: bool) -> f64 {
        match self {
            Self::Geometric { form, .. } => cumulate(v, form.iter(), shifted),
            Self::Table { gamma, .. } => cumulate(
                v,
                gamma.iter().copied().chain(std::iter::repeat(0.0)),
                shifted,
            ),
        }
    }
}

/// The two cumulative sums of [`Autocovariance::add_variogram`] over the lags γ(0), γ(1), …;
/// the last increment.
fn cumulate(v: &mut [f64], mut lags: impl Iterator<Item = f64>, shifted: bool) -> f64 {
    let g0 = lags.next().unwrap_or(0.0);
    let offset = if shifted { g0 } else { 0.0 };
    let mut partial = g0 - offset;
    let mut total = 0.0;
    for (o, g) in v.iter_mut().skip(1).zip(lags) {
        total += partial;
        *o += total;
        partial += 2.0 * (g - offset);
    }
    partial
}

/// The zones around the critical lags: lag by lag within `tabulated_reach` (+ [`WINDOW`]), then
/// for each slow exponential (rate, reach), fastest first, pieces of [`piece_log2`] out to its
/// reach (+ WINDOW) where that reach is beyond the zones inside.
fn zones(tabulated_reach: usize, slow: &mut [(f64, usize)]) -> Vec<Zone> {
    let half = if tabulated_reach > 0 {
        tabulated_reach as i64 + WINDOW
    } else {
        0
    };
    let mut zones = vec![Zone {
        half,
        piece_log2: None,
    }];
    slow.sort_by(|a, b| b.0.total_cmp(&a.0));
    for &(rate, reach) in slow.iter() {
        let half = reach as i64 + WINDOW;
        if half <= zones.last().map_or(0, |z| z.half) {
            continue;
        }
        zones.push(Zone {
            half,
            piece_log2: piece_log2(rate),
        });
    }
    zones
}

/// [low, high] cut at every zone boundary around the critical lags: (first, last, zone index)
/// with `None` beyond every zone; neighbours of one zone are merged (no critical lag lies
/// inside a stretch: each is in the innermost zone, which is summed lag by lag).
fn zoned_stretches(
    low: i64,
    high: i64,
    critical: &[i64],
    zones: &[Zone],
) -> Vec<(i64, i64, Option<usize>)> {
    let mut cuts = vec![low, high + 1];
    for &c in critical {
        for z in zones {
            for cut in [c - z.half, c + z.half + 1] {
                if cut > low && cut <= high {
                    cuts.push(cut);
                }
            }
        }
    }
    cuts.sort_unstable();
    cuts.dedup();
    let zone_of = |tau: i64| {
        zones
            .iter()
            .position(|z| critical.iter().any(|&c| (tau - c).abs() <= z.half))
    };
    let mut out: Vec<(i64, i64, Option<usize>)> = Vec::new();
    for w in cuts.windows(2) {
        let (a, b) = (w[0], w[1] - 1);
        let zone = zone_of(a);
        match out.last_mut() {
            Some(last) if last.2 == zone && last.1 + 1 == a => last.1 = b,
            _ => out.push((a, b, zone)),
        }
    }
    out
}

/// −ln φ of a component whose autocovariance is one decaying exponential σ²φ^|k|, φ ∈ (0, 1)
/// (AR1 with φ > 0, GM): between its kinks its part of the variogram is A·n + B·φ^n, smooth.
fn slow_exponential_rate(process: &Process, dt: f64) -> Option<f64> {
    let phi = match process {
        Process::Ar1(p) => p.phi(),
        Process::GaussMarkov(p) => (-p.beta() * dt).exp(),
        _ => return None,
    };
    (phi > 0.0 && phi < 1.0).then(|| -phi.ln())
}

/// V(θ) as a J × J matrix (allocating convenience of [`ModelCovariance::covariance_into`]).
///
/// # Errors
/// As [`ModelCovariance::covariance_into`].
pub fn model_wv_covariance(
    model: &Model,
    n: usize,
    levels: usize,
    dt: f64,
) -> Result<DMatrix<f64>> {
    let mut out = vec![0.0; levels * levels];
    ModelCovariance::new().covariance_into(model, n, levels, dt, &mut out)?;
    Ok(DMatrix::from_row_slice(levels, levels, &out))
}

/// Length of [a1, b1] ∩ [a2, b2] (integers).
fn overlap(a1: i64, b1: i64, a2: i64, b2: i64) -> f64 {
    (b1.min(b2) - a1.max(a2) + 1).max(0) as f64
}

/// The lag sums of one pair of levels: S₂ = Σ c(τ)·γ(τ)², S₁ = Σ c(τ)·γ(τ).
struct LagSums<'a> {
    v: &'a Variogram,
    n: i64,
    lj: i64,
    lk: i64,
    /// τ-offsets b·m_k − a·m_j of the nine variogram terms, with c_a·c_b.
    offsets: [(i64, f64); 9],
    norm: f64,
}

impl LagSums<'_> {
    /// (c(τ), γ_jk(τ)) at an integer lag inside the pair's range.
    fn count_and_gamma(&self, tau: i64) -> (f64, f64) {
        let count = (self.n.min(self.n + tau) - self.lj.max(self.lk + tau) + 1) as f64;
        let mut g = 0.0;
        for &(d, w) in &self.offsets {
            g += w * self.v.at((tau + d).unsigned_abs() as usize);
        }
        (count, self.norm * g)
    }

    /// (c(τ)·γ², c(τ)·γ) at an integer lag inside the pair's range.
    fn at(&self, tau: i64) -> (f64, f64) {
        let (count, g) = self.count_and_gamma(tau);
        (count * g * g, count * g)
    }

    fn direct(&self, low: i64, high: i64) -> (f64, f64) {
        (low..=high).fold((0.0, 0.0), |(s2, s1), tau| {
            let (a, b) = self.at(tau);
            (s2 + a, s1 + b)
        })
    }

    /// Σ_{τ=low}^{high} of a polynomial of degree ≤ 7, exactly, from 8 integer nodes
    /// ([`NodeRule`]); lag by lag when the stretch is too short for distinct nodes.
    fn polynomial(&self, low: i64, high: i64) -> (f64, f64) {
        let len = high - low + 1;
        if len <= 4 * NODES as i64 {
            return self.direct(low, high);
        }
        match NodeRule::<NODES>::new(len) {
            Some(rule) => rule.sum(low, |tau| self.at(tau)),
            None => self.direct(low, high),
        }
    }
}

/// The summand of pair (j, k), its lag range and its critical lags.
fn lag_sums(
    v: &Variogram,
    n: usize,
    j: usize,
    k: usize,
    reach: i64,
) -> (LagSums<'_>, i64, i64, Vec<i64>) {
    let (mj, mk) = (1i64 << (j - 1), 1i64 << (k - 1));
    let (lj, lk, ni) = (2 * mj, 2 * mk, n as i64);
    // W̃_{j,t} uses x_{t−L_j+1..t}; with W̃_{k,s}, s = t − τ, the windows overlap for
    // −(L_k − 1) ≤ τ ≤ L_j − 1, widened by the correlation reach; and the pair must exist.
    let low = (lj - ni).max(-(lk - 1) - reach);
    let high = (ni - lk).min(lj - 1 + reach);
    let c = [1.0, -2.0, 1.0];
    let mut offsets = [(0i64, 0.0); 9];
    let mut critical = vec![0, lj - lk];
    for a in 0..3 {
        for b in 0..3 {
            let d = b as i64 * mk - a as i64 * mj;
            offsets[3 * a + b] = (d, c[a] * c[b]);
            critical.push(-d);
        }
    }
    let sums = LagSums {
        v,
        n: ni,
        lj,
        lk,
        offsets,
        norm: -1.0 / (8.0 * mj as f64 * mk as f64),
    };
    (sums, low, high, critical)
}

/// Cov(ν̂²_j, ν̂²_k) from the lag sums, the drift term and the QN cumulant.
fn finish_pair(n: usize, j: usize, k: usize, terms: &Terms, squares: f64, linear: f64) -> f64 {
    let (mj, mk) = (1i64 << (j - 1), 1i64 << (k - 1));
    let (lj, lk, ni) = (2 * mj, 2 * mk, n as i64);
    let (count_j, count_k) = ((ni - lj + 1) as f64, (ni - lk + 1) as f64);
    let (mu_j, mu_k) = (terms.omega * mj as f64 / 2.0, terms.omega * mk as f64 / 2.0);
    let mut cov = 2.0 * squares + 4.0 * mu_j * mu_k * linear;
    if terms.kappa4 != 0.0 {
        // a_j(i) = Σ_{o ∈ {0, m, 2m}} w_o·1[i + o ∈ [L_j, N]], i the index of e.
        let w = |o: usize, m: f64| [1.0, 4.0, 1.0][o] / (4.0 * m * m);
        let mut sum = 0.0;
        for a in 0..3 {
            for b in 0..3 {
                let (oa, ob) = (a as i64 * mj, b as i64 * mk);
                sum +=
                    w(a, mj as f64) * w(b, mk as f64) * overlap(lj - oa, ni - oa, lk - ob, ni - ob);
            }
        }
        cov += terms.kappa4 * sum;
    }
    cov / (count_j * count_k)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Haar filter matrix of level j: rows t = L_j..N (0-based t − 1), columns x_1..x_N.
    fn haar(n: usize, j: usize) -> DMatrix<f64> {
        let m = 1usize << (j - 1);
        let rows = n - 2 * m + 1;
        DMatrix::from_fn(rows, n, |r, col| {
            let t = r + 2 * m - 1; // 0-based index of x_t
            if col > t || t - col >= 2 * m {
                0.0
            } else if t - col < m {
                1.0 / (2.0 * m as f64)
            } else {
                -1.0 / (2.0 * m as f64)
            }
        })
    }

    /// Brute force: ν̂_j = x'A_j x, Cov = 2 tr(A_j Σ A_k Σ) + 4 μ'A_j Σ A_k μ, plus the QN
    /// cumulant Σ_i κ₄ (D'A_jD)_ii (D'A_kD)_ii with x = D e.
    fn brute(
        sigma: &DMatrix<f64>,
        mean: &DVector,
        qn: Option<f64>,
        n: usize,
        j: usize,
        k: usize,
    ) -> f64 {
        let a = |l: usize| {
            let h = haar(n, l);
            h.transpose() * &h / h.nrows() as f64
        };
        let (aj, ak) = (a(j), a(k));
        let mut cov = 2.0 * (&aj * sigma * &ak * sigma).trace()
            + 4.0 * (mean.transpose() * &aj * sigma * &ak * mean)[(0, 0)];
        if let Some(q2) = qn {
            // x_t = e_t − e_{t−1}, e_0..e_N.
            let d = DMatrix::from_fn(n, n + 1, |t, i| {
                if i == t + 1 {
                    1.0
                } else if i == t {
                    -1.0
                } else {
                    0.0
                }
            });
            let (bj, bk) = (d.transpose() * aj * &d, d.transpose() * ak * &d);
            cov += -1.2 * q2 * q2 * (0..=n).map(|i| bj[(i, i)] * bk[(i, i)]).sum::<f64>();
        }
        cov
    }

    type DVector = nalgebra::DVector<f64>;

    /// The variogram of `model` as the plain cumulative sum of all N autocovariances (the
    /// definition, no truncation): the reference of the fast paths. With `shift`, every GM is
    /// tabulated as V − γ(0)·n² (the same γ_jk), from γ(k) − γ(0).
    fn plain_variogram(model: &Model, n: usize, dt: f64, shift: bool) -> Vec<f64> {
        let mut v = vec![0.0; n + 1];
        for c in model.components() {
            let gamma = match c {
                Process::RandomWalk(p) => {
                    let g2 = p.gamma2();
                    v.iter_mut().enumerate().for_each(|(k, o)| {
                        let k = k as f64;
                        *o -= g2 * (k * k * k - k) / 6.0;
                    });
                    continue;
                }
                Process::Drift(_) => continue,
                stationary => stationary.autocovariances(n, dt).unwrap(),
            };
            let g0 = if shift && matches!(c, Process::GaussMarkov(_)) {
                gamma[0]
            } else {
                0.0
            };
            let (mut partial, mut total) = (gamma[0] - g0, 0.0);
            for k in 1..=n {
                total += partial;
                v[k] += total;
                partial += 2.0 * (gamma[k] - g0);
            }
        }
        v
    }

    /// Every entry of V from `model`'s zones and pieces against the sum over every lag of
    /// every pair from the plain variogram, relative to the diagonals (a cross term far below
    /// them keeps the rounding of the variogram's large values).
    fn worst_against_every_lag(
        model: &Model,
        n: usize,
        levels: usize,
        dt: f64,
        shift: bool,
    ) -> f64 {
        let mut fast = vec![0.0; levels * levels];
        let mut cov = ModelCovariance::new();
        cov.covariance_into(model, n, levels, dt, &mut fast)
            .unwrap();
        let terms = cov.fill_variogram(model, n, dt).unwrap();
        let plain = Variogram::full(plain_variogram(model, n, dt, shift));
        let exact = |j: usize, k: usize| {
            let (sums, low, high, _) = lag_sums(&plain, n, j, k, n as i64);
            let all = sums.direct(low, high);
            finish_pair(n, j, k, &terms, all.0, all.1)
        };
        let diagonal: Vec<f64> = (1..=levels).map(|j| exact(j, j)).collect();
        let mut worst = 0.0f64;
        for a in 0..levels {
            for b in a..levels {
                let reference = exact(a + 1, b + 1);
                let scale = (diagonal[a] * diagonal[b]).sqrt();
                worst = worst.max((fast[a * levels + b] - reference).abs() / scale);
            }
        }
        worst
    }

    #[test]
    fn slow_exponentials_in_pieces_equal_the_lag_by_lag_sums() {
        // A GM just above SLOW_REACH, an AR1 of φ = 0.999 (reach ≈ 2·10⁴), a GM of reach
        // ≈ N/2 and a fast GM, with WN, RW and QN: V from the zones (lag by lag near the
        // kinks, 32-node pieces, 8-node polynomial stretches) against every lag of every pair
        // of the untruncated variogram, within 1e−10 of the diagonals (the pieces' bound is
        // 1e−15 per piece, the truncation at 1e−9·γ(0) enters squared).
        let model: Model =
            "WN(1)+RW(1e-6)+QN(0.1)+GM(2e-2,0.3)+AR1(0.999,1e-4)+GM(6e-4,2)+GM(0.3,0.5)"
                .parse()
                .unwrap();
        let (n, levels) = (1usize << 16, 16);
        let mut cov = ModelCovariance::new();
        let terms = cov.fill_variogram(&model, n, 1.0).unwrap();
        assert_eq!(terms.zones.len(), 4, "{:?}", terms.zones);
        assert!(terms.zones[1..].iter().all(|z| z.piece_log2.is_some()));
        let worst = worst_against_every_lag(&model, n, levels, 1.0, false);
        assert!(worst < 1e-10, "worst relative difference {worst:e}");
    }

    #[test]
    fn gauss_markovs_beyond_the_record_in_pieces_equal_the_lag_by_lag_sums() {
        // Supports of 8·N and 4000·N (β·Δt = 4e−5, 8e−8), with WN and RW: the shifted table
        // summed in zones and pieces against every lag of every pair of the shifted plain
        // table (the shift itself is checked against the quadratic form below). Variances
        // keep |V(N)| near 10⁸, so that both sums' rounding (≈ 1e−16·V(N) per value) stays
        // far below the tolerance.
        let model: Model = "WN(1)+RW(1e-7)+GM(4e-5,0.03)+GM(8e-8,10)".parse().unwrap();
        let worst = worst_against_every_lag(&model, 1 << 16, 16, 1.0, true);
        assert!(worst < 1e-10, "worst relative difference {worst:e}");
    }

    #[test]
    fn a_gauss_markov_beyond_the_record_matches_the_quadratic_form() {
        // A GM of β·Δt = 1e−6 and σ² = 1e4 over N = 256 samples: close to a random constant,
        // its Haar coefficients 10⁴ × smaller than the WN's at level 1. The quadratic form
        // takes Σ_GM − σ²·11ᵀ, which the Haar filters annihilate exactly, from expm1; the
        // variogram V itself would give the GM's part as a difference of values ≈ σ²·n².
        let (n, levels, beta, s2) = (256, 8, 1e-6f64, 1e4);
        let model: Model = format!("WN(1)+RW(1e-5)+GM({beta},{s2})").parse().unwrap();
        let sigma = DMatrix::from_fn(n, n, |a, b| {
            let (t, s) = (a + 1, b + 1);
            let lag = t.abs_diff(s) as f64;
            let wn = if a == b { 1.0 } else { 0.0 };
            wn + 1e-5 * t.min(s) as f64 + s2 * (-beta * lag).exp_m1()
        });
        let v = model_wv_covariance(&model, n, levels, 1.0).unwrap();
        for j in 1..=levels {
            for k in j..=levels {
                let expected = brute(&sigma, &DVector::zeros(n), None, n, j, k);
                let scale = (v[(j - 1, j - 1)] * v[(k - 1, k - 1)]).sqrt();
                let got = v[(j - 1, k - 1)];
                assert!(
                    (got - expected).abs() <= 1e-10 * scale,
                    "({j}, {k}): {got} vs brute force {expected}"
                );
            }
        }
    }

    #[test]
    fn matches_the_brute_force_quadratic_form_covariance() {
        let n = 37;
        let levels = 5;
        let (s2, q2, g2, omega) = (1.0, 0.3, 0.02, 0.05);
        let (phi, gm_s2) = (0.8f64, 0.7);
        let model: Model = format!("WN({s2})+QN({q2})+RW({g2})+DR({omega})+AR1({phi},{gm_s2})")
            .parse()
            .unwrap();
        let stationary = gm_s2 / (1.0 - phi * phi);
        let sigma = DMatrix::from_fn(n, n, |a, b| {
            let (t, s) = (a + 1, b + 1);
            let lag = t.abs_diff(s);
            let mut v = g2 * t.min(s) as f64 + stationary * phi.powi(lag as i32);
            v += match lag {
                0 => s2 + 2.0 * q2,
                1 => -q2,
                _ => 0.0,
            };
            v
        });
        let mean = DVector::from_fn(n, |t, _| omega * (t + 1) as f64);
        let v = model_wv_covariance(&model, n, levels, 1.0).unwrap();
        for j in 1..=levels {
            for k in 1..=levels {
                let expected = brute(&sigma, &mean, Some(q2), n, j, k);
                let got = v[(j - 1, k - 1)];
                assert!(
                    (got - expected).abs() <= 1e-10 * expected.abs().max(v[(j - 1, j - 1)]),
                    "({j}, {k}): {got} vs brute force {expected}"
                );
            }
        }
    }

    #[test]
    fn truncated_gauss_markov_support_matches_the_brute_force() {
        // β·Δt = 1.2: γ falls below 1e−9·γ(0) after 18 lags, far inside N = 120.
        let dt = 0.5;
        let model: Model = "GM(2.4,1.5)+WN(0.2)".parse().unwrap();
        let phi = (-2.4f64 * dt).exp();
        let n = 120;
        let sigma = DMatrix::from_fn(n, n, |a, b| {
            let lag = a.abs_diff(b) as i32;
            1.5 * phi.powi(lag) + if lag == 0 { 0.2 } else { 0.0 }
        });
        let mean = DVector::zeros(n);
        let v = model_wv_covariance(&model, n, 6, dt).unwrap();
        for (j, k) in [(1, 1), (2, 5), (4, 4), (3, 6), (6, 6)] {
            let expected = brute(&sigma, &mean, None, n, j, k);
            let got = v[(j - 1, k - 1)];
            assert!(
                (got - expected).abs() <= 1e-9 * expected.abs(),
                "({j}, {k}): {got} vs brute force {expected}"
            );
        }
    }

    #[test]
    fn polynomial_stretches_sum_as_the_lag_by_lag_sum() {
        // N = 20000, 14 levels: stretches up to 10⁴ lags summed from 8 nodes each.
        let model: Model = "QN(0.1)+WN(1)+RW(1e-4)+GM(0.05,2)".parse().unwrap();
        let worst = worst_against_every_lag(&model, 20_000, 14, 1.0, false);
        assert!(worst < 1e-9, "worst relative difference {worst:e}");
    }

    #[test]
    fn single_coefficient_level_is_chi_square_one() {
        // N = 2^J: M_J = 1, ν̂_J = W̃² with Var = 2ν⁴ (WN: ν_J = σ²/2^J).
        let model: Model = "WN(2)".parse().unwrap();
        let v = model_wv_covariance(&model, 64, 6, 1.0).unwrap();
        let nu = 2.0 / 64.0;
        assert!((v[(5, 5)] - 2.0 * nu * nu).abs() < 1e-15);
    }

    #[test]
    fn rejects_bad_sizes_and_invisible_components() {
        let wn: Model = "WN(1)".parse().unwrap();
        assert!(model_wv_covariance(&wn, 64, 7, 1.0).is_err());
        assert!(model_wv_covariance(&wn, 64, 0, 1.0).is_err());
        let rc: Model = "WN(1)+RC(1)".parse().unwrap();
        assert!(matches!(
            model_wv_covariance(&rc, 64, 3, 1.0),
            Err(GmwmError::UnsupportedComponent { .. })
        ));
    }
}
