//! Exact discrete sums Σ_{t=a}^{b} f(t) of long smooth stretches from a few integer nodes: the
//! rules of [`NodeRule`] are exact for polynomials of degree < K, and [`sum_in_pieces`] cuts a
//! stretch into power-of-two pieces short against the decay length of an exponential factor,
//! on which the 32-node rule is exact to rounding. Used by the model covariance V(θ) (lag sums
//! of a pair of levels) and the slope variance of a drift (sums over a record's lags).

use std::sync::OnceLock;

use nalgebra::DMatrix;

/// λ·h of a piece of half-length h for a summand p(t)·e^{−λt} (p a polynomial of degree ≤ 7):
/// the 32-node rule sums it to the degree-24 approximation error of e^{λhs} on [−1, 1], and a
/// squared exponential (rate 2λ) times a linear factor to 2·(λh)³¹/31! ≈ 1e−15, relative. In
/// V(θ) the summand is c·(p + E)², p of degree ≤ 3, c linear, E exponentials of rate ≤ λ: c·p²
/// (degree 7) is exact, c·p·E off by about 2·(λh/2)²⁸/28! ≈ 2e−21, c·E² by 1e−15.
const PIECE_SPAN: f64 = 4.0;

/// Nodes of the piece rule (exact for degree ≤ 31).
const PIECE_NODES: usize = 32;

/// Shortest piece (a power of two) summed by the piece rule; shorter ones term by term.
const MIN_PIECE_LOG2: u32 = 7;

/// log2 of the piece length for an exponential factor of decay rate `rate` (per integer):
/// 2^⌊log2(2·[`PIECE_SPAN`]/rate)⌋; `None` when that is below 2^[`MIN_PIECE_LOG2`].
pub(crate) fn piece_log2(rate: f64) -> Option<u32> {
    let piece = 2.0 * PIECE_SPAN / rate;
    let log2 = if piece >= 2f64.powi(62) {
        62
    } else {
        (piece as u64).max(1).ilog2()
    };
    (log2 >= MIN_PIECE_LOG2).then_some(log2)
}

/// The piece rule of 2^`log2` integers, computed once per length for the process.
fn piece_rule(log2: u32) -> Option<&'static NodeRule<PIECE_NODES>> {
    static RULES: [OnceLock<Option<NodeRule<PIECE_NODES>>>; 63] = [const { OnceLock::new() }; 63];
    RULES[log2 as usize]
        .get_or_init(|| NodeRule::new(1i64 << log2))
        .as_ref()
}

/// Σ_{t=a}^{b} f(t) (two sums at once) in pieces of 2^`log2` integers, the rest in halving
/// powers of two down to 2^[`MIN_PIECE_LOG2`], the last < 2^[`MIN_PIECE_LOG2`] terms one by
/// one; `f` must be smooth on [a, b] (no kink) and `log2` from [`piece_log2`].
pub(crate) fn sum_in_pieces(
    a: i64,
    b: i64,
    log2: u32,
    mut f: impl FnMut(i64) -> (f64, f64),
) -> (f64, f64) {
    let (mut s2, mut s1) = (0.0, 0.0);
    let mut add = |(x, y): (f64, f64)| {
        s2 += x;
        s1 += y;
    };
    let mut start = a;
    let mut size = log2;
    while size >= MIN_PIECE_LOG2 {
        let len = 1i64 << size;
        if b - start + 1 < len {
            size -= 1;
            continue;
        }
        match piece_rule(size) {
            Some(rule) => add(rule.sum(start, &mut f)),
            None => (start..start + len).for_each(|t| add(f(t))),
        }
        start += len;
    }
    (start..=b).for_each(|t| add(f(t)));
    (s2, s1)
}

/// The exact discrete sum Σ_{t=0}^{len−1} f(t) of a polynomial f of degree < K from K integer
/// nodes near the Chebyshev points: the weights solve Σ_i w_i·T_k(s_i) = Σ_t T_k(s_t),
/// k < K, s = (t − h)/h, h = (len − 1)/2 (well conditioned in the Chebyshev basis, unlike the
/// monomials at K = 32), whose right-hand sides are exact from the Euler–Maclaurin formula,
/// which terminates for a polynomial:
///
/// ```text
/// Σ_t T_k(s_t) = h·∫T_k + 1 + Σ_{p≥1} B_2p/(2p)!·h^(1−2p)·2·T_k^(2p−1)(1)   (k even; 0 for k odd)
/// ∫_{−1}^{1} T_k = 2/(1 − k²),   T_k^(r)(1) = Π_{i<r} (k² − i²)/(2i + 1)
/// ```
#[derive(Debug, Clone)]
pub(crate) struct NodeRule<const K: usize> {
    offsets: [i64; K],
    weights: [f64; K],
}

/// B_2p/(2p)!, p = 1..=15 (the Euler–Maclaurin coefficients up to degree 31).
const EULER_MACLAURIN: [f64; 15] = [
    1.0 / 12.0,
    -1.0 / 720.0,
    1.0 / 30_240.0,
    -1.0 / 1_209_600.0,
    1.0 / 47_900_160.0,
    -691.0 / 1_307_674_368_000.0,
    1.0 / 74_724_249_600.0,
    -3617.0 / 10_670_622_842_880_000.0,
    43_867.0 / 5_109_094_217_170_944_000.0,
    -174_611.0 / 802_857_662_698_291_200_000.0,
    77_683.0 / 14_101_100_039_391_805_440_000.0,
    -236_364_091.0 / 1_693_824_136_731_743_669_452_800_000.0,
    657_931.0 / 186_134_520_519_971_831_808_000_000.0,
    -3_392_780_147.0 / 37_893_265_687_455_865_519_472_640_000_000.0,
    1_723_168_255_201.0 / 759_790_291_646_040_068_357_842_010_112_000_000.0,
];

impl<const K: usize> NodeRule<K> {
    /// The rule for `len` lags; `None` if its nodes coincide or the system is singular.
    pub(crate) fn new(len: i64) -> Option<Self> {
        let h = 0.5 * (len - 1) as f64;
        let mut offsets = [0i64; K];
        let mut s = [0.0; K];
        for (i, (o, si)) in offsets.iter_mut().zip(s.iter_mut()).enumerate() {
            let x = -((2 * i + 1) as f64 * std::f64::consts::PI / (2 * K) as f64).cos();
            *o = (h * (1.0 + x)).round() as i64;
            *si = (*o as f64 - h) / h;
        }
        if offsets.windows(2).any(|w| w[0] == w[1]) {
            return None;
        }
        let moments: Vec<f64> = (0..K).map(|k| chebyshev_moment(k, h)).collect();
        let basis = DMatrix::from_fn(K, K, |k, i| chebyshev(k, s[i]));
        let w = basis.lu().solve(&nalgebra::DVector::from_vec(moments))?;
        let mut weights = [0.0; K];
        weights.copy_from_slice(w.as_slice());
        weights
            .iter()
            .all(|w| w.is_finite())
            .then_some(Self { offsets, weights })
    }

    /// Σ_i w_i·f(start + o_i): the sum of `f` over the rule's `len` integers from `start`.
    pub(crate) fn sum(&self, start: i64, mut f: impl FnMut(i64) -> (f64, f64)) -> (f64, f64) {
        self.offsets
            .iter()
            .zip(&self.weights)
            .fold((0.0, 0.0), |(s2, s1), (&o, w)| {
                let (a, b) = f(start + o);
                (s2 + w * a, s1 + w * b)
            })
    }
}

/// T_k(x) by the three-term recurrence.
fn chebyshev(k: usize, x: f64) -> f64 {
    let (mut prev, mut cur) = (1.0, x);
    if k == 0 {
        return 1.0;
    }
    for _ in 1..k {
        (prev, cur) = (cur, 2.0 * x * cur - prev);
    }
    cur
}

/// Σ_{t=0}^{2h} T_k((t − h)/h) by Euler–Maclaurin (see [`NodeRule`]).
fn chebyshev_moment(k: usize, h: f64) -> f64 {
    if k % 2 == 1 {
        return 0.0;
    }
    let k2 = (k * k) as f64;
    let mut sum = h * 2.0 / (1.0 - k2) + 1.0;
    let mut derivative = 1.0;
    let mut order = 0;
    for (p, coefficient) in EULER_MACLAURIN.iter().enumerate() {
        let r = 2 * p + 1;
        if r > k {
            break;
        }
        while order < r {
            derivative *= (k2 - (order * order) as f64) / (2 * order + 1) as f64;
            order += 1;
        }
        sum += coefficient * h.powi(1 - 2 * (p as i32 + 1)) * 2.0 * derivative;
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn node_rules_sum_polynomials_exactly() {
        // Degree 31 with the 32-node rule and degree 7 with the 8-node rule, on lengths from the
        // shortest used to 2²⁰, against the sum over every integer.
        fn check<const K: usize>(len: i64) {
            let rule = NodeRule::<K>::new(len).unwrap();
            let h = 0.5 * (len - 1) as f64;
            for degree in [0, 1, K - 2, K - 1] {
                let f = |t: i64| chebyshev(degree, (t as f64 - h) / h) + 0.5;
                let direct: f64 = (0..len).map(f).sum();
                let nodes: f64 = rule
                    .offsets
                    .iter()
                    .zip(&rule.weights)
                    .map(|(&o, w)| w * f(o))
                    .sum();
                assert!(
                    (nodes - direct).abs() <= 1e-12 * len as f64,
                    "K = {K}, len {len}, degree {degree}: {nodes} vs {direct}"
                );
            }
        }
        for len in [33, 40, 100, 1000, 65_537] {
            check::<8>(len);
        }
        for log2 in [MIN_PIECE_LOG2, 8, 12, 20] {
            check::<PIECE_NODES>(1 << log2);
        }
    }

    #[test]
    fn pieces_sum_an_exponential_polynomial_as_term_by_term() {
        // (t³ + 2)·e^{−λt} over 3·10⁵ integers at λ = 1e−4 (pieces of 2^16 and the halving
        // rest): within 1e−13 of the plain sum, whose own rounding is ≈ 1e−16·√N.
        let (a, b, rate) = (-1000i64, 300_000i64, 1e-4);
        let f = |t: i64| {
            let x = t as f64 * 1e-3;
            ((x * x * x + 2.0) * (-rate * t as f64).exp(), 0.0)
        };
        let log2 = piece_log2(rate).unwrap();
        assert_eq!(log2, 16);
        let pieces = sum_in_pieces(a, b, log2, f).0;
        let direct: f64 = (a..=b).map(|t| f(t).0).sum();
        assert!(
            (pieces - direct).abs() <= 1e-13 * direct.abs(),
            "{pieces} vs {direct}"
        );
    }
}
