//! Isolated-spike removal before the robust WV's levels j ≥ 2 (docs/theory.md §4.8).
//!
//! Why: an M-estimator of scale rejects a coefficient only beyond c·σ_j. A spike of size s at
//! one sample enters the 2^j level-j coefficients whose window covers it with weight
//! ±1/(2m_j), i.e. at s/(2m_j) against a white-noise coefficient sd σ/sqrt(2m_j): a 10σ spike
//! is 7.1 coefficient sd at level 1, 5.0 at level 2, 3.5 at level 3, 2.5 at level 4, so from
//! level 3 on no estimator of reasonable efficiency can tell it from the noise, and the
//! spikes' share of the level-j coefficients grows as 2^j·rate. Measured (R = 24, 1 % spikes of
//! 10σ on WN(1)+RW(1e-4), N = 2^15): the plain robust WV gave WN σ² +9 % and RW γ² +182 %,
//! the classical WN σ² +102 %.
//!
//! Rule: with σ̂_1 the MAD scale of the level-1 coefficients w_i = (x_{i+1} − x_i)/2, a
//! sample u (0 < u < N − 1) is a spike when its two level-1 coefficients w_{u−1} and w_u both
//! exceed 3.5·σ̂_1 in magnitude with opposite signs (a spike raises one and lowers the other by
//! s/2; a step moves only one, and is left alone), and a run u..u + k − 1 of k ≤ 3 samples is
//! when w_{u−1} and w_{u+k−1} are (adjacent spikes of one sign leave small coefficients between
//! two large ones); then again with σ̂_1 from the coefficients that touch no flagged sample
//! (see [`despike`]). Runs of flagged samples are replaced by the straight line between their
//! unflagged neighbours. Each level is estimated from its original coefficients whose window
//! holds no flagged sample while at least half of them are left (dropping selects on the
//! spikes' positions, not on the noise), from the interpolated series beyond (at 5 % spikes
//! from level 4 on, at 1 % from level 7), less the interpolation's own bias
//! ([`Despiked::imputation_excess`]): an interpolated sample is correlated with its
//! neighbours, which lowers a level-1 coefficient's variance fourfold and raises a coarse
//! window sum's by 1.5 samples' worth of white noise. Uncorrected that was +1.5·p of the
//! white noise's share at every coarse level (+7.5 % at 5 % spikes) and, on QN(0.1)+WN(1)+RW(1e-4)
//! with 5 % spikes, WN σ² +8.7 %, QN q2 −35 %, RW γ² +21 % (the fit moved variance from the
//! fine levels' QN to WN); corrected, with the two passes and runs of three, −0.4 %, +3.9 %,
//! +4.0 % (R = 200, tests/robust_monte_carlo.rs in so-gmwm). On clean Gaussian data a flag
//! needs two coefficients beyond 3.5σ with opposite signs (≈ 7e−6 per sample), so the
//! estimator and its covariance (`influence`) are practically unchanged.
//!
//! Why interpolate and correct rather than drop: at 5 % spikes a window of 2^j samples is
//! spike-free with probability 0.95^(2^j), 0.04 at j = 6 and 1e−6 at j = 8, so the levels that
//! carry a random walk or a bias instability would have no coefficients left.

use crate::allan::phase::huge_buffer;

/// Threshold in units of σ̂_1. A false flag needs two level-1 coefficients beyond it with
/// opposite signs; for white noise (lag-1 correlation −½) that is ≈ 7e−6 per sample at 3.5,
/// while a 10σ spike (7.1 coefficient sd) is flagged with probability ≈ 0.998 even with σ̂_1
/// inflated 13 % by 5 % spikes. At the M-estimator's c ≈ 5, 14 % of those spikes were missed
/// and leaked into the coarse levels (RW γ² +197 % at 5 % spikes on WN(1)+RW(1e-4)).
const THRESHOLD: f64 = 3.5;

/// Longest run of consecutive spike samples recognised (adjacent spikes of one sign leave small
/// coefficients between two large ones). Three, not two: at 5 % spikes three in a row of one
/// sign occur at ≈ p³/4 = 3e−5 per sample with (3s)² = 900σ² each: with runs of two at most the
/// mean square of white noise's levels 4–9 exceeded ν_j + e_j by 1.5–2 points more than with
/// three (2^18 samples, 8 records); four in a row of one sign (p⁴/8) add ≈ 0.1 %. A run of three needs w_{u−1} and w_{u+2}, which are independent for
/// white noise: a false flag has probability ≈ 2·P(Z > 3.5)² = 1e−7 per sample.
const MAX_RUN: usize = 3;

/// 1/Φ⁻¹(3/4): MAD/this estimates a Gaussian sd.
const MAD_TO_SD: f64 = 1.482_602_218_505_602;

/// 1.4826·median of `magnitudes` (absolute values, collected into `buffer`, reused: each
/// fresh buffer of N values cost its page faults): a Gaussian sd that resists up to half of
/// them contaminated; 0 for none.
fn mad_sd(buffer: &mut Vec<f64>, magnitudes: impl Iterator<Item = f64>) -> f64 {
    buffer.clear();
    buffer.extend(magnitudes);
    if buffer.is_empty() {
        return 0.0;
    }
    let middle = buffer.len() / 2;
    let (_, median, _) = buffer.select_nth_unstable_by(middle, f64::total_cmp);
    MAD_TO_SD * *median
}

/// The samples of the record whose level-1 coefficients are `w` (N − 1 of them) that the
/// rule of the module doc flags at `threshold`; `None` when none is (or the threshold is not
/// a positive number).
fn flag(w: &[f64], threshold: f64) -> Option<Vec<bool>> {
    if threshold.is_nan() || threshold <= 0.0 {
        return None;
    }
    let n = w.len() + 1;
    let big = |i: usize| w[i].abs() > threshold;
    let mut flagged = vec![false; n];
    // A run u..u+k−1 is a spike when the coefficient entering it (w_{u−1}) and the one leaving
    // it (w_{u+k−1}) are both large with opposite signs.
    for k in 1..=MAX_RUN {
        for u in 1..n.saturating_sub(k) {
            let (enter, leave) = (u - 1, u + k - 1);
            if big(enter) && big(leave) && w[enter].signum() != w[leave].signum() {
                flagged[u..u + k].iter_mut().for_each(|f| *f = true);
            }
        }
    }
    flagged.contains(&true).then_some(flagged)
}

/// The spikes of one record and the series with them interpolated.
pub(crate) struct Despiked {
    /// The series with each run of flagged samples replaced by a straight line.
    pub series: Vec<f64>,
    /// The runs of flagged samples, `start..end` (anchors `start − 1` and `end` unflagged).
    runs: Vec<(usize, usize)>,
    /// σ̂²_w = E[d_u²]/1.5, d_u = x_u − (x_{u−1} + x_{u+1})/2 over the unflagged triples (MAD
    /// scale): the per-sample white level that prices an interpolated sample (see
    /// [`Despiked::imputation_excess`]).
    white_variance: f64,
}

/// Flags the spikes of `x` (see the module doc) from its level-1 coefficients `w`
/// (w_i = (x_{i+1} − x_i)/2) with threshold 3.5·σ̂_1, σ̂_1 = 1.4826·median|w| (the MAD
/// resists up to half the coefficients contaminated; the M-scale's own root can be the
/// contaminated one: at 5 % spikes of 10σ the reference biweight returned the classical
/// value), then again with σ̂_1 from the coefficients that touch no flagged sample. Why the
/// second pass: 5 % spikes hit 10 % of the level-1 coefficients and raise the MAD 13.5 %,
/// and a spike missed leaks its full s² into every level from 4 on (the M-estimator cannot
/// see it there); on QN(0.1)+WN(1), whose level-1 sd is 0.81 against WN's 0.71, the inflated
/// threshold misses ≈ 2.5 % of the 10σ spikes by the Gaussian tail (the uninflated one ≈ 0.7 %),
/// and the robust
/// ν̂_j were +8 to +13 % high at j = 6..9 with one pass, +2 to +5 % with two (2^18 samples,
/// 8 records, both before runs of three were recognised). A lower threshold in the second pass
/// (3.0) did not help: next to a spike its large coefficient pairs with a noise coefficient
/// beyond 3σ̂_1 at ≈ 1e−3 per chance, the run then ends at an extreme anchor, and the
/// interpolation spreads that extreme over the run (the mean square of white noise's levels
/// 4–9 then exceeded ν_j + e_j by 1.5–2.3 %, at 3.5 by 0.3–1.0 %). `None` when no sample is flagged.
pub(crate) fn despike(x: &[f64], w: &[f64]) -> Option<Despiked> {
    if x.len() < 3 {
        return None;
    }
    let mut buffer = huge_buffer(x.len());
    let first = flag(
        w,
        THRESHOLD * mad_sd(&mut buffer, w.iter().map(|v| v.abs())),
    )?;
    let untouched = w
        .iter()
        .enumerate()
        .filter(|&(i, _)| !(first[i] || first[i + 1]))
        .map(|(_, v)| v.abs());
    let mut flagged = flag(w, THRESHOLD * mad_sd(&mut buffer, untouched)).unwrap_or_default();
    flagged.resize(x.len(), false);
    flagged.iter_mut().zip(&first).for_each(|(f, &g)| *f |= g);
    // Two cores: the interpolation and the white level read the flags and the record only.
    let ((series, runs), white_variance) = rayon::join(
        || interpolate(x, &flagged),
        || {
            let curvature = (1..x.len() - 1)
                .filter(|&u| !(flagged[u - 1] || flagged[u] || flagged[u + 1]))
                .map(|u| (x[u] - 0.5 * (x[u - 1] + x[u + 1])).abs());
            mad_sd(&mut buffer, curvature).powi(2) / 1.5
        },
    );
    Some(Despiked {
        series,
        runs,
        white_variance,
    })
}

/// `x` with each run of `flagged` samples replaced by the straight line between its unflagged
/// neighbours (the first and last samples must be unflagged), and the runs `start..end`.
fn interpolate(x: &[f64], flagged: &[bool]) -> (Vec<f64>, Vec<(usize, usize)>) {
    let mut series = huge_buffer(x.len());
    series.extend_from_slice(x);
    let mut runs = Vec::new();
    let mut u = 1;
    while u + 1 < x.len() {
        if !flagged[u] {
            u += 1;
            continue;
        }
        let start = u;
        while flagged[u] {
            u += 1;
        }
        // Samples start..u are flagged; start − 1 and u are not.
        let (left, right) = (x[start - 1], x[u]);
        for (k, value) in series.iter_mut().enumerate().take(u).skip(start) {
            let l = ramp(k, start, u);
            *value = (1.0 - l) * left + l * right;
        }
        runs.push((start, u));
    }
    (series, runs)
}

impl Despiked {
    /// The level-j coefficients `w` (W̃_{j,t} over samples i..i + 2^j − 1 at index i) whose
    /// window holds no flagged sample, or `None` when fewer than half of them are left.
    #[cfg(test)]
    pub fn clean_coefficients(&self, w: &[f64], j: usize) -> Option<Vec<f64>> {
        let mut kept = Vec::new();
        self.clean_coefficients_into(w, j, &mut kept)
            .then_some(kept)
    }

    /// [`Self::clean_coefficients`] into `kept` (reused across levels: one allocation of M
    /// values per record instead of one per level); false when fewer than half are left.
    ///
    /// A run of flagged samples `start..end` touches the coefficients i ∈ [start + 1 − 2^j,
    /// end − 1]; the stretches between those ranges are copied whole (the runs are few, a
    /// test per coefficient cost a pass over the level).
    pub fn clean_coefficients_into(&self, w: &[f64], j: usize, kept: &mut Vec<f64>) -> bool {
        let width = 1usize << j;
        kept.clear();
        if kept.capacity() < w.len() {
            *kept = huge_buffer(w.len());
        }
        // The first coefficient not yet copied or dropped.
        let mut next = 0;
        for &(start, end) in &self.runs {
            let first_touched = (start + 1).saturating_sub(width);
            if first_touched >= w.len() {
                break;
            }
            if first_touched > next {
                kept.extend_from_slice(&w[next..first_touched]);
            }
            next = next.max(end.min(w.len()));
        }
        if next < w.len() {
            kept.extend_from_slice(&w[next..]);
        }
        2 * kept.len() >= w.len()
    }

    /// The bias E[ν̂'_j] − ν_j of the level-j wavelet variance of the interpolated series
    /// ([`Self::series`], `count` = M_j coefficients), in the data's squared units:
    ///
    /// ```text
    /// e_j = σ̂²_w/(4m²·M_j)·Σ_{k,l} (C_kl − δ_kl)·S_j(k, l),   m = 2^(j−1)
    /// ```
    ///
    /// C = A·Aᵀ is the covariance of the interpolated series x' = A·x for unit white noise (x'_k
    /// = (1 − λ_k)·x_a + λ_k·x_b on a run with anchors a, b, λ_k = (k − a)/(b − a); identity
    /// elsewhere) and S_j(k, l) = Σ_t s_t(k)·s_t(l) sums over the coefficients t the signs ±1
    /// with which samples k and l enter W̃_{j,t} = Σ_i s_t(i)·x_i/(2m). Why: W̃'_{j,t} =
    /// h_tᵀA·x, so for white noise of variance σ² its mean square is σ²·h_tᵀAAᵀh_t exactly;
    /// C − I is non-zero only on a flagged sample's row and column (its anchors, its run, and a
    /// run sharing an anchor), so the sum costs O(flags) per level. A sample interpolated deep
    /// inside a half-window adds (1.5/(4m²))·σ² to each of the 2m coefficients over it (its
    /// neighbours' weights 1.5, its own 0), one at the edge of a window ½ and one at the
    /// middle −½, so for isolated spikes at rate p, e_j/ν_j = 1.5·p·(1 − 2/m): +7.5 % at 5 %,
    /// the bias of the uncorrected estimator. σ̂²_w = E[d²]/1.5 makes the deep-inside term
    /// h²·E[d_u²] (d_u = x_u − (x_{u−1} + x_{u+1})/2), which is the exact excess of any
    /// process whose covariance is short against the distance to the half-window's edges
    /// (white noise, quantisation noise: E[d²] = 1.5σ² + 5q²; a random walk's −γ²/(4m²) per
    /// sample is 6p/m² of its ν_j and neglected); the edge terms are exact for white noise.
    pub fn imputation_excess(&self, j: usize, count: usize) -> f64 {
        let m = 1usize << (j - 1);
        let pair = |k: usize, l: usize| haar_sign_products(k.min(l), k.max(l), m, count);
        let mut total = 0.0;
        for (index, &(start, end)) in self.runs.iter().enumerate() {
            for k in start..end {
                let l = ramp(k, start, end);
                total += -2.0 * l * (1.0 - l) * pair(k, k)
                    + 2.0 * (1.0 - l) * pair(k, start - 1)
                    + 2.0 * l * pair(k, end);
                for k2 in k + 1..end {
                    let l2 = ramp(k2, start, end);
                    total += 2.0 * ((1.0 - l) * (1.0 - l2) + l * l2) * pair(k, k2);
                }
            }
            // A run whose left anchor is this run's right one (one clean sample between).
            if let Some(&(next_start, next_end)) =
                self.runs.get(index + 1).filter(|r| r.0 == end + 1)
            {
                for k in start..end {
                    for k2 in next_start..next_end {
                        total += 2.0
                            * ramp(k, start, end)
                            * (1.0 - ramp(k2, next_start, next_end))
                            * pair(k, k2);
                    }
                }
            }
        }
        self.white_variance * total / (4.0 * (m * m) as f64 * count as f64)
    }
}

/// λ_k of flagged sample k in the run `start..end`: x'_k = (1 − λ_k)·x_{start−1} + λ_k·x_end.
fn ramp(k: usize, start: usize, end: usize) -> f64 {
    (k + 1 - start) as f64 / (end + 1 - start) as f64
}

/// S_j(k, l) = Σ_{t=0}^{count−1} s_t(k)·s_t(l) for k ≤ l: s_t(i) = −1 on the first half
/// t..t + m − 1 of coefficient t's window, +1 on its second half t + m..t + 2m − 1, 0 outside.
/// With i = k − t the position of k in the window and d = l − k: i ∈ [max(0, k − count + 1),
/// min(k, 2m − 1 − d)]; the product is +1 for i < m − d (both in the first half) or i ≥ m
/// (both in the second), −1 for m − d ≤ i < m.
fn haar_sign_products(k: usize, l: usize, m: usize, count: usize) -> f64 {
    let (k, d, m, count) = (k as i64, (l - k) as i64, m as i64, count as i64);
    let (lo, hi) = ((k - count + 1).max(0), k.min(2 * m - 1 - d));
    let overlap = |a: i64, b: i64| (b.min(hi) - a.max(lo) + 1).max(0);
    (overlap(0, m - d - 1) + overlap(m, 2 * m - 1 - d) - overlap(m - d, m - 1)) as f64
}

#[cfg(test)]
mod tests {

    /// The coefficients whose window [i, i + 2^j − 1] holds no flagged sample, one test each.
    fn clean_by_window(flagged: &[bool], w: &[f64], j: usize) -> Vec<f64> {
        let width = 1usize << j;
        w.iter()
            .enumerate()
            .filter(|&(i, _)| !flagged[i..i + width].contains(&true))
            .map(|(_, &v)| v)
            .collect()
    }

    #[test]
    fn clean_coefficients_are_those_whose_window_holds_no_flag() {
        // Runs of one to three flags, isolated, adjacent to each other's windows and near
        // both ends, at every level up to a window longer than the gaps.
        let n = 600;
        let x: Vec<f64> = (0..n).map(|i| ((i * 37 % 101) as f64).sin()).collect();
        let mut flagged = vec![false; n];
        for f in [1usize, 2, 40, 41, 42, 44, 300, 301, 450, 597, 598] {
            flagged[f] = true;
        }
        let (series, runs) = interpolate(&x, &flagged);
        let d = Despiked {
            series,
            runs,
            white_variance: 1.0,
        };
        for j in 1..=7 {
            let width = 1usize << j;
            let w: Vec<f64> = (0..=n - width).map(|i| i as f64).collect();
            let mut kept = Vec::new();
            d.clean_coefficients_into(&w, j, &mut kept);
            assert_eq!(kept, clean_by_window(&flagged, &w, j), "level {j}");
        }
    }
    use super::*;

    fn level1(x: &[f64]) -> Vec<f64> {
        x.windows(2).map(|p| 0.5 * (p[1] - p[0])).collect()
    }

    #[test]
    fn a_spike_is_interpolated_and_a_step_left_alone() {
        let mut x: Vec<f64> = (0..40)
            .map(|k| ((k * 37) % 11) as f64 / 11.0 - 0.5)
            .collect();
        let clean = x.clone();
        x[10] += 20.0;
        x[20] -= 20.0;
        x[21] += 20.0; // two adjacent spikes of opposite signs: one run
        for v in &mut x[30..] {
            *v += 20.0; // a step
        }
        let w = level1(&x);
        let d = despike(&x, &w).unwrap();
        // Samples 10 and 20..22 flagged, in two runs.
        assert_eq!(d.runs, [(10, 11), (20, 22)]);
        let y = &d.series;
        assert!((y[10] - 0.5 * (clean[9] + clean[11])).abs() < 1e-12);
        assert!((y[20] - (clean[19] + (clean[22] - clean[19]) / 3.0)).abs() < 1e-12);
        assert!((y[21] - (clean[19] + 2.0 * (clean[22] - clean[19]) / 3.0)).abs() < 1e-12);
        assert_eq!(&y[25..], &x[25..]);
        // Level 1: coefficients 9, 10 (sample 10) and 19, 20, 21 (samples 20, 21) are dropped;
        // level 2 (width 4): those with a window over 7..10 or 17..21.
        assert_eq!(d.clean_coefficients(&w, 1).unwrap().len(), w.len() - 5);
        let w2: Vec<f64> = (0..x.len() - 3).map(|i| x[i]).collect();
        assert_eq!(
            d.clean_coefficients(&w2, 2).unwrap().len(),
            w2.len() - 4 - 5
        );
        // Every third sample flagged (its runs as `interpolate` finds them).
        let dense_flags: Vec<bool> = (0..x.len())
            .map(|u| u % 3 == 1 && u + 1 < x.len())
            .collect();
        let (dense_series, dense_runs) = interpolate(&x, &dense_flags);
        let dense = Despiked {
            series: dense_series,
            runs: dense_runs,
            white_variance: 0.0,
        };
        assert!(dense.clean_coefficients(&w2, 2).is_none());
        assert!(despike(&clean, &level1(&clean)).is_none());
    }

    /// The excess against its definition, σ̂²_w·mean_t(‖Aᵀh_t‖² − ‖h_t‖²), with A the
    /// interpolation itself (its column u is the interpolated unit vector e_u) and h_t the Haar
    /// filter of every coefficient, for isolated flags deep inside and at every edge of the
    /// windows, at the record's second and second-to-last samples, runs of two and three, and
    /// runs sharing an anchor on one or both sides (the rule rarely leaves such a pattern, the
    /// formula has to price it anyway).
    #[test]
    fn imputation_excess_is_the_white_noise_excess_of_the_interpolated_coefficients() {
        let n = 70;
        let mut flagged = vec![false; n];
        for u in [1, 9, 16, 17, 19, 21, 22, 24, 40, 41, 42, 68] {
            flagged[u] = true;
        }
        let x: Vec<f64> = (0..n).map(|k| ((k * 37) % 11) as f64).collect();
        let (series, runs) = interpolate(&x, &flagged);
        let d = Despiked {
            series,
            runs,
            white_variance: 1.7,
        };
        assert_eq!(d.runs.len(), 8);
        let a: Vec<Vec<f64>> = (0..n)
            .map(|u| {
                let e: Vec<f64> = (0..n).map(|k| f64::from(u8::from(k == u))).collect();
                interpolate(&e, &flagged).0
            })
            .collect(); // a[u][k] = A_{k,u}
        for j in 1..=5 {
            let width = 1usize << j;
            let count = n - width + 1;
            let h = |t: usize, i: usize| match i.checked_sub(t) {
                Some(p) if p < width / 2 => -1.0 / width as f64,
                Some(p) if p < width => 1.0 / width as f64,
                _ => 0.0,
            };
            let mut excess = 0.0;
            for t in 0..count {
                for (u, column) in a.iter().enumerate() {
                    let effective: f64 = (0..n).map(|k| column[k] * h(t, k)).sum();
                    excess += effective * effective - h(t, u) * h(t, u);
                }
            }
            let brute = 1.7 * excess / count as f64;
            let formula = d.imputation_excess(j, count);
            // Negative at j = 1, 2 (3m − 6 < 0 per deep-inside flag: the interpolation smooths).
            assert!(brute.abs() > 1e-3, "j = {j}: {brute}");
            assert!(
                (formula - brute).abs() <= 1e-12 * brute.abs(),
                "j = {j}: {formula} against {brute}"
            );
        }
    }
}
