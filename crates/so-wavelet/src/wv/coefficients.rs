//! Boundary-free Haar MODWT coefficients, one level at a time (docs/theory.md §4.6).
//!
//! W̃_{j,t} = ½·(x̄_t(m_j) − x̄_{t−m_j}(m_j)), t = 2^j..N (1-based), M_j = N − 2^j + 1 values,
//! built with the moving-average pyramid V_{j,t} = ½(V_{j−1,t} + V_{j−1,t−m_j}),
//! W̃_{j,t} = ½(V_{j−1,t} − V_{j−1,t−m_j}). The robust estimators and the Gaussian interval
//! need the coefficients themselves; only one level (plus one length-N work buffer) is in
//! memory at any time, never N × J.
//!
//! Decimated ([`for_each_level_decimated`]): a level-j coefficient averages 2^j samples, so
//! neighbouring coefficients are strongly correlated (the level is oversampled 2^j-fold) and
//! a subsample of every s-th of them, s = 2^j/k, carries nearly all of its information with
//! k coefficients per filter width. The pyramid then runs on the subsampled grid: V_j at
//! every s-th time needs V_{j−1} at every s-th time and at lag m_j, a multiple of s (k ≥ 2),
//! so the subsampled coefficients are the exact ones, and the levels beyond 2^j = k cost a
//! geometric series (≈ 2k·N/2^j values in all) instead of N each.

use super::pyramid::check_levels;
use crate::WaveletError;

/// Calls `f(j, coefficients)` for j = 1..=`levels` with the M_j boundary-free level-j
/// coefficients of `x` (the constant offset of `x` is removed first; it cancels in W̃).
///
/// # Errors
/// [`WaveletError::TooShort`] (N < 4), [`WaveletError::TooManyLevels`] (2^J > N),
/// [`WaveletError::NonFinite`], or the first error returned by `f`.
pub fn for_each_level<F>(x: &[f64], levels: usize, mut f: F) -> Result<(), WaveletError>
where
    F: FnMut(usize, &[f64]) -> Result<(), WaveletError>,
{
    for_each_level_decimated(x, levels, usize::MAX, |j, _, w| f(j, w))
}

/// Calls `f(j, s_j, coefficients)` for j = 1..=`levels` with every s_j-th of the M_j
/// boundary-free level-j coefficients of `x`, from the first (ceil(M_j/s_j) values),
/// s_j = max(1, 2^j/`per_width`): `per_width` (a power of two ≥ 2) coefficients per filter
/// width (module doc). The values are those of [`for_each_level`] at the kept times.
///
/// # Errors
/// As [`for_each_level`].
pub(crate) fn for_each_level_decimated<F>(
    x: &[f64],
    levels: usize,
    per_width: usize,
    mut f: F,
) -> Result<(), WaveletError>
where
    F: FnMut(usize, usize, &[f64]) -> Result<(), WaveletError>,
{
    debug_assert!(
        per_width >= 2,
        "the lag m_j must be a multiple of the stride"
    );
    check_levels(x.len(), levels, levels)?;
    super::check_finite(x)?;
    let shift = x[0];
    // v holds V_{j−1} at every `grid`-th of its valid times (0-based t ≥ 2^(j−1) − 1).
    // Huge pages: fresh 4 KiB pages of the two length-N buffers cost ~3 µs each to fault in.
    let mut v = crate::allan::phase::huge_buffer(x.len());
    v.extend(x.iter().map(|&s| s - shift));
    let mut w = crate::allan::phase::zeroed_buffer(v.len());
    let mut grid = 1;
    for j in 1..=levels {
        let stride = ((1usize << j) / per_width).max(1);
        if stride > grid {
            let ratio = stride / grid;
            let kept = v.len().div_ceil(ratio);
            for i in 0..kept {
                v[i] = v[i * ratio];
            }
            v.truncate(kept);
            grid = stride;
        }
        let lag = (1usize << (j - 1)) / grid;
        let count = v.len() - lag;
        // In place: V_j[i] overwrites V_{j−1}[i] only after the last read of it (i < i + lag).
        for i in 0..count {
            let (a, b) = (v[i + lag], v[i]);
            w[i] = 0.5 * (a - b);
            v[i] = 0.5 * (a + b);
        }
        f(j, grid, &w[..count])?;
        v.truncate(count);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_decimated_levels_are_the_full_levels_subsampled() {
        let x: Vec<f64> = (0..5000u64)
            .map(|k| ((k * 2_654_435_761) % 10_007) as f64 / 10_007.0 + 1e-4 * k as f64)
            .collect();
        let mut full = Vec::new();
        for_each_level(&x, 10, |_, w| {
            full.push(w.to_vec());
            Ok(())
        })
        .unwrap();
        for per_width in [2, 4, 16] {
            for_each_level_decimated(&x, 10, per_width, |j, stride, w| {
                assert_eq!(stride, ((1 << j) / per_width).max(1));
                let expected: Vec<f64> = full[j - 1].iter().step_by(stride).copied().collect();
                assert_eq!(w.len(), expected.len(), "j {j}");
                for (a, b) in w.iter().zip(&expected) {
                    // The same sums in the same order: bit-identical.
                    assert_eq!(a, b, "j {j}, per width {per_width}");
                }
                Ok(())
            })
            .unwrap();
        }
    }
}
