//! Phase (integrated rate) series, the common input of every Allan-family estimator.
//!
//! Rate data (docs/theory.md §0.1, the IMU convention; fractional frequency y in time and
//! frequency work) becomes `x_0 = 0`, `x_k = Δt·Σ_{i≤k} (y_i − ȳ)`: `N` rate samples give
//! `N_x = N + 1` phase points. Phase data (time error in seconds, Stable32/allantools
//! `phase`) is used as given, minus its first value and its mean slope.
//!
//! Removing the mean rate (a straight line from the phase) is exact for every estimator
//! here: they are built from second or third differences of the phase, which annihilate
//! lines, and the total variance's reflection maps a line onto itself. It is what keeps
//! the estimates accurate for a large mean (mean 1e6 with variance 1e-6 loses nothing):
//! the cumulative sum then grows like the noise, not like `N·ȳ`. The running sum is
//! compensated (Neumaier) so that 10⁷-sample records keep full precision.

use crate::WaveletError;
use crate::compensated::neumaier;

/// Whether samples are rates (frequency) or phases (integrated rate, time error).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DataType {
    /// Rate-type samples (gyro rate, acceleration, fractional frequency).
    #[default]
    Rate,
    /// Phase samples (angle, velocity, time error in s); rate y = diff(x)/Δt.
    Phase,
}

/// Index and value of the first non-finite sample.
pub(crate) fn check_finite(x: &[f64]) -> Result<(), WaveletError> {
    match x.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(WaveletError::NonFinite {
            index,
            value: x[index],
        }),
        None => Ok(()),
    }
}

/// Contiguous segments of the record, each summed by its own compensated chain.
const CHAINS: usize = 8;
/// Chains one thread interleaves: the two halves of the record (four segments each) run
/// in parallel, and inside a half the four chains are independent, so the serial add
/// latency of a chain is paid once per four samples.
const GROUP: usize = CHAINS / 2;
/// Below this many samples both halves run on the calling thread.
const PAR_MIN: usize = 1 << 16;

/// Runs `a` and `b` in parallel when the record is long enough to pay for it.
fn both<A: Send, B: Send>(
    n: usize,
    a: impl FnOnce() -> A + Send,
    b: impl FnOnce() -> B + Send,
) -> (A, B) {
    if n < PAR_MIN {
        (a(), b())
    } else {
        rayon::join(a, b)
    }
}

/// Compensated sums `(s, c)` of the [`GROUP`] segments of length `seg` that open `y`;
/// samples after them (the record's remainder) go to the last chain.
///
/// On x86-64 CPUs with AVX2 the four chains run as the four lanes of one vector
/// ([`segment_sums_avx2`]); the lanes do the scalar chain's operations in its order, so
/// both give the same bits.
fn segment_sums(y: &[f64], seg: usize) -> [(f64, f64); GROUP] {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2, checked on the line above.
        return unsafe { segment_sums_avx2(y, seg) };
    }
    segment_sums_portable(y, seg)
}

fn segment_sums_portable(y: &[f64], seg: usize) -> [(f64, f64); GROUP] {
    let mut sums = [(0.0f64, 0.0f64); GROUP];
    sums_from(y, seg, 0, &mut sums);
    sums
}

/// The scalar chains of [`segment_sums`] from position `j0` of every segment on.
fn sums_from(y: &[f64], seg: usize, j0: usize, sums: &mut [(f64, f64); GROUP]) {
    for j in j0..seg {
        for (q, (s, c)) in sums.iter_mut().enumerate() {
            neumaier(s, c, y[q * seg + j]);
        }
    }
    let (s, c) = &mut sums[GROUP - 1];
    for &v in &y[GROUP * seg..] {
        neumaier(s, c, v);
    }
}

/// Running phase `out_k = Δt·(state_q + Σ_{segment q, i ≤ k} (y_i − ȳ))` over the segments
/// of [`segment_sums`], each chain starting from its compensated `state` (AVX2 lanes as
/// there, same bits).
fn segment_phase(
    y: &[f64],
    seg: usize,
    mean: f64,
    dt: f64,
    state: [(f64, f64); GROUP],
    out: &mut [f64],
) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2, checked on the line above.
        return unsafe { segment_phase_avx2(y, seg, mean, dt, state, out) };
    }
    phase_from(y, seg, 0, mean, dt, state, out);
}

/// The scalar chains of [`segment_phase`] from position `j0` of every segment on.
fn phase_from(
    y: &[f64],
    seg: usize,
    j0: usize,
    mean: f64,
    dt: f64,
    mut state: [(f64, f64); GROUP],
    out: &mut [f64],
) {
    for j in j0..seg {
        for (q, (s, c)) in state.iter_mut().enumerate() {
            let k = q * seg + j;
            neumaier(s, c, y[k] - mean);
            out[k] = (*s + *c) * dt;
        }
    }
    let (s, c) = &mut state[GROUP - 1];
    for k in GROUP * seg..y.len() {
        neumaier(s, c, y[k] - mean);
        out[k] = (*s + *c) * dt;
    }
}

/// 4×4 transpose: rows `r_q` (four consecutive samples of segment q) to columns (one
/// sample position of the four segments), and back.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn transpose4(r: [std::arch::x86_64::__m256d; 4]) -> [std::arch::x86_64::__m256d; 4] {
    use std::arch::x86_64::*;
    let t0 = _mm256_unpacklo_pd(r[0], r[1]);
    let t1 = _mm256_unpackhi_pd(r[0], r[1]);
    let t2 = _mm256_unpacklo_pd(r[2], r[3]);
    let t3 = _mm256_unpackhi_pd(r[2], r[3]);
    [
        _mm256_permute2f128_pd(t0, t2, 0x20),
        _mm256_permute2f128_pd(t1, t3, 0x20),
        _mm256_permute2f128_pd(t0, t2, 0x31),
        _mm256_permute2f128_pd(t1, t3, 0x31),
    ]
}

/// [`neumaier`] on four lanes: `|s| ≥ |v|` picks the operands by a blend, as the scalar
/// select does (a NaN compares false in both).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn neumaier4(
    s: &mut std::arch::x86_64::__m256d,
    c: &mut std::arch::x86_64::__m256d,
    v: std::arch::x86_64::__m256d,
) {
    use std::arch::x86_64::*;
    let sign = _mm256_set1_pd(-0.0);
    let t = _mm256_add_pd(*s, v);
    let ge = _mm256_cmp_pd(
        _mm256_andnot_pd(sign, *s),
        _mm256_andnot_pd(sign, v),
        _CMP_GE_OQ,
    );
    let big = _mm256_blendv_pd(v, *s, ge);
    let small = _mm256_blendv_pd(*s, v, ge);
    *c = _mm256_add_pd(*c, _mm256_add_pd(_mm256_sub_pd(big, t), small));
    *s = t;
}

/// Loads four consecutive samples of each segment at position `j` as columns.
///
/// # Safety
/// `j + 4 ≤ seg` and `y.len() ≥ GROUP·seg`; AVX2 available.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn load_columns(y: &[f64], seg: usize, j: usize) -> [std::arch::x86_64::__m256d; 4] {
    use std::arch::x86_64::*;
    // SAFETY: q·seg + j + 4 ≤ GROUP·seg ≤ y.len() by the caller's contract.
    let r = std::array::from_fn(|q| unsafe { _mm256_loadu_pd(y.as_ptr().add(q * seg + j)) });
    transpose4(r)
}

/// Points ahead (2 KiB) at which the vector chains prefetch each segment: the four
/// segments are four streams through memory, and the hardware prefetchers restart at every
/// 4 KiB page of each. A prefetch only hints (it reads nothing into the program and cannot
/// fault), so the results are unchanged.
#[cfg(target_arch = "x86_64")]
const PREFETCH_AHEAD: usize = 256;

/// Prefetches the line `PREFETCH_AHEAD` points after position `j` of each segment.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn prefetch_columns(y: &[f64], seg: usize, j: usize) {
    use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
    for q in 0..GROUP {
        let p = y.as_ptr().wrapping_add(q * seg + j + PREFETCH_AHEAD);
        // SAFETY: a prefetch is a hint for any address (no read into the program, no
        // fault); `wrapping_add` forms the address without pointer-arithmetic UB.
        unsafe { _mm_prefetch::<_MM_HINT_T0>(p.cast()) };
    }
}

fn lanes_of(v: [f64; GROUP], w: [f64; GROUP]) -> [(f64, f64); GROUP] {
    std::array::from_fn(|q| (v[q], w[q]))
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn segment_sums_avx2(y: &[f64], seg: usize) -> [(f64, f64); GROUP] {
    use std::arch::x86_64::*;
    assert!(y.len() >= GROUP * seg);
    let body = seg / 4 * 4;
    let (mut s, mut c) = (_mm256_setzero_pd(), _mm256_setzero_pd());
    for j in (0..body).step_by(4) {
        prefetch_columns(y, seg, j);
        // SAFETY: j + 4 ≤ body ≤ seg, checked length above.
        let col = unsafe { load_columns(y, seg, j) };
        for v in col {
            neumaier4(&mut s, &mut c, v);
        }
    }
    let (mut sv, mut cv) = ([0.0f64; GROUP], [0.0f64; GROUP]);
    // SAFETY: two 4-double arrays, unaligned stores.
    unsafe {
        _mm256_storeu_pd(sv.as_mut_ptr(), s);
        _mm256_storeu_pd(cv.as_mut_ptr(), c);
    }
    let mut sums = lanes_of(sv, cv);
    sums_from(y, seg, body, &mut sums);
    sums
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn segment_phase_avx2(
    y: &[f64],
    seg: usize,
    mean: f64,
    dt: f64,
    state: [(f64, f64); GROUP],
    out: &mut [f64],
) {
    use std::arch::x86_64::*;
    assert!(y.len() >= GROUP * seg && out.len() == y.len());
    let body = seg / 4 * 4;
    let mut s = _mm256_set_pd(state[3].0, state[2].0, state[1].0, state[0].0);
    let mut c = _mm256_set_pd(state[3].1, state[2].1, state[1].1, state[0].1);
    let (mv, dv) = (_mm256_set1_pd(mean), _mm256_set1_pd(dt));
    for j in (0..body).step_by(4) {
        prefetch_columns(y, seg, j);
        // SAFETY: j + 4 ≤ body ≤ seg, checked length above.
        let col = unsafe { load_columns(y, seg, j) };
        let phase = col.map(|v| {
            neumaier4(&mut s, &mut c, _mm256_sub_pd(v, mv));
            _mm256_mul_pd(_mm256_add_pd(s, c), dv)
        });
        for (q, r) in transpose4(phase).into_iter().enumerate() {
            // SAFETY: q·seg + j + 4 ≤ GROUP·seg ≤ out.len().
            unsafe { _mm256_storeu_pd(out.as_mut_ptr().add(q * seg + j), r) };
        }
    }
    let (mut sv, mut cv) = ([0.0f64; GROUP], [0.0f64; GROUP]);
    // SAFETY: two 4-double arrays, unaligned stores.
    unsafe {
        _mm256_storeu_pd(sv.as_mut_ptr(), s);
        _mm256_storeu_pd(cv.as_mut_ptr(), c);
    }
    phase_from(y, seg, body, mean, dt, lanes_of(sv, cv), out);
}

/// Writes the phase of rate samples `y` (interval `dt`) into `out` (length `y.len() + 1`),
/// with the mean rate removed. Two passes (mean, running sum), each over eight segments
/// of the record at once (two threads of four compensated chains); no allocation.
pub fn phase_from_rate_into(y: &[f64], dt: f64, out: &mut [f64]) -> Result<(), WaveletError> {
    check_dt(dt)?;
    if out.len() != y.len() + 1 {
        return Err(WaveletError::InvalidArgument {
            name: "out.len()",
            value: out.len() as f64,
            reason: format!(
                "the phase of {} rate samples has {} points",
                y.len(),
                y.len() + 1
            ),
        });
    }
    let n = y.len();
    let seg = n / CHAINS;
    let (y_lo, y_hi) = y.split_at(GROUP * seg);
    let (lo, hi) = both(n, || segment_sums(y_lo, seg), || segment_sums(y_hi, seg));
    let sums: [(f64, f64); CHAINS] =
        std::array::from_fn(|q| if q < GROUP { lo[q] } else { hi[q - GROUP] });
    let (mut total, mut comp) = (0.0f64, 0.0f64);
    for &(s, c) in &sums {
        neumaier(&mut total, &mut comp, s);
        comp += c;
    }
    let total = total + comp;
    // A non-finite sample makes the sum non-finite: only then search for it (saves a pass).
    if !total.is_finite() {
        check_finite(y)?;
        return Err(WaveletError::InvalidArgument {
            name: "rate samples",
            value: total,
            reason: "their sum overflows f64; rescale the data (e.g. change its unit)".into(),
        });
    }
    let mean = if y.is_empty() { 0.0 } else { total / n as f64 };
    // Phase at the start of each segment: Σ (y − ȳ) over the segments before it. Each
    // segment's Σ(y − ȳ) = (s + c) − L·ȳ is formed without cancellation error: L·ȳ is split
    // exactly into p + e (fused multiply-add), and s − p is exact (Sterbenz: s ≈ p).
    let mut state = [(0.0f64, 0.0f64); CHAINS];
    for q in 1..CHAINS {
        let (s, c) = sums[q - 1];
        let len = seg as f64;
        let p = len * mean;
        let e = len.mul_add(mean, -p);
        let (mut hi, mut lo) = state[q - 1];
        neumaier(&mut hi, &mut lo, s - p);
        lo += c - e;
        state[q] = (hi, lo);
    }
    out[0] = 0.0;
    let (out_lo, out_hi) = out[1..].split_at_mut(GROUP * seg);
    let first: [(f64, f64); GROUP] = std::array::from_fn(|q| state[q]);
    let second: [(f64, f64); GROUP] = std::array::from_fn(|q| state[GROUP + q]);
    both(
        n,
        || segment_phase(y_lo, seg, mean, dt, first, out_lo),
        || segment_phase(y_hi, seg, mean, dt, second, out_hi),
    );
    Ok(())
}

/// Phase samples minus their first value only (the mean rate kept), for the
/// time-interval-error kinds (MTIE, TIE rms), which — unlike every variance here — see a
/// frequency offset in phase data (as allantools and Stable32 compute them; for rate data
/// allantools removes the mean rate before integrating, and so does [`to_phase`]).
pub fn phase_undetrended(x: &[f64]) -> Result<Vec<f64>, WaveletError> {
    check_finite(x)?;
    let first = x.first().copied().unwrap_or(0.0);
    Ok(x.iter().map(|v| v - first).collect())
}

/// Writes phase samples `x` into `out` (same length) minus the line through the first and
/// last points (offset and mean rate). Does not allocate.
pub fn phase_detrended_into(x: &[f64], out: &mut [f64]) -> Result<(), WaveletError> {
    check_finite(x)?;
    if out.len() != x.len() {
        return Err(WaveletError::InvalidArgument {
            name: "out.len()",
            value: out.len() as f64,
            reason: format!("must equal the number of phase samples ({})", x.len()),
        });
    }
    let Some((&first, &last)) = x.first().zip(x.last()) else {
        return Ok(());
    };
    let slope = if x.len() > 1 {
        (last - first) / (x.len() - 1) as f64
    } else {
        0.0
    };
    for (k, (o, &v)) in out.iter_mut().zip(x).enumerate() {
        *o = (v - first) - slope * k as f64;
    }
    Ok(())
}

/// Phase series of `data` (rate or phase) as a new vector; see [`phase_from_rate_into`].
pub fn to_phase(data: &[f64], data_type: DataType, dt: f64) -> Result<Vec<f64>, WaveletError> {
    let mut out = Vec::new();
    to_phase_into(data, data_type, dt, &mut out)?;
    Ok(out)
}

/// [`to_phase`] into `out`, resized to the phase length; its allocation is kept when it
/// has room (a workspace reused across records). Every point is written before it is
/// read, so the old contents never show, and no zeroing pass is made over the part of
/// `out` that already held points.
pub fn to_phase_into(
    data: &[f64],
    data_type: DataType,
    dt: f64,
    out: &mut Vec<f64>,
) -> Result<(), WaveletError> {
    check_dt(dt)?;
    let len = match data_type {
        DataType::Rate => data.len() + 1,
        DataType::Phase => data.len(),
    };
    if out.capacity() < len {
        *out = zeroed_buffer(len);
    } else if out.len() >= len {
        out.truncate(len);
    } else {
        out.resize(len, 0.0);
    }
    match data_type {
        DataType::Rate => phase_from_rate_into(data, dt, out),
        DataType::Phase => phase_detrended_into(data, out),
    }
}

/// Buffers from this many bytes on are asked for transparent huge pages.
const HUGE_MIN_BYTES: usize = 4 << 20;

/// A zeroed buffer of `len` points for a whole-record series (phase, averaging pyramid).
///
/// Why: a fresh 80 MB buffer (10⁷ points) is mapped by the allocator and faults in 4 KiB
/// page by page on first write — 20 000 faults, with their zeroing and accounting, cost
/// more than the phase pass itself. On Linux the page-aligned interior of a large
/// buffer is advised `MADV_HUGEPAGE` before it is touched, so it faults in 2 MiB pages
/// (512× fewer faults, and fewer TLB misses for the estimators' far-apart windows). The
/// advice changes neither contents nor validity of the memory; if the kernel refuses it
/// (THP disabled) nothing changes.
pub(crate) fn zeroed_buffer(len: usize) -> Vec<f64> {
    let mut v = vec![0.0f64; len];
    let bytes = len * std::mem::size_of::<f64>();
    if bytes >= HUGE_MIN_BYTES {
        advise_huge_pages(v.as_mut_ptr().cast(), bytes);
    }
    v
}

/// An empty vector with room for `len` values, advised like [`zeroed_buffer`], for a
/// series written once by `extend` (no zeroing pass first).
pub(crate) fn huge_buffer<T>(len: usize) -> Vec<T> {
    let mut v: Vec<T> = Vec::with_capacity(len);
    let bytes = len * std::mem::size_of::<T>();
    if bytes >= HUGE_MIN_BYTES {
        advise_huge_pages(v.as_mut_ptr().cast(), bytes);
    }
    v
}

/// `madvise(MADV_HUGEPAGE)` on the whole pages inside `[p, p + len)`; the result is
/// ignored (the call is advisory).
#[cfg(target_os = "linux")]
fn advise_huge_pages(p: *mut u8, len: usize) {
    // SAFETY: sysconf has no memory preconditions.
    let page = match unsafe { libc::sysconf(libc::_SC_PAGESIZE) } {
        n if n > 0 => n as usize,
        _ => return,
    };
    let start = (p as usize).div_ceil(page) * page;
    let end = (p as usize + len) / page * page;
    if end <= start {
        return;
    }
    // SAFETY: MADV_HUGEPAGE only sets a flag on the mapping of whole pages owned by this
    // buffer; it reads or writes no user memory and cannot invalidate it.
    unsafe {
        libc::madvise(start as *mut libc::c_void, end - start, libc::MADV_HUGEPAGE);
    }
}

#[cfg(not(target_os = "linux"))]
fn advise_huge_pages(_p: *mut u8, _len: usize) {}

pub(crate) fn check_dt(dt: f64) -> Result<(), WaveletError> {
    if dt.is_finite() && dt > 0.0 {
        Ok(())
    } else {
        Err(WaveletError::InvalidArgument {
            name: "dt",
            value: dt,
            reason: "the sampling interval must be a positive number of seconds".into(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rate_phase_removes_mean() {
        let p = to_phase(&[1.0, 3.0, 2.0], DataType::Rate, 0.5).unwrap();
        assert_eq!(p.len(), 4);
        assert!((p[1] + 0.5).abs() < 1e-15 && (p[2] - 0.0).abs() < 1e-15 && p[3].abs() < 1e-15);
    }

    #[test]
    fn vector_chains_equal_portable_bit_for_bit() {
        // The AVX2 lanes must reproduce the scalar chains exactly: segment lengths with
        // and without a 4-sample tail, a remainder, mixed magnitudes (both select arms).
        let y: Vec<f64> = (0..4 * 103 + 3)
            .map(|k| ((k * 7919) % 1009) as f64 * 1e-3 - 0.4 + if k % 97 == 0 { 1e6 } else { 0.0 })
            .collect();
        for seg in [0, 1, 4, 7, 100, 103] {
            let state = [(0.5, 1e-17), (-3.0, 0.0), (1e6, -2e-11), (0.0, 0.0)];
            let mut sums = [(0.0, 0.0); GROUP];
            sums_from(&y, seg, 0, &mut sums);
            let mut expect = vec![0.0; y.len()];
            phase_from(&y, seg, 0, 0.1, 0.01, state, &mut expect);
            let mut got = vec![0.0; y.len()];
            segment_phase(&y, seg, 0.1, 0.01, state, &mut got);
            let fast = segment_sums(&y, seg);
            for q in 0..GROUP {
                assert_eq!(
                    fast[q].0.to_bits(),
                    sums[q].0.to_bits(),
                    "seg {seg}, chain {q}"
                );
                assert_eq!(
                    fast[q].1.to_bits(),
                    sums[q].1.to_bits(),
                    "seg {seg}, chain {q}"
                );
            }
            for (k, (g, e)) in got.iter().zip(&expect).enumerate() {
                assert_eq!(g.to_bits(), e.to_bits(), "seg {seg}, k = {k}");
            }
        }
    }

    #[test]
    fn large_buffer_is_zeroed_and_writable() {
        // Above HUGE_MIN_BYTES (advised huge pages): still len zeros, every page writable.
        let n = (HUGE_MIN_BYTES / 8) * 2 + 3;
        let mut v = zeroed_buffer(n);
        assert_eq!(v.len(), n);
        assert!(v.iter().all(|&x| x == 0.0));
        for (k, x) in v.iter_mut().enumerate().step_by(512) {
            *x = k as f64;
        }
        assert_eq!(v[n - 1 - (n - 1) % 512], (n - 1 - (n - 1) % 512) as f64);
    }

    #[test]
    fn reused_buffers_give_the_same_phase() {
        // A reused buffer (stale contents, longer or shorter than needed) must give the
        // phase of a fresh one, bit for bit, for rate and phase data.
        let y: Vec<f64> = (0..(HUGE_MIN_BYTES / 8) + 77)
            .map(|k| ((k * 7919) % 1009) as f64 * 1e-3 + 5.0)
            .collect();
        let fresh = |d: &[f64], t| {
            let mut v = Vec::new();
            to_phase_into(d, t, 0.5, &mut v).unwrap();
            v
        };
        for t in [DataType::Rate, DataType::Phase] {
            let expect_long = fresh(&y, t);
            let expect_short = fresh(&y[..1000], t);
            let mut stale = vec![f64::NAN; y.len() + 5];
            to_phase_into(&y[..1000], t, 0.5, &mut stale).unwrap();
            assert_eq!(stale.len(), expect_short.len());
            assert!(
                stale
                    .iter()
                    .zip(&expect_short)
                    .all(|(a, b)| a.to_bits() == b.to_bits())
            );
            to_phase_into(&y, t, 0.5, &mut stale).unwrap();
            assert!(
                stale
                    .iter()
                    .zip(&expect_long)
                    .all(|(a, b)| a.to_bits() == b.to_bits())
            );
        }
    }

    #[test]
    fn bad_inputs() {
        assert!(matches!(
            to_phase(&[1.0, f64::NAN], DataType::Rate, 1.0),
            Err(WaveletError::NonFinite { index: 1, .. })
        ));
        assert!(matches!(
            to_phase(&[1.0], DataType::Phase, 0.0),
            Err(WaveletError::InvalidArgument { name: "dt", .. })
        ));
    }
}
