//! The lag sum Σ_τ k(ρ̂_τ) of one level's coefficients (module `interval`) by blocked
//! correlation, lag block by lag block until its stop rule ends it (docs/theory.md §4.8).
//!
//! With the coefficients cut into blocks of B (t = b·B + i) and a lag τ = r·B + d (0 ≤ d < B),
//! w_t·w_{t+τ} pairs block b with blocks b + r and b + r + 1, so with A_b the spectrum of block
//! b zero-padded to 2B, and A_{b+r} + (−1)^k·A_{b+r+1} that of the two blocks side by side,
//!
//! ```text
//! Σ_t w_t·w_{t+rB+d} = IDFT_2B[ Σ_b conj(A_b)·(A_{b+r} + (−1)^k·A_{b+r+1}) ](d)
//!                    = IDFT_2B[ X_r + (−1)^k·X_{r+1} ](d),   X_r = Σ_b conj(A_b)·A_{b+r},   0 ≤ d < B
//! ```
//!
//! exactly (the pair spans 2B, so the circular correlation does not wrap). Why: the sum stops
//! a little beyond the filter support 2^(j+1) (1.0–2.3 supports at every level of
//! AR1(0.999)+WN at N = 10⁶), while one FFT over all lags of a level of 10⁶ coefficients has
//! length 2^21, and planning an FFT (its twiddle factors) costs about as much as running it:
//! the levels' two FFTs of 2^20 and 2^21 took 60 % of `so wv --robust`. Here each block is
//! transformed once, each lag block costs one multiply-add per coefficient and one inverse
//! FFT of 2B, and B ≤ [`MAX_BLOCK`] keeps every plan small.

use crate::allan::phase::huge_buffer;
use realfft::num_complex::Complex;
use realfft::{RealFftPlanner, RealToComplex};
use std::ops::Range;

/// Smallest block (shorter FFTs cost more per coefficient than they save).
const MIN_BLOCK: usize = 512;

/// Largest block: the plans of 2B ≤ 2^16 points cost ~1 ms; the coarse levels, whose sums run
/// over most lags, pay instead one multiply-add per coefficient and lag block.
const MAX_BLOCK: usize = 1 << 15;

/// Σ_τ k(ρ̂_τ) under the stop rule of module `interval`, fed ρ̂_1, ρ̂_2, … in order.
pub(crate) struct LagSum<K> {
    k: K,
    sum: f64,
    next: usize,
    significant: f64,
    support: usize,
}

impl<K: Fn(f64) -> f64> LagSum<K> {
    /// The sum over τ = 0 (k(1)) of level `j`'s `count` coefficients.
    pub(crate) fn new(count: usize, j: usize, k: K) -> Self {
        LagSum {
            sum: k(1.0),
            k,
            next: 1,
            significant: 2.0 / (count as f64).sqrt(),
            support: 2usize << j,
        }
    }

    /// Adds 2k(ρ̂_τ) for the lags τ = next, next + 1, … of `rho`; the sum once the rule stops.
    pub(crate) fn feed(&mut self, rho: &[f64]) -> Option<f64> {
        for &r in rho {
            if self.next > self.support && r.abs() < self.significant {
                return Some(self.sum);
            }
            self.sum += 2.0 * (self.k)(r);
            self.next += 1;
        }
        None
    }

    /// The sum so far (every lag fed).
    pub(crate) fn finish(self) -> f64 {
        self.sum
    }
}

/// Products X_r computed per sweep over the blocks after the first (X_0, X_1): the sums of
/// the coarser levels mostly stop by lag block 2.
const BATCH: usize = 4;

/// Reusable plans and buffers of the blocked lag sums.
pub(crate) struct BlockLags {
    planner: RealFftPlanner<f64>,
    input: Vec<f64>,
    /// Block b's spectrum at `b·(B + 1)..(b + 1)·(B + 1)`.
    spectra: Vec<Complex<f64>>,
    cross: Vec<Complex<f64>>,
    products: Vec<Complex<f64>>,
    scratch: Vec<Complex<f64>>,
}

impl BlockLags {
    pub(crate) fn new() -> Self {
        BlockLags {
            planner: RealFftPlanner::new(),
            input: Vec::new(),
            spectra: Vec::new(),
            cross: Vec::new(),
            products: Vec::new(),
            scratch: Vec::new(),
        }
    }

    /// The lag sum of the coefficients `w` of level `j` (`sum` fresh from [`LagSum::new`]),
    /// ρ̂_τ = ŝ_τ/ŝ_0, ŝ_τ = Σ_t w_t·w_{t+τ} (not demeaned); ρ̂ = 0 for an all-zero `w`.
    pub(crate) fn lag_sum<K: Fn(f64) -> f64>(
        &mut self,
        w: &[f64],
        j: usize,
        mut sum: LagSum<K>,
    ) -> f64 {
        let m = w.len();
        let block = (2usize << j)
            .next_power_of_two()
            .clamp(MIN_BLOCK, MAX_BLOCK);
        let (n, bins) = (2 * block, block + 1);
        let forward = self.planner.plan_fft_forward(n);
        let inverse = self.planner.plan_fft_inverse(n);
        let scratch = forward.get_scratch_len().max(inverse.get_scratch_len());
        self.scratch.resize(scratch, Complex::new(0.0, 0.0));
        self.input.resize(n, 0.0);
        let blocks = m.div_ceil(block);
        if self.spectra.capacity() < blocks * bins {
            // Huge pages: 16 MB of fresh 4 KiB pages at 10⁶ coefficients cost ~12 ms to fault in.
            self.spectra = huge_buffer(blocks * bins);
        }
        self.spectra.resize(blocks * bins, Complex::new(0.0, 0.0));
        self.products.clear();
        self.products.resize(BATCH * bins, Complex::new(0.0, 0.0));
        // The transforms, and with them X_0 and X_1 while each block and its predecessor are
        // in cache: both cores, on either half of the blocks (a fixed split: the same sums
        // whatever the scheduling), the pair across the split added after.
        let split = blocks / 2;
        let (low, high) = self.spectra.split_at_mut(split * bins);
        let transform = |spectra: &mut [Complex<f64>], start: usize| {
            transform_blocks(w, start, block, &*forward, spectra)
        };
        let ((low0, low1), (high0, high1)) =
            rayon::join(|| transform(low, 0), || transform(high, split));
        let (x0, x1) = self.products.split_at_mut(bins);
        for (k, x) in x0.iter_mut().enumerate() {
            *x = low0[k] + high0[k];
        }
        for (k, x) in x1[..bins].iter_mut().enumerate() {
            *x = low1[k] + high1[k];
        }
        if split > 0 {
            let (own, next) = self.spectra[(split - 1) * bins..(split + 1) * bins].split_at(bins);
            conj_multiply_add(&mut x1[..bins], own, next);
        }
        let mut s0 = 0.0;
        // X_r = Σ_b conj(A_b)·A_{b+r}: the cross-spectrum of lag block r is X_r + (−1)^k·X_{r+1}.
        // `products` holds X_first..X_{first+held−1}: first X_0, X_1 (the finest levels' sums
        // stop in lag block 0), then BATCH at a time.
        let (mut first, mut held) = (0, 2);
        for r in 0..blocks {
            if r + 1 == first + held {
                // X_r, the batch's last, is the next batch's first.
                self.products.copy_within((held - 1) * bins..held * bins, 0);
                (first, held) = (r, BATCH);
                self.pairs(first, 1..held, blocks, bins);
            }
            let slot = (r - first) * bins;
            let (near, far) = self.products[slot..slot + 2 * bins].split_at(bins);
            self.cross.clear();
            self.cross.extend(
                near.iter().zip(far).enumerate().map(
                    |(k, (x, y))| {
                        if k % 2 == 0 { x + y } else { x - y }
                    },
                ),
            );
            // The DC and Nyquist bins of a real sequence's spectrum are real.
            self.cross[0].im = 0.0;
            self.cross[bins - 1].im = 0.0;
            inverse
                .process_with_scratch(&mut self.cross, &mut self.input, &mut self.scratch)
                .expect("buffer sizes come from the plan");
            if r == 0 {
                s0 = self.input[0];
            }
            let lags = &mut self.input[..block.min(m - r * block)];
            if s0 <= 0.0 {
                lags.fill(0.0);
            } else {
                lags.iter_mut().for_each(|s| *s /= s0);
            }
            let fresh = if r == 0 { &lags[1..] } else { &lags[..] };
            if let Some(total) = sum.feed(fresh) {
                return total;
            }
        }
        sum.finish()
    }

    /// X_{first+s} = Σ_b conj(A_b)·A_{b+first+s} into slot s of `products`, s ∈ `slots`
    /// (0 beyond the last block).
    fn pairs(&mut self, first: usize, slots: Range<usize>, blocks: usize, bins: usize) {
        let from = slots.start;
        let products = &mut self.products[from * bins..slots.end * bins];
        products.fill(Complex::new(0.0, 0.0));
        // Both cores, each on half the bins of every slot.
        let half = bins / 2;
        let (mut low, mut high): (Vec<_>, Vec<_>) = products
            .chunks_exact_mut(bins)
            .map(|slot| slot.split_at_mut(half))
            .unzip();
        let spectra = &self.spectra;
        rayon::join(
            || pair_range(&mut low, spectra, 0..half, first + from, blocks, bins),
            || pair_range(&mut high, spectra, half..bins, first + from, blocks, bins),
        );
    }
}

/// The spectra of the blocks `start`, `start` + 1, … of `w` (blocks of `block`, zero-padded to
/// 2·`block`) into `spectra`, and their parts of X_0 = Σ_b |A_b|² and X_1 = Σ_b conj(A_b)·A_{b+1}
/// (the pairs within them).
fn transform_blocks(
    w: &[f64],
    start: usize,
    block: usize,
    forward: &dyn RealToComplex<f64>,
    spectra: &mut [Complex<f64>],
) -> (Vec<Complex<f64>>, Vec<Complex<f64>>) {
    let bins = block + 1;
    let mut input = vec![0.0; 2 * block];
    let mut scratch = vec![Complex::new(0.0, 0.0); forward.get_scratch_len()];
    let (mut x0, mut x1) = (
        vec![Complex::new(0.0, 0.0); bins],
        vec![Complex::new(0.0, 0.0); bins],
    );
    for (i, b) in (start..).enumerate().take(spectra.len() / bins) {
        let values = &w[b * block..w.len().min((b + 1) * block)];
        input[..values.len()].copy_from_slice(values);
        input[values.len()..].fill(0.0);
        let (done, rest) = spectra.split_at_mut(i * bins);
        let spectrum = &mut rest[..bins];
        forward
            .process_with_scratch(&mut input, spectrum, &mut scratch)
            .expect("buffer sizes come from the plan");
        conj_multiply_add(&mut x0, spectrum, spectrum);
        if i > 0 {
            conj_multiply_add(&mut x1, &done[(i - 1) * bins..], spectrum);
        }
    }
    (x0, x1)
}

/// `slots[s]` += Σ_b conj(A_b)·A_{b+r0+s} over the bins `range` (0 beyond the last block).
/// Block by block, so that the few spectra each block pairs with are read from cache: lag
/// block by lag block, every one of them streamed the level's spectra (16 MB at 10⁶
/// coefficients) through memory again.
fn pair_range(
    slots: &mut [&mut [Complex<f64>]],
    spectra: &[Complex<f64>],
    range: Range<usize>,
    r0: usize,
    blocks: usize,
    bins: usize,
) {
    for b in 0..blocks {
        let own = &spectra[b * bins..][range.clone()];
        for (s, slot) in slots.iter_mut().enumerate() {
            let partner = b + r0 + s;
            if partner >= blocks {
                break;
            }
            conj_multiply_add(slot, own, &spectra[partner * bins..][range.clone()]);
        }
    }
}

/// acc_k += conj(a_k)·c_k.
fn conj_multiply_add(acc: &mut [Complex<f64>], a: &[Complex<f64>], c: &[Complex<f64>]) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2, checked on the line above.
        return unsafe { conj_multiply_add_avx2(acc, a, c) };
    }
    conj_multiply_add_kernel(acc, a, c);
}

#[inline(always)]
fn conj_multiply_add_kernel(acc: &mut [Complex<f64>], a: &[Complex<f64>], c: &[Complex<f64>]) {
    for (s, (x, y)) in acc.iter_mut().zip(a.iter().zip(c)) {
        s.re += x.re * y.re + x.im * y.im;
        s.im += x.re * y.im - x.im * y.re;
    }
}

/// [`conj_multiply_add_kernel`] compiled for AVX2 (the multiply-adds are the cost of the
/// coarse levels' lag blocks; no FMA: the same bits).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn conj_multiply_add_avx2(acc: &mut [Complex<f64>], a: &[Complex<f64>], c: &[Complex<f64>]) {
    conj_multiply_add_kernel(acc, a, c);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The rule over ρ̂ from direct sums at every lag.
    fn direct(w: &[f64], j: usize, k: impl Fn(f64) -> f64) -> f64 {
        let s = |tau: usize| w.iter().zip(&w[tau..]).map(|(a, b)| a * b).sum::<f64>();
        let (s0, mut sum) = (s(0), LagSum::new(w.len(), j, k));
        let rho: Vec<f64> = (1..w.len()).map(|tau| s(tau) / s0).collect();
        sum.feed(&rho).unwrap_or_else(|| sum.finish())
    }

    #[test]
    fn blocked_sums_are_the_direct_ones() {
        // Correlated over ~2000 lags (a moving sum of 2000): at j = 3 the rule runs through
        // four lag blocks of 512, at j = 9 (blocks of 2048) into the second; at j = 12 the
        // block (8192) is longer than the series and the sum runs over every lag.
        let white: Vec<f64> = (0..7000u64)
            .map(|k| ((k * 2_654_435_761) % 10_007) as f64 / 10_007.0 - 0.5)
            .collect();
        let smooth: Vec<f64> = white.windows(2000).map(|v| v.iter().sum::<f64>()).collect();
        let k = |r: f64| r * r + 0.5 * r.powi(4);
        let mut blocks = BlockLags::new();
        for w in [&white, &smooth] {
            for j in [3, 9, 12] {
                let fast = blocks.lag_sum(w, j, LagSum::new(w.len(), j, k));
                let slow = direct(w, j, k);
                assert!(
                    (fast - slow).abs() <= 1e-12 * slow,
                    "j {j}: {fast} vs {slow}"
                );
            }
        }
        let zeros = vec![0.0; 3000];
        // ρ̂ = 0: k(1) plus 2k(0) = 0 up to the support.
        assert_eq!(blocks.lag_sum(&zeros, 4, LagSum::new(3000, 4, k)), 1.5);
    }
}
