//! The biweight scale's mean ψ² at every trial scale from one pass over the coefficients
//! (docs/theory.md §4.8).
//!
//! With q = x² (x the standardised coefficient) and u = q/(s²c²), the summand of the gap is
//! (q/s²)·(1 − u)⁴·1{u ≤ 1}, a polynomial in q of degree 5 below the cut-off:
//!
//! ```text
//! Σ_{q ≤ c²s²} (q/s²)(1 − q/(s²c²))⁴ = Σ_{k=1}^{5} b_k·(s²)^(−k)·c^(−2(k−1))·Σ_{q ≤ c²s²} q^k,
//! b = (1, −4, 6, −4, 1)
//! ```
//!
//! So one pass sorts the values q ≤ 2c² (the largest cut-off of the minimisation over
//! s² ∈ [0, 2]) into [`BUCKETS`] equal-width buckets of q and keeps their power sums Σq^k,
//! accumulated to prefix sums: a trial s² costs the prefix sums of the buckets below its
//! cut-off instead of a pass over all M coefficients (Brent takes 20–30 trials per level).
//! The values of the one bucket that holds the cut-off are left out: there u ≥ 1 − δ,
//! δ = width/(c²s²), so each contributes at most c²·δ⁴ (the summand vanishes to fourth order
//! at the cut-off). At s² ≥ 0.01, δ ≤ 3.1e−3 and the mean is off by at most 2.4e−9 times the
//! share of values in that bucket, against the 1.22e−4 tolerance on s² of the reference's
//! minimiser; near the optimum of Gaussian coefficients (s² ≈ 1) by 2e−17. Whole buckets lie
//! below the cut-off (u ≤ 1), where the expansion loses a few ulps per term.

/// Buckets of q over [0, 2c²].
const BUCKETS: usize = 1 << 16;

/// Below this many coefficients the direct pass per trial is cheaper than the table.
pub(crate) const DIRECT_BELOW: usize = 4 * BUCKETS;

/// Per-bucket prefix power sums of the squares of the standardised coefficients.
pub(crate) struct BiweightSums {
    /// `prefix[b][k − 1]` = Σ q^k over the buckets before b, k = 1..5.
    prefix: Vec<[f64; 5]>,
    width: f64,
    c2: f64,
    count: f64,
}

thread_local! {
    /// One table per thread, reused level after level: a fresh 2.6 MB table per level cost
    /// its page faults (≈ 640 per level) on top of the pass.
    static TABLE: std::cell::RefCell<Vec<[f64; 5]>> = const { std::cell::RefCell::new(Vec::new()) };
}

impl BiweightSums {
    /// `f` of the sums of the coefficients `y`, their standard deviation `sd` (the reference
    /// standardises by it first) and the biweight constant `c`, in this thread's table.
    pub(crate) fn with<R>(y: &[f64], sd: f64, c: f64, f: impl FnOnce(&BiweightSums) -> R) -> R {
        TABLE.with(|table| {
            let mut prefix = table.take();
            prefix.clear();
            prefix.resize(BUCKETS + 1, [0.0; 5]);
            let sums = Self::fill(prefix, y, sd, c);
            let result = f(&sums);
            table.replace(sums.prefix);
            result
        })
    }

    /// The sums in `prefix` (zeroed, BUCKETS + 1 entries).
    fn fill(mut prefix: Vec<[f64; 5]>, y: &[f64], sd: f64, c: f64) -> Self {
        let c2 = c * c;
        let width = 2.0 * c2 / BUCKETS as f64;
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2, checked on the line above.
            unsafe { accumulate_avx2(&mut prefix, y, sd, c2, width) };
        } else {
            accumulate(&mut prefix, y, sd, c2, width);
        }
        #[cfg(not(target_arch = "x86_64"))]
        accumulate(&mut prefix, y, sd, c2, width);
        for b in 0..BUCKETS {
            let below = prefix[b];
            for (s, p) in prefix[b + 1].iter_mut().zip(below) {
                *s += p;
            }
        }
        BiweightSums {
            prefix,
            width,
            c2,
            count: y.len() as f64,
        }
    }

    /// mean over all M coefficients of r²·(1 − r²/c²)⁴·1{|r| ≤ c}, r² = q/s², for s² ∈ [0, 2]
    /// (the values beyond the cut-off of s² = 2 are not kept), to the bound of the module doc.
    pub(crate) fn mean(&self, s2: f64) -> f64 {
        if s2 <= 0.0 {
            return 0.0;
        }
        let whole = ((self.c2 * s2 / self.width) as usize).min(BUCKETS);
        let p = &self.prefix[whole];
        let inv_s2 = 1.0 / s2;
        // b_k·(1/s²)^k·(1/c²)^(k−1), k = 1..5.
        let step = inv_s2 / self.c2;
        let mut scale = inv_s2;
        let mut sum = 0.0;
        for (k, binomial) in [1.0, -4.0, 6.0, -4.0, 1.0].iter().enumerate() {
            sum += binomial * scale * p[k];
            scale *= step;
        }
        sum / self.count
    }
}

/// Adds q^k, k = 1..5, q = (v/sd)², of every value with q ≤ 2c² into `prefix[b + 1]`,
/// b = ⌊q/width⌋. Why in chunks: the two divisions per value are the cost of the pass, and
/// only a loop free of the scattered adds lets the compiler issue them as vector divisions;
/// the same operations on the same values, so the same bits.
#[inline(always)]
fn accumulate(prefix: &mut [[f64; 5]], y: &[f64], sd: f64, c2: f64, width: f64) {
    const CHUNK: usize = 64;
    let (mut squares, mut scaled) = ([0.0; CHUNK], [0.0; CHUNK]);
    for chunk in y.chunks(CHUNK) {
        for ((q, s), &v) in squares.iter_mut().zip(scaled.iter_mut()).zip(chunk) {
            let x = v / sd;
            *q = x * x;
            *s = *q / width;
        }
        for (&q, &s) in squares.iter().zip(&scaled).take(chunk.len()) {
            if q <= 2.0 * c2 {
                let b = (s as usize).min(BUCKETS - 1);
                let mut power = q;
                for sum in prefix[b + 1].iter_mut() {
                    *sum += power;
                    power *= q;
                }
            }
        }
    }
}

/// [`accumulate`] compiled for AVX2: four divisions per instruction (no FMA: the same bits).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn accumulate_avx2(prefix: &mut [[f64; 5]], y: &[f64], sd: f64, c2: f64, width: f64) {
    accumulate(prefix, y, sd, c2, width);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The pass over every coefficient that the sums replace.
    fn direct(y: &[f64], sd: f64, c: f64, s2: f64) -> f64 {
        let s = s2.sqrt();
        let mut acc = 0.0;
        for &v in y {
            let r = v / sd / s;
            if r.abs() <= c {
                let w = (1.0 - r * r / (c * c)).powi(2);
                acc += r * r * w * w;
            }
        }
        acc / y.len() as f64
    }

    #[test]
    fn equals_the_direct_sum_at_every_trial_scale() {
        // Heavy-tailed values (a few far outliers) so that some lie beyond every cut-off.
        let y: Vec<f64> = (0..20_011u64)
            .map(|k| {
                let u = ((k * 7919 + 13) % 10_007) as f64 / 10_007.0 - 0.5;
                if k % 997 == 0 {
                    40.0 * u
                } else {
                    u / (1.0 - 1.9 * u.abs())
                }
            })
            .collect();
        let sd = 0.9;
        for c in [4.973362, 2.5] {
            let sums = BiweightSums::fill(vec![[0.0; 5]; BUCKETS + 1], &y, sd, c);
            for i in 1..=400 {
                let s2 = (2.0 * i as f64 / 400.0 + 1e-3 * (i % 7) as f64).min(2.0);
                let (fast, slow) = (sums.mean(s2), direct(&y, sd, c, s2));
                // The left-out bucket's bound c²δ⁴ (module doc) plus the rounding of sums of
                // ~1e4 non-negative terms of the same size.
                let delta = 2.0 / BUCKETS as f64 / s2;
                let bound = c * c * delta.powi(4) + 1e-12 * slow;
                assert!(
                    (fast - slow).abs() <= bound,
                    "c {c}, s² {s2}: {fast} vs {slow}"
                );
            }
            assert_eq!(sums.mean(0.0), 0.0);
        }
    }

    #[test]
    fn the_minimiser_finds_the_direct_passes_scale() {
        // A long level (table path) with 2 % outliers (s² ≈ 0.06, so the left-out bucket's
        // bound is 1e−13): the reference's minimiser on the table and on the direct pass ends
        // at the same s² up to 1e−9, five orders inside its 1.22e−4 tolerance (measured
        // 1.5e−12).
        let m = DIRECT_BELOW + 1234;
        let y: Vec<f64> = (0..m as u64)
            .map(|k| {
                let u = ((k * 2_654_435_761) % 1_000_003) as f64 / 1_000_003.0 - 0.5;
                if k % 50 == 0 {
                    30.0 * u
                } else {
                    u / (1.0 - 1.9 * u.abs())
                }
            })
            .collect();
        let (sd, c) = (1.3, 4.973362);
        let a = crate::wv::robust::biweight_a(c);
        let tol = crate::wv::robust::R_OPTIMIZE_TOL;
        let fast = BiweightSums::with(&y, sd, c, |sums| {
            crate::wv::robust::brent_fmin(0.0, 2.0, |s2| (sums.mean(s2) - a).powi(2), tol)
        });
        let slow =
            crate::wv::robust::brent_fmin(0.0, 2.0, |s2| (direct(&y, sd, c, s2) - a).powi(2), tol);
        assert!((fast - slow).abs() <= 1e-9, "{fast} vs {slow}");
    }
}
