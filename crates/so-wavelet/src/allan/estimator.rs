//! O(N)-per-τ estimators of the Allan family from a phase series.
//!
//! With phase points `x_0..x_{N_x−1}` (see [`crate::allan::phase`]), cluster size `m` and
//! `τ = m·Δt` (SP 1065 §5.2; docs/theory.md §4.4):
//!
//! * second difference `D2_i = x_{i+2m} − 2x_{i+m} + x_i`,
//!   third difference `D3_i = x_{i+3m} − 3x_{i+2m} + 3x_{i+m} − x_i`;
//! * standard AVAR `= Σ D2_i² / (2τ²n)` over `i = 0, m, 2m, …`; overlapping AVAR the same
//!   over every `i` (`n = N_x − 2m`), docs/theory.md §4.4(a–c);
//! * MVAR `= Σ_j (Σ_{i=j}^{j+m−1} D2_i)² / (2m²τ²n)`, `n = N_x − 3m + 1` (§4.4(d)); the
//!   inner sum is a running window, so the cost stays O(N); TVAR `= τ²·MVAR/3`;
//! * HVAR `= Σ D3_i² / (6τ²n)` at stride `m` (Hadamard) or 1 (overlapping, `n = N_x − 3m`);
//! * TOTVAR `= Σ_{i=1}^{N_x−2} (x*_{i−m} − 2x_i + x*_{i+m})² / (2τ²(N_x − 2))` with the
//!   phase reflected at both ends, `x*_{−j} = 2x_0 − x_j`, `x*_{N_x−1+j} = 2x_{N_x−1} −
//!   x_{N_x−1−j}` (SP 1065 eq. 25).
//!
//! Units: the square of the rate unit (TVAR: of the phase unit). Every function checks
//! `1 ≤ m ≤ kind.max_cluster(N_x)` and returns a typed error otherwise.

use crate::allan::parabolic::parabolic;
use crate::allan::theo1::theo1;
use crate::allan::tie::{mtie, tie_mean_square};
use crate::allan::total_family::{hadamard_total, modified_total};
use rayon::prelude::*;

use crate::WaveletError;
use crate::allan::AllanKind;

/// One estimate: variance and the number of terms it averages.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// The variance (TVAR for [`AllanKind::Time`]).
    pub var: f64,
    /// Number of squared differences summed.
    pub n_terms: usize,
}

/// Sum of squares with four independent accumulators (lets the compiler vectorise).
#[inline]
fn sum_squares(n: usize, term: impl Fn(usize) -> f64) -> f64 {
    let mut acc = [0.0f64; 4];
    let chunks = n / 4;
    for c in 0..chunks {
        let i = 4 * c;
        for (l, a) in acc.iter_mut().enumerate() {
            let t = term(i + l);
            *a += t * t;
        }
    }
    let mut tail = 0.0;
    for i in 4 * chunks..n {
        let t = term(i);
        tail += t * t;
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// Σ (c_i − 2b_i + a_i)² over equal-length slices (the hot path of `so av`).
///
/// Eight accumulators in a fixed order; on x86-64 CPUs with AVX2 an intrinsics version
/// of the same lanes is chosen at run time (the build targets baseline x86-64, 2-wide
/// SSE2, where the compiler does not vectorise this reduction well), and with AVX-512F
/// one 8-wide vector holds the same eight lanes. All give the same bits. The AVX-512F
/// kernels form `c − 2b` as one fused negated multiply-add: `2b` is exact (a power-of-two
/// scaling), so `c − 2b` is rounded once either way — the same bits whenever `2b` is finite
/// (`|b| < 2^1023`; beyond, the separate operations overflow to a non-finite sum).
fn second_difference_sum(a: &[f64], b: &[f64], c: &[f64]) -> f64 {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx512f") {
        // SAFETY: the CPU supports AVX-512F, checked on the line above.
        return unsafe { second_difference_sum_avx512(a, b, c) };
    }
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2, checked on the line above.
        return unsafe { second_difference_sum_avx2(a, b, c) };
    }
    second_difference_kernel(a, b, c)
}

/// Lanes of the second-difference kernels (two AVX2 vectors).
const LANES: usize = 8;

/// Points ahead (2 KiB) at which the vector kernels prefetch their far windows.
///
/// Why: at large m the windows `x[i+m]`, `x[i+2m]` are separate streams through memory,
/// and the hardware prefetchers restart at every 4 KiB page of each; the loads then wait
/// on memory. Asking for the lines a few hundred points ahead keeps them in flight
/// (measured on the 10⁷-point octave sweep: ~15 % less CPU time at 128–256 points ahead,
/// nothing gained at 64 or 1024). A prefetch reads nothing into registers and cannot
/// fault, so the results are unchanged.
#[cfg(target_arch = "x86_64")]
const PREFETCH_AHEAD: usize = 256;

/// Windows at least this far (in bytes) from the first one are prefetched: nearer ones
/// share its cache lines.
#[cfg(target_arch = "x86_64")]
const FAR_BYTES: usize = 4096;

/// Prefetches the line `PREFETCH_AHEAD` points after `p + i` (the address is only formed,
/// never dereferenced, and may lie past the window's end).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn prefetch_ahead(p: *const f64, i: usize) {
    use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
    // SAFETY: a prefetch is a hint: it neither reads into the program nor faults, for
    // any address; `wrapping_add` forms the address without pointer-arithmetic UB.
    unsafe { _mm_prefetch::<_MM_HINT_T0>(p.wrapping_add(i + PREFETCH_AHEAD).cast()) };
}

/// [`second_difference_kernel`] in AVX2 intrinsics: the same lanes, the same operations
/// in the same order (no FMA), hence the same bits.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn second_difference_sum_avx2(a: &[f64], b: &[f64], c: &[f64]) -> f64 {
    use std::arch::x86_64::*;
    let n = a.len().min(b.len()).min(c.len());
    let full = n / LANES * LANES;
    let two = _mm256_set1_pd(2.0);
    let (mut lo, mut hi) = (_mm256_setzero_pd(), _mm256_setzero_pd());
    let term = |i: usize| {
        // SAFETY: callers pass i + 4 ≤ full ≤ n, inside all three slices.
        let (va, vb, vc) = unsafe {
            (
                _mm256_loadu_pd(a.as_ptr().add(i)),
                _mm256_loadu_pd(b.as_ptr().add(i)),
                _mm256_loadu_pd(c.as_ptr().add(i)),
            )
        };
        let t = _mm256_add_pd(_mm256_sub_pd(vc, _mm256_mul_pd(two, vb)), va);
        _mm256_mul_pd(t, t)
    };
    for i in (0..full).step_by(LANES) {
        prefetch_ahead(b.as_ptr(), i);
        prefetch_ahead(c.as_ptr(), i);
        lo = _mm256_add_pd(lo, term(i));
        hi = _mm256_add_pd(hi, term(i + 4));
    }
    let mut acc = [0.0f64; LANES];
    // SAFETY: acc holds 8 doubles, two unaligned 4-wide stores.
    unsafe {
        _mm256_storeu_pd(acc.as_mut_ptr(), lo);
        _mm256_storeu_pd(acc.as_mut_ptr().add(4), hi);
    }
    reduce_lanes(&acc, tail_sum(&a[full..n], &b[full..n], &c[full..n]))
}

/// [`second_difference_kernel`] with AVX-512F: the eight lanes in one vector, the same
/// operations in the same order, hence the same bits.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn second_difference_sum_avx512(a: &[f64], b: &[f64], c: &[f64]) -> f64 {
    use std::arch::x86_64::*;
    let n = a.len().min(b.len()).min(c.len());
    let full = n / LANES * LANES;
    let two = _mm512_set1_pd(2.0);
    let mut sum = _mm512_setzero_pd();
    for i in (0..full).step_by(LANES) {
        prefetch_ahead(b.as_ptr(), i);
        prefetch_ahead(c.as_ptr(), i);
        // SAFETY: i + 8 ≤ full ≤ n, inside all three slices.
        let (va, vb, vc) = unsafe {
            (
                _mm512_loadu_pd(a.as_ptr().add(i)),
                _mm512_loadu_pd(b.as_ptr().add(i)),
                _mm512_loadu_pd(c.as_ptr().add(i)),
            )
        };
        // c − 2b in one fused operation: 2b is exact, so it rounds once, as the separate
        // operations do (see `second_difference_sum`).
        let t = _mm512_add_pd(_mm512_fnmadd_pd(two, vb, vc), va);
        sum = _mm512_add_pd(sum, _mm512_mul_pd(t, t));
    }
    let mut acc = [0.0f64; LANES];
    // SAFETY: acc holds 8 doubles, one unaligned 8-wide store.
    unsafe { _mm512_storeu_pd(acc.as_mut_ptr(), sum) };
    reduce_lanes(&acc, tail_sum(&a[full..n], &b[full..n], &c[full..n]))
}

fn tail_sum(a: &[f64], b: &[f64], c: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .zip(c)
        .map(|((a, b), c)| (c - 2.0 * b + a).powi(2))
        .sum()
}

fn reduce_lanes(acc: &[f64; LANES], tail: f64) -> f64 {
    ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7])) + tail
}

fn second_difference_kernel(a: &[f64], b: &[f64], c: &[f64]) -> f64 {
    let n = a.len().min(b.len()).min(c.len());
    let full = n / LANES * LANES;
    let mut acc = [0.0f64; LANES];
    let (ca, cb, cc) = (
        a[..full].chunks_exact(LANES),
        b[..full].chunks_exact(LANES),
        c[..full].chunks_exact(LANES),
    );
    for ((a, b), c) in ca.zip(cb).zip(cc) {
        for l in 0..LANES {
            let t = c[l] - 2.0 * b[l] + a[l];
            acc[l] += t * t;
        }
    }
    reduce_lanes(&acc, tail_sum(&a[full..n], &b[full..n], &c[full..n]))
}

/// Cluster sizes one call of [`octave_group_sums`] handles: in the octave run `m, 2m,
/// 4m` the window `x[i+2m]` of one is the window `x[i+m']` of the next, so five loads
/// serve three second differences instead of nine.
const GROUP: usize = 3;
/// Cluster sizes of the AVX-512F run kernel (eight loads for six second differences; its
/// 32 vector registers hold the six sums and the eight windows).
const WIDE_GROUP: usize = 6;

/// `Σ_i (x_{i+2m_g} − 2x_{i+m_g} + x_i)²` over the `n` indices `i = lo, …` for the octave
/// run `m_g = 2^g·m₀`, `g < G` (`W = G + 2` windows); equal, bit for bit, to
/// [`second_difference_sum`] of each `m_g` on the same slices (the vector kernels keep
/// its lanes, operations and reduction per cluster size).
fn octave_group_sums<const G: usize, const W: usize>(
    x: &[f64],
    lo: usize,
    n: usize,
    m0: usize,
) -> [f64; G] {
    const { assert!(W == G + 2) };
    let off = |k: usize| if k == 0 { 0 } else { m0 << (k - 1) };
    let w: [&[f64]; W] = std::array::from_fn(|k| &x[lo + off(k)..lo + off(k) + n]);
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx512f") {
        // SAFETY: the CPU supports AVX-512F, checked on the line above.
        return unsafe { octave_group_sums_avx512::<G, W>(w) };
    }
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2, checked on the line above.
        return unsafe { octave_group_sums_avx2::<G, W>(w) };
    }
    std::array::from_fn(|g| second_difference_kernel(w[0], w[g + 1], w[g + 2]))
}

/// The widest octave run the kernels take on this CPU: [`WIDE_GROUP`] with AVX-512F,
/// else [`GROUP`] (the 16 AVX2 registers hold the two vectors of sums of three cluster
/// sizes and their windows, not of six).
fn widest_group() -> usize {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx512f") {
        return WIDE_GROUP;
    }
    GROUP
}

/// Index of the first of the run kernel's windows (in increasing offset) that lies at
/// least [`FAR_BYTES`] after the first window: it and the ones after it are prefetched.
#[cfg(target_arch = "x86_64")]
fn far_windows(p: &[*const f64]) -> usize {
    let base = p[0] as usize;
    p.iter()
        .position(|&q| (q as usize).wrapping_sub(base) >= FAR_BYTES)
        .unwrap_or(p.len())
}

/// [`octave_group_sums`] in AVX2: every window is loaded once per step and shared by the
/// cluster sizes that read it; per cluster size the lanes, operations and reduction are
/// those of [`second_difference_sum_avx2`].
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn octave_group_sums_avx2<const G: usize, const W: usize>(w: [&[f64]; W]) -> [f64; G] {
    use std::arch::x86_64::*;
    let n = w[0].len();
    assert!(W == G + 2 && w.iter().all(|s| s.len() == n));
    let full = n / LANES * LANES;
    let two = _mm256_set1_pd(2.0);
    let mut lo = [_mm256_setzero_pd(); G];
    let mut hi = [_mm256_setzero_pd(); G];
    let p: [*const f64; W] = std::array::from_fn(|k| w[k].as_ptr());
    let far = far_windows(&p);
    for i in (0..full).step_by(LANES) {
        for &q in &p[far..] {
            prefetch_ahead(q, i);
        }
        // SAFETY: i + 8 ≤ full ≤ n, inside every window.
        let v: [__m256d; W] = std::array::from_fn(|k| unsafe { _mm256_loadu_pd(p[k].add(i)) });
        for g in 0..G {
            let t = _mm256_add_pd(_mm256_sub_pd(v[g + 2], _mm256_mul_pd(two, v[g + 1])), v[0]);
            lo[g] = _mm256_add_pd(lo[g], _mm256_mul_pd(t, t));
        }
        // SAFETY: as above, i + 4 + 4 ≤ full.
        let v: [__m256d; W] = std::array::from_fn(|k| unsafe { _mm256_loadu_pd(p[k].add(i + 4)) });
        for g in 0..G {
            let t = _mm256_add_pd(_mm256_sub_pd(v[g + 2], _mm256_mul_pd(two, v[g + 1])), v[0]);
            hi[g] = _mm256_add_pd(hi[g], _mm256_mul_pd(t, t));
        }
    }
    std::array::from_fn(|g| {
        let mut acc = [0.0f64; LANES];
        // SAFETY: acc holds 8 doubles, two unaligned 4-wide stores.
        unsafe {
            _mm256_storeu_pd(acc.as_mut_ptr(), lo[g]);
            _mm256_storeu_pd(acc.as_mut_ptr().add(4), hi[g]);
        }
        let (a, b, c) = (w[0], w[g + 1], w[g + 2]);
        reduce_lanes(&acc, tail_sum(&a[full..n], &b[full..n], &c[full..n]))
    })
}

/// [`octave_group_sums_avx2`] with AVX-512F (the eight lanes in one vector, `c − 2b`
/// fused as in [`second_difference_sum_avx512`]; same bits).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn octave_group_sums_avx512<const G: usize, const W: usize>(w: [&[f64]; W]) -> [f64; G] {
    use std::arch::x86_64::*;
    let n = w[0].len();
    assert!(W == G + 2 && w.iter().all(|s| s.len() == n));
    let full = n / LANES * LANES;
    let two = _mm512_set1_pd(2.0);
    let mut sum = [_mm512_setzero_pd(); G];
    let p: [*const f64; W] = std::array::from_fn(|k| w[k].as_ptr());
    let far = far_windows(&p);
    for i in (0..full).step_by(LANES) {
        for &q in &p[far..] {
            prefetch_ahead(q, i);
        }
        // SAFETY: i + 8 ≤ full ≤ n, inside every window.
        let v: [__m512d; W] = std::array::from_fn(|k| unsafe { _mm512_loadu_pd(p[k].add(i)) });
        for g in 0..G {
            let t = _mm512_add_pd(_mm512_fnmadd_pd(two, v[g + 1], v[g + 2]), v[0]);
            sum[g] = _mm512_add_pd(sum[g], _mm512_mul_pd(t, t));
        }
    }
    std::array::from_fn(|g| {
        let mut acc = [0.0f64; LANES];
        // SAFETY: acc holds 8 doubles, one unaligned 8-wide store.
        unsafe { _mm512_storeu_pd(acc.as_mut_ptr(), sum[g]) };
        let (a, b, c) = (w[0], w[g + 1], w[g + 2]);
        reduce_lanes(&acc, tail_sum(&a[full..n], &b[full..n], &c[full..n]))
    })
}

/// An output slice must hold one entry per cluster size.
pub(crate) fn check_out_len(found: usize, cluster_sizes: usize) -> Result<(), WaveletError> {
    if found == cluster_sizes {
        Ok(())
    } else {
        Err(WaveletError::InvalidArgument {
            name: "out.len()",
            value: found as f64,
            reason: format!("must equal the number of cluster sizes ({cluster_sizes})"),
        })
    }
}

fn overlapping_sum(x: &[f64], m: usize, n: usize) -> f64 {
    second_difference_sum(&x[..n], &x[m..m + n], &x[2 * m..2 * m + n])
}

fn overlapping_hadamard_sum(x: &[f64], m: usize, n: usize) -> f64 {
    let (a, b, c, d) = (
        &x[..n],
        &x[m..m + n],
        &x[2 * m..2 * m + n],
        &x[3 * m..3 * m + n],
    );
    let mut acc = [0.0f64; 4];
    let chunks = n / 4;
    for ch in 0..chunks {
        let i = 4 * ch;
        let (a, b, c, d) = (&a[i..i + 4], &b[i..i + 4], &c[i..i + 4], &d[i..i + 4]);
        for l in 0..4 {
            let t = d[l] - 3.0 * c[l] + 3.0 * b[l] - a[l];
            acc[l] += t * t;
        }
    }
    let tail: f64 = (4 * chunks..n)
        .map(|i| (d[i] - 3.0 * c[i] + 3.0 * b[i] - a[i]).powi(2))
        .sum();
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

fn modified_sum(x: &[f64], m: usize, n: usize) -> f64 {
    let d2 = |i: usize| x[i + 2 * m] - 2.0 * x[i + m] + x[i];
    let mut window: f64 = (0..m).map(d2).sum();
    let mut s = window * window;
    for j in 1..n {
        window += d2(j + m - 1) - d2(j - 1);
        s += window * window;
    }
    s
}

fn total_sum(x: &[f64], m: usize) -> f64 {
    let nx = x.len();
    let last = nx - 1;
    let at = |k: isize| -> f64 {
        if k < 0 {
            2.0 * x[0] - x[(-k) as usize]
        } else if k as usize > last {
            2.0 * x[last] - x[2 * last - k as usize]
        } else {
            x[k as usize]
        }
    };
    let term = |i: usize| {
        let i = i as isize;
        let mi = m as isize;
        at(i - mi) - 2.0 * x[i as usize] + at(i + mi)
    };
    // Interior i in [m, nx−1−m] needs no reflection; only the edges pay for the branch.
    let lo = m.min(nx - 1);
    let hi = nx.saturating_sub(m); // exclusive
    let mut s: f64 = (1..lo.min(nx - 1)).map(|i| term(i).powi(2)).sum();
    if hi > lo {
        let n = hi - lo;
        s += second_difference_sum(&x[..n], &x[lo..lo + n], &x[2 * m..2 * m + n]);
    }
    s += (hi.max(lo)..nx - 1).map(|i| term(i).powi(2)).sum::<f64>();
    s
}

/// The estimate of `kind` at cluster size `m` from phase points `x` sampled every `tau0`.
///
/// O(N_x) time, no allocation, for the classic kinds, total variance, MTIE and TIE rms;
/// O(N_x·m) for MTOT, TTOT, HTOT (one rate copy), Theo1 and PVAR (see their modules).
pub fn variance_from_phase(
    kind: AllanKind,
    x: &[f64],
    tau0: f64,
    m: usize,
) -> Result<Estimate, WaveletError> {
    crate::allan::phase::check_dt(tau0)?;
    let nx = x.len();
    check_cluster(kind, nx, m)?;
    let tau = m as f64 * tau0;
    let n = kind.term_count(nx, m);
    let var = match kind {
        AllanKind::Overlapping => overlapping_sum(x, m, n) / (2.0 * tau * tau * n as f64),
        AllanKind::Standard => {
            sum_squares(n, |c| {
                let i = c * m;
                x[i + 2 * m] - 2.0 * x[i + m] + x[i]
            }) / (2.0 * tau * tau * n as f64)
        }
        AllanKind::Modified | AllanKind::Time => {
            let mvar = modified_sum(x, m, n) / (2.0 * (m * m) as f64 * tau * tau * n as f64);
            if kind == AllanKind::Time {
                mvar * tau * tau / 3.0
            } else {
                mvar
            }
        }
        AllanKind::OverlappingHadamard => {
            overlapping_hadamard_sum(x, m, n) / (6.0 * tau * tau * n as f64)
        }
        AllanKind::Hadamard => {
            sum_squares(n, |c| {
                let i = c * m;
                x[i + 3 * m] - 3.0 * x[i + 2 * m] + 3.0 * x[i + m] - x[i]
            }) / (6.0 * tau * tau * n as f64)
        }
        AllanKind::Total => total_sum(x, m) / (2.0 * tau * tau * n as f64),
        AllanKind::ModifiedTotal => modified_total(x, tau0, m),
        AllanKind::TimeTotal => modified_total(x, tau0, m) * tau * tau / 3.0,
        AllanKind::HadamardTotal if m == 1 => {
            overlapping_hadamard_sum(x, m, n) / (6.0 * tau * tau * n as f64)
        }
        AllanKind::HadamardTotal => {
            let y: Vec<f64> = x.windows(2).map(|w| (w[1] - w[0]) / tau0).collect();
            hadamard_total(&y, m)
        }
        AllanKind::Theo1 => theo1(x, tau0, m),
        AllanKind::Mtie => mtie(x, m).powi(2),
        AllanKind::TieRms => tie_mean_square(x, m),
        AllanKind::Parabolic if m == 1 => overlapping_sum(x, m, n) / (2.0 * tau * tau * n as f64),
        AllanKind::Parabolic => parabolic(x, tau0, m),
    };
    Ok(Estimate { var, n_terms: n })
}

/// Indices per cache block of the fused overlapping sweep: the three 32 KiB windows
/// `x[i..]`, `x[i+m..]`, `x[i+2m..]` of one τ stay in L1/L2 while every τ of the grid is
/// summed over them.
const SWEEP_BLOCK: usize = 4096;
/// Indices per parallel work item (a whole number of blocks). Fixed, not derived from the
/// thread count, so that the summation order — and the result, bit for bit — does not
/// depend on the machine.
const SWEEP_CHUNK: usize = 64 * SWEEP_BLOCK;
/// Above this many cluster sizes the fused sweep's per-block loop over τ stops paying
/// (e.g. `TauGrid::All`); each τ then gets its own pass.
const SWEEP_MAX_TAUS: usize = 64;

/// `Σ_i D2_i²` of the overlapping AVAR for every `m` of `ms` (each `≤ max_cluster`), in
/// one sweep over `x`.
///
/// Why fused: summed τ by τ, every cluster size streams the whole phase from memory once
/// (three times when `2m` exceeds the cache), ~35 passes over 80 MB for an octave grid on
/// 10⁷ samples. Sweeping the index `i` block by block and summing every τ inside the block
/// keeps the windows of all small `m` in cache, so memory traffic falls to one stream per
/// *distinct* large offset `m`, `2m` (8 for that grid). Inside a block, octave runs of
/// [`GROUP`] cluster sizes ([`WIDE_GROUP`] with AVX-512F) share their loads
/// ([`octave_group_sums`]), which halves the reads from L2 per second difference without
/// changing a bit. Chunks of the index range
/// run in parallel; their partial sums are added in chunk order.
fn overlapping_sums_fused(x: &[f64], ms: &[usize], sums: &mut [f64]) {
    fn add_into(acc: &mut [f64], s: &[f64]) {
        for (a, v) in acc.iter_mut().zip(s) {
            *a += v;
        }
    }
    let nx = x.len();
    let terms = |m: usize| nx - 2 * m;
    let span = ms.iter().map(|&m| terms(m)).max().unwrap_or(0);
    // run[i]: how many cluster sizes from ms[i] on form an octave run (each m twice the
    // one before), up to the widest group the kernels take. Each cluster size's sum is the
    // same bits whichever group it is summed in, so groups may be taken block by block.
    let widest = widest_group();
    let mut run = [1usize; SWEEP_MAX_TAUS];
    for i in (0..ms.len().saturating_sub(1)).rev() {
        if ms[i].checked_mul(2) == Some(ms[i + 1]) {
            run[i] = (run[i + 1] + 1).min(widest);
        }
    }
    let run = &run;
    let partials: Vec<Vec<f64>> = (0..span.div_ceil(SWEEP_CHUNK))
        .into_par_iter()
        .map(|c| {
            let mut acc = vec![0.0f64; ms.len()];
            let (start, stop) = (c * SWEEP_CHUNK, ((c + 1) * SWEEP_CHUNK).min(span));
            for lo in (start..stop).step_by(SWEEP_BLOCK) {
                let hi = (lo + SWEEP_BLOCK).min(stop);
                let mut i = 0;
                while i < ms.len() {
                    // The longest octave run from ms[i] whose cluster sizes all still span
                    // the whole block (terms fall as m grows): one shared-load call.
                    let spanning = (0..run[i]).take_while(|&g| hi <= terms(ms[i + g])).count();
                    let width = if spanning >= WIDE_GROUP {
                        let s = octave_group_sums::<WIDE_GROUP, { WIDE_GROUP + 2 }>(
                            x,
                            lo,
                            hi - lo,
                            ms[i],
                        );
                        add_into(&mut acc[i..], &s);
                        WIDE_GROUP
                    } else if spanning >= GROUP {
                        let s = octave_group_sums::<GROUP, { GROUP + 2 }>(x, lo, hi - lo, ms[i]);
                        add_into(&mut acc[i..], &s);
                        GROUP
                    } else {
                        let m = ms[i];
                        let end = hi.min(terms(m));
                        if lo < end {
                            acc[i] += second_difference_sum(
                                &x[lo..end],
                                &x[lo + m..end + m],
                                &x[lo + 2 * m..end + 2 * m],
                            );
                        }
                        1
                    };
                    i += width;
                }
            }
            acc
        })
        .collect();
    sums.fill(0.0);
    for p in &partials {
        for (s, v) in sums.iter_mut().zip(p) {
            *s += v;
        }
    }
}

fn check_cluster(kind: AllanKind, nx: usize, m: usize) -> Result<(), WaveletError> {
    let max = kind.max_cluster(nx);
    if m == 0 || m > max {
        return Err(WaveletError::ClusterOutOfRange {
            m,
            min: 1,
            max,
            kind: kind.cli_name(),
            n: nx,
        });
    }
    Ok(())
}

/// A [`WaveletError::Overflow`] for the first cluster size whose estimate is not finite (a
/// record whose squared differences overflow), so that no NaN/∞ deviation reaches a caller.
///
/// # Errors
/// That overflow.
pub fn check_finite_variances(ms: &[usize], est: &[Estimate]) -> Result<(), WaveletError> {
    match ms.iter().zip(est).find(|(_, e)| !e.var.is_finite()) {
        Some((m, e)) => Err(WaveletError::Overflow {
            what: "variance",
            at: format!("m = {m}"),
            value: e.var,
        }),
        None => Ok(()),
    }
}

/// Estimates of `kind` at every cluster size of `ms`, written into `out` (same length).
///
/// The overlapping AVAR of a grid of up to 64 cluster sizes is summed in one fused,
/// cache-blocked, parallel sweep (octave runs of cluster sizes share their loads); other
/// kinds and longer
/// grids process the cluster sizes in parallel (rayon), one pass each. No allocation
/// beyond one accumulator row per parallel chunk.
pub fn variances_into(
    kind: AllanKind,
    x: &[f64],
    tau0: f64,
    ms: &[usize],
    out: &mut [Estimate],
) -> Result<(), WaveletError> {
    check_out_len(out.len(), ms.len())?;
    if kind == AllanKind::Overlapping && ms.len() <= SWEEP_MAX_TAUS {
        crate::allan::phase::check_dt(tau0)?;
        for &m in ms {
            check_cluster(kind, x.len(), m)?;
        }
        let mut sums = [0.0f64; SWEEP_MAX_TAUS];
        let sums = &mut sums[..ms.len()];
        overlapping_sums_fused(x, ms, sums);
        for ((o, &m), &s) in out.iter_mut().zip(ms).zip(sums.iter()) {
            let tau = m as f64 * tau0;
            let n = kind.term_count(x.len(), m);
            *o = Estimate {
                var: s / (2.0 * tau * tau * n as f64),
                n_terms: n,
            };
        }
        return Ok(());
    }
    out.par_iter_mut()
        .zip(ms.par_iter())
        .try_for_each(|(o, &m)| {
            *o = variance_from_phase(kind, x, tau0, m)?;
            Ok(())
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nbs14_ten_point_phase() {
        // NIST SP 1065 §12 NBS14 10-point phase set: ADEV(1) = OADEV(1) = 91.22945.
        let x = [
            0.0, 103.11111, 123.22222, 157.33333, 166.44444, 48.55555, -96.33333, -2.22222,
            111.88889, 0.0,
        ];
        for k in [
            AllanKind::Standard,
            AllanKind::Overlapping,
            AllanKind::Modified,
            AllanKind::Total,
        ] {
            let e = variance_from_phase(k, &x, 1.0, 1).unwrap();
            assert!(
                (e.var.sqrt() / 91.22945 - 1.0).abs() < 1e-6,
                "{k}: {}",
                e.var.sqrt()
            );
        }
    }

    #[test]
    fn vector_kernel_equals_portable_bit_for_bit() {
        // Same lanes, same operation order: the run-time AVX2 choice must not change a bit
        // (lengths cover the 8-lane body and every tail length).
        let x: Vec<f64> = (0..1000)
            .map(|k| ((k * 7919) % 1009) as f64 * 1e-3 - 0.4)
            .collect();
        for n in [0, 1, 7, 8, 9, 100, 803] {
            let (a, b, c) = (&x[..n], &x[50..50 + n], &x[100..100 + n]);
            let portable = second_difference_kernel(a, b, c);
            assert_eq!(
                second_difference_sum(a, b, c).to_bits(),
                portable.to_bits(),
                "n = {n}"
            );
            // Each vector variant the CPU has, not only the one chosen at run time.
            #[cfg(target_arch = "x86_64")]
            {
                if std::arch::is_x86_feature_detected!("avx2") {
                    // SAFETY: AVX2 checked.
                    let v = unsafe { second_difference_sum_avx2(a, b, c) };
                    assert_eq!(v.to_bits(), portable.to_bits(), "AVX2, n = {n}");
                }
                if std::arch::is_x86_feature_detected!("avx512f") {
                    // SAFETY: AVX-512F checked.
                    let v = unsafe { second_difference_sum_avx512(a, b, c) };
                    assert_eq!(v.to_bits(), portable.to_bits(), "AVX-512, n = {n}");
                }
            }
        }
    }

    /// Every variant of the `G`-wide run kernel against the single-m portable kernel.
    fn check_group<const G: usize, const W: usize>(x: &[f64], lo: usize, n: usize, m0: usize) {
        let w: [&[f64]; W] = std::array::from_fn(|k| {
            let off = if k == 0 { 0 } else { m0 << (k - 1) };
            &x[lo + off..lo + off + n]
        });
        let mut variants = vec![("dispatched", octave_group_sums::<G, W>(x, lo, n, m0))];
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: AVX2 checked.
                variants.push(("AVX2", unsafe { octave_group_sums_avx2::<G, W>(w) }));
            }
            if std::arch::is_x86_feature_detected!("avx512f") {
                // SAFETY: AVX-512F checked.
                variants.push(("AVX-512", unsafe { octave_group_sums_avx512::<G, W>(w) }));
            }
        }
        let _ = w;
        for (name, sums) in variants {
            for (g, v) in sums.iter().enumerate() {
                let m = m0 << g;
                let (a, b, c) = (
                    &x[lo..lo + n],
                    &x[lo + m..lo + m + n],
                    &x[lo + 2 * m..lo + 2 * m + n],
                );
                assert_eq!(
                    v.to_bits(),
                    second_difference_kernel(a, b, c).to_bits(),
                    "{name}, G = {G}, m0 = {m0}, g = {g}, lo = {lo}, n = {n}"
                );
            }
        }
    }

    #[test]
    fn octave_group_equals_single_sums_bit_for_bit() {
        // The shared-load run kernels (3 and 6 wide) must give each m exactly the single-m
        // kernel's sum: body and every tail length, m₀ below and above the lane width,
        // and magnitudes where the fused c − 2b of AVX-512 would show a second rounding
        // (large values with small differences, values near 2^1022, subnormals).
        let smooth: Vec<f64> = (0..8000)
            .map(|k| ((k * 7919) % 1009) as f64 * 1e-3 - 0.4 + (k as f64 * 1e-2).sin())
            .collect();
        let scaled =
            |f: f64, off: f64| -> Vec<f64> { smooth.iter().map(|v| off + v * f).collect() };
        for x in [
            smooth.clone(),
            scaled(1e-9, 1e6),
            scaled(1e300, 0.0),
            scaled(2f64.powi(1020), 2f64.powi(1021)),
            scaled(1e-310, 0.0),
        ] {
            for m0 in [1, 3, 8, 100] {
                for (lo, n) in [(0, 0), (0, 1), (5, 7), (2, 8), (17, 9), (1, 803)] {
                    check_group::<GROUP, { GROUP + 2 }>(&x, lo, n, m0);
                    check_group::<WIDE_GROUP, { WIDE_GROUP + 2 }>(&x, lo, n, m0);
                }
            }
            // The single-m AVX-512 kernel too (fused c − 2b).
            let (a, b, c) = (&x[..803], &x[50..853], &x[100..903]);
            assert_eq!(
                second_difference_sum(a, b, c).to_bits(),
                second_difference_kernel(a, b, c).to_bits()
            );
        }
    }

    #[test]
    fn out_of_range() {
        let x = vec![0.0; 11];
        assert!(matches!(
            variance_from_phase(AllanKind::Overlapping, &x, 1.0, 5),
            Err(WaveletError::ClusterOutOfRange { m: 5, max: 4, .. })
        ));
    }
}
