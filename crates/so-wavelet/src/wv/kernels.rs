//! Hot loops of the in-memory wavelet-variance engine (`blocked.rs`): portable, AVX2+FMA and
//! AVX-512, chosen at run time by [`Kernels::detect`].
//!
//! The prefix scans (segments of [`SEG`] samples, groups of eight with one association) and
//! the `next` outputs are bit-identical in every version. The energies are sums of squares accumulated in fixed
//! lanes (16 lanes for the portable and AVX2 differences, 32 for AVX-512; 4 per level for
//! the portable and AVX2 group sums, 8 for AVX-512) with fused multiply-adds in the SIMD
//! versions, so the versions differ by rounding only (≈ 1e-16 relative, tested at 1e-13).

/// Block length of [`Kernels::prefix_block`].
pub(super) const SCAN: usize = 256;
/// Segments of a prefix row: each is scanned from its own zero (no carry between them).
pub(super) const SEGS: usize = 4;
/// Segment length (samples).
pub(super) const SEG: usize = SCAN / SEGS;
/// Most levels [`Kernels::group_energies`] takes at once.
pub(super) const MAX_GROUP: usize = 9;

/// The kernel set: portable or AVX2 (only constructed after run-time detection).
#[derive(Debug, Clone, Copy)]
pub(super) struct Kernels {
    avx2: bool,
    /// AVX-512F (implies `avx2` here: only set together).
    avx512: bool,
}

impl Kernels {
    /// The widest set the CPU has.
    pub(super) fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            let avx2 =
                std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma");
            Kernels {
                avx2,
                avx512: avx2 && std::is_x86_feature_detected!("avx512f"),
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            Kernels {
                avx2: false,
                avx512: false,
            }
        }
    }

    /// AVX2 and FMA are available (checked at run time by [`Kernels::detect`]).
    #[inline(always)]
    pub(super) fn avx2(self) -> bool {
        self.avx2
    }

    /// The portable kernels (for tests comparing the versions).
    #[cfg(test)]
    fn portable() -> Self {
        Kernels {
            avx2: false,
            avx512: false,
        }
    }

    /// At most AVX2 (for tests comparing the versions).
    #[cfg(test)]
    fn at_most_avx2(self) -> Self {
        Kernels {
            avx512: false,
            ..self
        }
    }

    /// `next = new + old` (if given) and returns Σ (new − old)².
    #[inline(always)]
    pub(super) fn diff_energy(self, new: &[f64], old: &[f64], next: Option<&mut [f64]>) -> f64 {
        self.diff_energy_impl::<false>(new, old, 0.0, next)
    }

    /// [`diff_energy`](Self::diff_energy) of `new − shift` and `old − shift` (the first level,
    /// read straight from the samples; the same bits as shifting first).
    #[inline(always)]
    pub(super) fn shifted_diff_energy(
        self,
        new: &[f64],
        old: &[f64],
        shift: f64,
        next: Option<&mut [f64]>,
    ) -> f64 {
        self.diff_energy_impl::<true>(new, old, shift, next)
    }

    #[inline(always)]
    fn diff_energy_impl<const SHIFTED: bool>(
        self,
        new: &[f64],
        old: &[f64],
        shift: f64,
        next: Option<&mut [f64]>,
    ) -> f64 {
        assert!(new.len() == old.len() && next.as_ref().is_none_or(|x| x.len() == new.len()));
        match next {
            Some(next) => self.diff_energy_isa::<SHIFTED, true>(new, old, shift, next),
            None => self.diff_energy_isa::<SHIFTED, false>(new, old, shift, &mut []),
        }
    }

    /// The chosen instruction set's Σ (new − old)², storing `new + old` into `next` (as long
    /// as `new`) iff `STORE` (one loop per version, the store compiled in or out).
    #[inline(always)]
    fn diff_energy_isa<const SHIFTED: bool, const STORE: bool>(
        self,
        new: &[f64],
        old: &[f64],
        shift: f64,
        next: &mut [f64],
    ) -> f64 {
        #[cfg(target_arch = "x86_64")]
        if self.avx512 {
            // SAFETY: AVX-512F was detected at run time (the only way to set `avx512`);
            // lengths asserted by the caller.
            return unsafe { avx512::diff_energy::<SHIFTED, STORE>(new, old, shift, next) };
        }
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: AVX2 and FMA were detected at run time (the only way to set `avx2`);
            // lengths asserted by the caller.
            return unsafe { avx2::diff_energy::<SHIFTED, STORE>(new, old, shift, next) };
        }
        portable::diff_energy::<SHIFTED, STORE>(new, old, shift, next)
    }

    /// `next = new + old` only (a fine tile's halo, whose energy is not summed): the bits of
    /// [`diff_energy`](Self::diff_energy)'s `next` at a third of its arithmetic.
    #[inline(always)]
    pub(super) fn pair_sum(self, new: &[f64], old: &[f64], next: &mut [f64]) {
        self.pair_sum_impl::<false>(new, old, 0.0, next);
    }

    /// [`pair_sum`](Self::pair_sum) of `new − shift` and `old − shift` (the first level).
    #[inline(always)]
    pub(super) fn shifted_pair_sum(self, new: &[f64], old: &[f64], shift: f64, next: &mut [f64]) {
        self.pair_sum_impl::<true>(new, old, shift, next);
    }

    #[inline(always)]
    fn pair_sum_impl<const SHIFTED: bool>(
        self,
        new: &[f64],
        old: &[f64],
        shift: f64,
        next: &mut [f64],
    ) {
        assert!(new.len() == old.len() && next.len() == new.len());
        #[cfg(target_arch = "x86_64")]
        if self.avx512 {
            // SAFETY: AVX-512F was detected at run time; lengths asserted above.
            return unsafe { avx512::pair_sum::<SHIFTED>(new, old, shift, next) };
        }
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: AVX2 was detected at run time; lengths asserted above.
            return unsafe { avx2::pair_sum::<SHIFTED>(new, old, shift, next) };
        }
        portable::pair_sum::<SHIFTED>(new, old, shift, next);
    }

    /// The within-row energies of up to [`MAX_GROUP`] coarse levels at one block, in one
    /// sweep: `out[q] = Σ_r (rows[0][r] + (rows[q+2][r] − 2·rows[q+1][r]))²`, where `rows[0]`
    /// is the current segment-local prefix row and `rows[p]` the row 2^(p−1) visits back
    /// (each row is read once for all levels). The level's constants are added outside
    /// (`blocked.rs`, by expanding the square). Four accumulator lanes per level
    /// (lane = r mod 4).
    #[inline(always)]
    pub(super) fn group_energies(self, rows: &[&[f64]], out: &mut [f64]) {
        let levels = out.len();
        assert!(levels <= MAX_GROUP && rows.len() == levels + 2 && out.len() == levels);
        let n = rows[0].len();
        assert!(rows.iter().all(|r| r.len() == n));
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            macro_rules! dispatch {
                ($isa:ident: $($k:literal)*) => {
                    match levels {
                        // SAFETY: the instruction set was detected; lengths asserted above.
                        $($k => unsafe { $isa::group_energies::<$k>(rows, out) },)*
                        _ => {}
                    }
                };
            }
            if self.avx512 {
                dispatch!(avx512: 1 2 3 4 5 6 7 8 9);
            } else {
                dispatch!(avx2: 1 2 3 4 5 6 7 8 9);
            }
            return;
        }
        portable::group_energies(rows, out);
    }

    /// Segment-local prefix sums of a full block of [`SCAN`] samples:
    /// `row[r] = Σ_{s0 ≤ i ≤ r} (src[i] − shift)` with s0 = SEG·⌊r/SEG⌋, and returns the
    /// segment origins `o[s] = Σ_{i < s·SEG} (src[i] − shift)` (o\[0\] = 0), so that the block
    /// prefix is `o[r / SEG] + row[r]` in exact arithmetic. The four segments are scanned
    /// side by side (one running carry each, no fix-up pass): each group of eight is a
    /// Hillis–Steele scan (steps of 1, 2 and 4 lanes) plus the carry;
    /// o = \[0, T₀, T₀ + T₁, (T₀ + T₁) + T₂\] from the segment totals T. Also returns the
    /// segment sums Σ_r row\[r\] (eight lanes, lane = r mod 8, reduced as in [`lane_sum`]).
    #[inline(always)]
    pub(super) fn prefix_block(
        self,
        src: &[f64],
        shift: f64,
        row: &mut [f64],
    ) -> ([f64; SEGS], [f64; SEGS]) {
        assert!(src.len() == SCAN && row.len() == SCAN);
        #[cfg(target_arch = "x86_64")]
        if self.avx512 {
            // SAFETY: AVX-512F was detected; both slices have SCAN elements (asserted).
            let (t, sums) = unsafe { avx512::prefix_block(src, shift, row) };
            return (origins(t), sums);
        }
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: as above; both slices have SCAN elements (asserted).
            let (t, sums) = unsafe { avx2::prefix_block(src, shift, row) };
            return (origins(t), sums);
        }
        let (t, sums) = portable::prefix_block(src, shift, row);
        (origins(t), sums)
    }
}

/// Σ of eight lanes in the fixed tree ((0 + 4) + (1 + 5)) + ((2 + 6) + (3 + 7)).
#[inline(always)]
pub(super) fn lane_sum(l: &[f64; 8]) -> f64 {
    ((l[0] + l[4]) + (l[1] + l[5])) + ((l[2] + l[6]) + (l[3] + l[7]))
}

/// Segment origins from the segment totals (one association for every version).
#[inline(always)]
fn origins(t: [f64; SEGS]) -> [f64; SEGS] {
    let mut o = [0.0; SEGS];
    for s in 1..SEGS {
        o[s] = if s == 1 { t[0] } else { o[s - 1] + t[s - 1] };
    }
    o
}

/// Σ of the sixteen lanes in the fixed tree ((l + l+4) + (l+8 + l+12)), then (0 + 1) + (2 + 3).
#[inline(always)]
fn reduce(acc: &[f64; 16]) -> f64 {
    let mut v = [0.0; 4];
    for (l, o) in v.iter_mut().enumerate() {
        *o = (acc[l] + acc[l + 4]) + (acc[l + 8] + acc[l + 12]);
    }
    (v[0] + v[1]) + (v[2] + v[3])
}

mod portable {
    use super::{SEG, SEGS, lane_sum, reduce};

    #[inline(always)]
    pub(super) fn diff_energy<const SHIFTED: bool, const STORE: bool>(
        new: &[f64],
        old: &[f64],
        shift: f64,
        next: &mut [f64],
    ) -> f64 {
        let sh = |v: f64| if SHIFTED { v - shift } else { v };
        // As long as `new` when storing: no bounds check in the loop.
        let next = if STORE { &mut next[..new.len()] } else { next };
        let mut acc = [0.0f64; 16];
        for (i, (&a, &b)) in new.iter().zip(old).enumerate() {
            let (a, b) = (sh(a), sh(b));
            let d = a - b;
            acc[i % 16] += d * d;
            if STORE {
                next[i] = a + b;
            }
        }
        reduce(&acc)
    }

    #[inline(always)]
    pub(super) fn pair_sum<const SHIFTED: bool>(
        new: &[f64],
        old: &[f64],
        shift: f64,
        next: &mut [f64],
    ) {
        for ((o, &a), &b) in next.iter_mut().zip(new).zip(old) {
            *o = if SHIFTED {
                (a - shift) + (b - shift)
            } else {
                a + b
            };
        }
    }

    #[inline(always)]
    pub(super) fn group_energies(rows: &[&[f64]], out: &mut [f64]) {
        let a = rows[0];
        for (q, o) in out.iter_mut().enumerate() {
            let (b, c) = (rows[q + 1], rows[q + 2]);
            let mut lanes = [0.0f64; 4];
            for (r, ((&a, &b), &c)) in a.iter().zip(b).zip(c).enumerate() {
                let e = a + (c - 2.0 * b);
                lanes[r % 4] += e * e;
            }
            *o = (lanes[0] + lanes[1]) + (lanes[2] + lanes[3]);
        }
    }

    /// Hillis–Steele scan of eight values: steps of 1, 2 and 4 lanes.
    #[inline(always)]
    fn scan8(v: [f64; 8]) -> [f64; 8] {
        let mut s1 = v;
        for i in 1..8 {
            s1[i] = v[i] + v[i - 1];
        }
        let mut s2 = s1;
        for i in 2..8 {
            s2[i] = s1[i] + s1[i - 2];
        }
        let mut s3 = s2;
        for i in 4..8 {
            s3[i] = s2[i] + s2[i - 4];
        }
        s3
    }

    #[inline(always)]
    pub(super) fn prefix_block(
        src: &[f64],
        shift: f64,
        row: &mut [f64],
    ) -> ([f64; SEGS], [f64; SEGS]) {
        let mut carry = [0.0f64; SEGS];
        let mut lanes = [[0.0f64; 8]; SEGS];
        for g in 0..SEG / 8 {
            for (s, cs) in carry.iter_mut().enumerate() {
                let i = s * SEG + 8 * g;
                let mut v = [0.0; 8];
                for (vl, &x) in v.iter_mut().zip(&src[i..i + 8]) {
                    *vl = x - shift;
                }
                for ((o, p), l) in row[i..i + 8].iter_mut().zip(scan8(v)).zip(&mut lanes[s]) {
                    *o = p + *cs;
                    *l += *o;
                }
                *cs = row[i + 7];
            }
        }
        (carry, lanes.map(|l| lane_sum(&l)))
    }
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{MAX_GROUP, SCAN, SEG, SEGS, lane_sum, reduce};
    use std::arch::x86_64::*;

    #[target_feature(enable = "avx2")]
    fn store_lanes(acc: &mut [f64; 16], v: [__m256d; 4]) {
        for (u, vu) in v.into_iter().enumerate() {
            let lanes: &mut [f64; 4] = (&mut acc[4 * u..4 * u + 4]).try_into().expect("4 lanes");
            // SAFETY: `lanes` is 4 f64 long.
            unsafe { _mm256_storeu_pd(lanes.as_mut_ptr(), vu) };
        }
    }

    /// # Safety
    /// AVX2 and FMA must be available; `old` (and `next` if `STORE`) as long as `new`.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn diff_energy<const SHIFTED: bool, const STORE: bool>(
        new: &[f64],
        old: &[f64],
        shift: f64,
        next: &mut [f64],
    ) -> f64 {
        let sh = |v: f64| if SHIFTED { v - shift } else { v };
        let sv = _mm256_set1_pd(shift);
        let load = |p: *const f64| {
            // SAFETY: callers pass pointers with 4 readable f64.
            let v = unsafe { _mm256_loadu_pd(p) };
            if SHIFTED { _mm256_sub_pd(v, sv) } else { v }
        };
        let n = new.len().min(old.len());
        assert!(!STORE || next.len() >= n);
        let n16 = n / 16 * 16;
        let (np, op, xp) = (new.as_ptr(), old.as_ptr(), next.as_mut_ptr());
        let mut v = [_mm256_setzero_pd(); 4];
        let mut acc = [0.0f64; 16];
        let mut i = 0;
        while i < n16 {
            for (u, vu) in v.iter_mut().enumerate() {
                // SAFETY: i + 4u + 4 ≤ n16 ≤ the length of `new`, `old` and (if STORE) `next`.
                unsafe {
                    let a = load(np.add(i + 4 * u));
                    let b = load(op.add(i + 4 * u));
                    let d = _mm256_sub_pd(a, b);
                    *vu = _mm256_fmadd_pd(d, d, *vu);
                    if STORE {
                        _mm256_storeu_pd(xp.add(i + 4 * u), _mm256_add_pd(a, b));
                    }
                }
            }
            i += 16;
        }
        store_lanes(&mut acc, v);
        for i in n16..n {
            let (a, b) = (sh(new[i]), sh(old[i]));
            let d = a - b;
            acc[i % 16] += d * d;
            if STORE {
                next[i] = a + b;
            }
        }
        reduce(&acc)
    }

    /// # Safety
    /// AVX2 must be available; `old` and `next` are as long as `new`.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn pair_sum<const SHIFTED: bool>(
        new: &[f64],
        old: &[f64],
        shift: f64,
        next: &mut [f64],
    ) {
        let n = new.len().min(old.len()).min(next.len());
        let n4 = n / 4 * 4;
        let sv = _mm256_set1_pd(shift);
        let (np, op, xp) = (new.as_ptr(), old.as_ptr(), next.as_mut_ptr());
        let mut i = 0;
        while i < n4 {
            // SAFETY: i + 4 ≤ n4 ≤ every slice's length.
            unsafe {
                let (mut a, mut b) = (_mm256_loadu_pd(np.add(i)), _mm256_loadu_pd(op.add(i)));
                if SHIFTED {
                    (a, b) = (_mm256_sub_pd(a, sv), _mm256_sub_pd(b, sv));
                }
                _mm256_storeu_pd(xp.add(i), _mm256_add_pd(a, b));
            }
            i += 4;
        }
        super::portable::pair_sum::<SHIFTED>(&new[n4..n], &old[n4..n], shift, &mut next[n4..n]);
    }

    /// # Safety
    /// AVX2 and FMA must be available; `rows.len() == K + 2`, `out.len() == K`, all rows of
    /// one length.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn group_energies<const K: usize>(rows: &[&[f64]], out: &mut [f64]) {
        let n = rows[0].len();
        let n4 = n / 4 * 4;
        let two = _mm256_set1_pd(2.0);
        let mut ptr = [std::ptr::null::<f64>(); MAX_GROUP + 2];
        for (p, r) in ptr.iter_mut().zip(rows) {
            *p = r.as_ptr();
        }
        let mut acc = [_mm256_setzero_pd(); K];
        let mut i = 0;
        while i < n4 {
            // SAFETY: i + 4 ≤ n4 ≤ every row's length; ptr[0..K + 2] are the rows.
            unsafe {
                let a = _mm256_loadu_pd(ptr[0].add(i));
                let mut b = _mm256_loadu_pd(ptr[1].add(i));
                for q in 0..K {
                    let c = _mm256_loadu_pd(ptr[q + 2].add(i));
                    // c − 2b: 2b is exact, so the fused form rounds like the portable one.
                    let e = _mm256_add_pd(a, _mm256_fnmadd_pd(two, b, c));
                    acc[q] = _mm256_fmadd_pd(e, e, acc[q]);
                    b = c;
                }
            }
            i += 4;
        }
        for q in 0..K {
            let mut lanes = [0.0f64; 4];
            // SAFETY: `lanes` holds 4 f64.
            unsafe { _mm256_storeu_pd(lanes.as_mut_ptr(), acc[q]) };
            let (a, b, c) = (rows[0], rows[q + 1], rows[q + 2]);
            for r in n4..n {
                let e = a[r] + (c[r] - 2.0 * b[r]);
                lanes[r % 4] += e * e;
            }
            out[q] = (lanes[0] + lanes[1]) + (lanes[2] + lanes[3]);
        }
    }

    /// The segment scans of [`super::Kernels::prefix_block`]; returns the segment totals.
    ///
    /// # Safety
    /// AVX2 must be available; `src` and `row` have [`SCAN`] elements.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn prefix_block(
        src: &[f64],
        shift: f64,
        row: &mut [f64],
    ) -> ([f64; SEGS], [f64; SEGS]) {
        assert!(src.len() == SCAN && row.len() == SCAN);
        let (sp, rp) = (src.as_ptr(), row.as_mut_ptr());
        let sv = _mm256_set1_pd(shift);
        let zero = _mm256_setzero_pd();
        let mut carry = [zero; SEGS];
        let mut acc = [[zero; 2]; SEGS];
        for g in 0..SEG / 8 {
            for (s, cs) in carry.iter_mut().enumerate() {
                let i = s * SEG + 8 * g;
                // SAFETY: i + 8 ≤ SCAN. The eight values are v0 = lanes 0..4, v1 = 4..8; the
                // Hillis–Steele steps add the lanes 1, 2 and 4 below (zero below lane 0),
                // the same sums as the portable scan (adding a zero is exact).
                unsafe {
                    let v0 = _mm256_sub_pd(_mm256_loadu_pd(sp.add(i)), sv);
                    let v1 = _mm256_sub_pd(_mm256_loadu_pd(sp.add(i + 4)), sv);
                    let up0 =
                        _mm256_blend_pd::<0b0001>(_mm256_permute4x64_pd::<0b10_01_00_00>(v0), zero);
                    let up1 = _mm256_blend_pd::<0b0001>(
                        _mm256_permute4x64_pd::<0b10_01_00_00>(v1),
                        _mm256_permute4x64_pd::<0b11_11_11_11>(v0),
                    );
                    let a0 = _mm256_add_pd(v0, up0);
                    let a1 = _mm256_add_pd(v1, up1);
                    let b0 = _mm256_add_pd(a0, _mm256_permute2f128_pd::<0x08>(a0, a0));
                    let b1 = _mm256_add_pd(a1, _mm256_permute2f128_pd::<0x21>(a0, a1));
                    let c1 = _mm256_add_pd(b1, b0);
                    let o0 = _mm256_add_pd(b0, *cs);
                    let o1 = _mm256_add_pd(c1, *cs);
                    _mm256_storeu_pd(rp.add(i), o0);
                    _mm256_storeu_pd(rp.add(i + 4), o1);
                    *cs = _mm256_permute4x64_pd::<0b11_11_11_11>(o1);
                    acc[s][0] = _mm256_add_pd(acc[s][0], o0);
                    acc[s][1] = _mm256_add_pd(acc[s][1], o1);
                }
            }
        }
        let mut totals = [0.0f64; SEGS];
        let mut sums = [0.0f64; SEGS];
        for s in 0..SEGS {
            totals[s] = _mm256_cvtsd_f64(carry[s]);
            let mut l = [0.0f64; 8];
            // SAFETY: `l` holds 8 f64.
            unsafe {
                _mm256_storeu_pd(l.as_mut_ptr(), acc[s][0]);
                _mm256_storeu_pd(l.as_mut_ptr().add(4), acc[s][1]);
            }
            sums[s] = lane_sum(&l);
        }
        (totals, sums)
    }
}

#[cfg(target_arch = "x86_64")]
mod avx512 {
    use super::{MAX_GROUP, SCAN, SEG, SEGS, lane_sum};
    use std::arch::x86_64::*;

    /// 32 lanes (four registers), lane = index mod 32, reduced in a fixed tree.
    #[target_feature(enable = "avx512f")]
    fn reduce32(v: [__m512d; 4]) -> f64 {
        let s = _mm512_add_pd(_mm512_add_pd(v[0], v[1]), _mm512_add_pd(v[2], v[3]));
        _mm512_reduce_add_pd(s)
    }

    /// # Safety
    /// AVX-512F must be available; `old` (and `next` if `STORE`) as long as `new`.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn diff_energy<const SHIFTED: bool, const STORE: bool>(
        new: &[f64],
        old: &[f64],
        shift: f64,
        next: &mut [f64],
    ) -> f64 {
        let sh = |v: f64| if SHIFTED { v - shift } else { v };
        let sv = _mm512_set1_pd(shift);
        let load = |p: *const f64| {
            // SAFETY: callers pass pointers with 8 readable f64.
            let v = unsafe { _mm512_loadu_pd(p) };
            if SHIFTED { _mm512_sub_pd(v, sv) } else { v }
        };
        let n = new.len().min(old.len());
        assert!(!STORE || next.len() >= n);
        let n32 = n / 32 * 32;
        let (np, op, xp) = (new.as_ptr(), old.as_ptr(), next.as_mut_ptr());
        let mut v = [_mm512_setzero_pd(); 4];
        let mut tail = 0.0;
        let mut i = 0;
        while i < n32 {
            for (u, vu) in v.iter_mut().enumerate() {
                // SAFETY: i + 8u + 8 ≤ n32 ≤ the length of `new`, `old` and (if STORE) `next`.
                unsafe {
                    let a = load(np.add(i + 8 * u));
                    let b = load(op.add(i + 8 * u));
                    let d = _mm512_sub_pd(a, b);
                    *vu = _mm512_fmadd_pd(d, d, *vu);
                    if STORE {
                        _mm512_storeu_pd(xp.add(i + 8 * u), _mm512_add_pd(a, b));
                    }
                }
            }
            i += 32;
        }
        for i in n32..n {
            let (a, b) = (sh(new[i]), sh(old[i]));
            let d = a - b;
            tail += d * d;
            if STORE {
                next[i] = a + b;
            }
        }
        reduce32(v) + tail
    }

    /// # Safety
    /// AVX-512F must be available; `old` and `next` are as long as `new`.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn pair_sum<const SHIFTED: bool>(
        new: &[f64],
        old: &[f64],
        shift: f64,
        next: &mut [f64],
    ) {
        let n = new.len().min(old.len()).min(next.len());
        let sv = _mm512_set1_pd(shift);
        let (np, op, xp) = (new.as_ptr(), old.as_ptr(), next.as_mut_ptr());
        let mut i = 0;
        while i < n {
            // The last group of eight is masked (lanes past n are neither read nor written).
            let mask: __mmask8 = if n - i >= 8 {
                0xFF
            } else {
                (1u8 << (n - i)) - 1
            };
            // SAFETY: the masked lanes are below n, every slice's length.
            unsafe {
                let mut a = _mm512_maskz_loadu_pd(mask, np.add(i));
                let mut b = _mm512_maskz_loadu_pd(mask, op.add(i));
                if SHIFTED {
                    (a, b) = (_mm512_sub_pd(a, sv), _mm512_sub_pd(b, sv));
                }
                _mm512_mask_storeu_pd(xp.add(i), mask, _mm512_add_pd(a, b));
            }
            i += 8;
        }
    }

    /// # Safety
    /// AVX-512F must be available; `rows.len() == K + 2`, `out.len() == K`, all rows of one
    /// length.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn group_energies<const K: usize>(rows: &[&[f64]], out: &mut [f64]) {
        let n = rows[0].len();
        let n8 = n / 8 * 8;
        let two = _mm512_set1_pd(2.0);
        let mut ptr = [std::ptr::null::<f64>(); MAX_GROUP + 2];
        for (p, r) in ptr.iter_mut().zip(rows) {
            *p = r.as_ptr();
        }
        let mut acc = [_mm512_setzero_pd(); K];
        let mut i = 0;
        while i < n8 {
            // SAFETY: i + 8 ≤ n8 ≤ every row's length; ptr[0..K + 2] are the rows.
            unsafe {
                let a = _mm512_loadu_pd(ptr[0].add(i));
                let mut b = _mm512_loadu_pd(ptr[1].add(i));
                for q in 0..K {
                    let c = _mm512_loadu_pd(ptr[q + 2].add(i));
                    let e = _mm512_add_pd(a, _mm512_fnmadd_pd(two, b, c));
                    acc[q] = _mm512_fmadd_pd(e, e, acc[q]);
                    b = c;
                }
            }
            i += 8;
        }
        for q in 0..K {
            let (a, b, c) = (rows[0], rows[q + 1], rows[q + 2]);
            let mut tail = 0.0;
            for r in n8..n {
                let e = a[r] + (c[r] - 2.0 * b[r]);
                tail += e * e;
            }
            out[q] = _mm512_reduce_add_pd(acc[q]) + tail;
        }
    }

    /// The segment scans of [`super::Kernels::prefix_block`]; returns the segment totals.
    ///
    /// # Safety
    /// AVX-512F must be available; `src` and `row` have [`SCAN`] elements.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn prefix_block(
        src: &[f64],
        shift: f64,
        row: &mut [f64],
    ) -> ([f64; SEGS], [f64; SEGS]) {
        assert!(src.len() == SCAN && row.len() == SCAN);
        let (sp, rp) = (src.as_ptr(), row.as_mut_ptr());
        let sv = _mm512_set1_pd(shift);
        let mut acc = [_mm512_setzero_pd(); SEGS];
        // Lane i takes lane i − 1, i − 2, i − 4 (zero where that is below lane 0), lane 7.
        let up1 = _mm512_set_epi64(6, 5, 4, 3, 2, 1, 0, 0);
        let up2 = _mm512_set_epi64(5, 4, 3, 2, 1, 0, 0, 0);
        let up4 = _mm512_set_epi64(3, 2, 1, 0, 0, 0, 0, 0);
        let last = _mm512_set1_epi64(7);
        let mut carry = [_mm512_setzero_pd(); SEGS];
        for g in 0..SEG / 8 {
            for (s, cs) in carry.iter_mut().enumerate() {
                let i = s * SEG + 8 * g;
                // SAFETY: i + 8 ≤ SCAN. Adding the zeroed lanes is exact, so these are the
                // portable scan's sums.
                unsafe {
                    let v = _mm512_sub_pd(_mm512_loadu_pd(sp.add(i)), sv);
                    let a = _mm512_add_pd(v, _mm512_maskz_permutexvar_pd(0xFE, up1, v));
                    let b = _mm512_add_pd(a, _mm512_maskz_permutexvar_pd(0xFC, up2, a));
                    let c = _mm512_add_pd(b, _mm512_maskz_permutexvar_pd(0xF0, up4, b));
                    let o = _mm512_add_pd(c, *cs);
                    _mm512_storeu_pd(rp.add(i), o);
                    *cs = _mm512_permutexvar_pd(last, o);
                    acc[s] = _mm512_add_pd(acc[s], o);
                }
            }
        }
        let mut totals = [0.0f64; SEGS];
        let mut sums = [0.0f64; SEGS];
        for s in 0..SEGS {
            totals[s] = _mm_cvtsd_f64(_mm512_castpd512_pd128(carry[s]));
            let mut l = [0.0f64; 8];
            // SAFETY: `l` holds 8 f64.
            unsafe { _mm512_storeu_pd(l.as_mut_ptr(), acc[s]) };
            sums[s] = lane_sum(&l);
        }
        (totals, sums)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn data(n: usize, seed: u64) -> Vec<f64> {
        let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
        (0..n)
            .map(|_| {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                (s >> 11) as f64 / (1u64 << 53) as f64 * 1e3 - 400.0
            })
            .collect()
    }

    /// The detected kernels (AVX-512 and AVX2+FMA on this machine) give the portable prefix
    /// rows and outputs bit for bit and the portable energies to rounding (≤ 1000 squares
    /// summed in other lanes with one rounding instead of two: ≲ 1000·ε relative in the
    /// worst case, 1e-13 asserted), and all match a plain reference.
    #[test]
    fn avx2_and_portable_kernels_agree() {
        for fast in [Kernels::detect(), Kernels::detect().at_most_avx2()] {
            compare_with_portable(fast);
        }
    }

    fn compare_with_portable(fast: Kernels) {
        let slow = Kernels::portable();
        let close = |u: f64, v: f64| (u - v).abs() <= 1e-13 * v.abs();
        for n in [0usize, 1, 3, 7, 8, 9, 15, 16, 17, 255, 256, 1000] {
            let (a, b) = (data(n, 1), data(n, 2));
            let (mut n1, mut n2) = (vec![0.0; n], vec![0.0; n]);
            let e1 = fast.diff_energy(&a, &b, Some(&mut n1));
            let e2 = slow.diff_energy(&a, &b, Some(&mut n2));
            assert!(close(e1, e2), "n = {n}: {e1} vs {e2}");
            assert_eq!(n1, n2);
            assert_eq!(fast.diff_energy(&a, &b, None).to_bits(), e1.to_bits());
            let (sa, sb): (Vec<f64>, Vec<f64>) = (
                a.iter().map(|v| v + 1e6).collect(),
                b.iter().map(|v| v + 1e6).collect(),
            );
            let (mut n3, mut n4) = (vec![0.0; n], vec![0.0; n]);
            let f1 = fast.shifted_diff_energy(&sa, &sb, 1e6, Some(&mut n3));
            let f2 = slow.shifted_diff_energy(&sa, &sb, 1e6, Some(&mut n4));
            assert!(close(f1, f2), "n = {n}: {f1} vs {f2}");
            assert_eq!(n3, n4);
            let (mut p1, mut p2, mut p3) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            fast.pair_sum(&a, &b, &mut p1);
            slow.pair_sum(&a, &b, &mut p2);
            assert_eq!(p1, n1);
            assert_eq!(p2, n1);
            fast.shifted_pair_sum(&sa, &sb, 1e6, &mut p3);
            assert_eq!(p3, n3);
            slow.shifted_pair_sum(&sa, &sb, 1e6, &mut p3);
            assert_eq!(p3, n3);
            let plain: f64 = a.iter().zip(&b).map(|(x, y)| (x - y) * (x - y)).sum();
            assert!((e1 - plain).abs() <= 1e-13 * plain.abs().max(1.0));
        }
        for (n, levels) in [(0usize, 1usize), (3, 2), (256, 9), (255, 5), (17, 7)] {
            let rows: Vec<Vec<f64>> = (0..levels as u64 + 2).map(|s| data(n, 10 + s)).collect();
            let refs: Vec<&[f64]> = rows.iter().map(|r| r.as_slice()).collect();
            let (mut o1, mut o2) = (vec![0.0; levels], vec![0.0; levels]);
            fast.group_energies(&refs, &mut o1);
            slow.group_energies(&refs, &mut o2);
            for q in 0..levels {
                let plain: f64 = (0..n)
                    .map(|r| (rows[0][r] - 2.0 * rows[q + 1][r] + rows[q + 2][r]).powi(2))
                    .sum();
                assert!(
                    close(o1[q], o2[q]),
                    "n = {n}, q = {q}: {} vs {}",
                    o1[q],
                    o2[q]
                );
                assert!((o2[q] - plain).abs() <= 1e-13 * plain, "q = {q}");
            }
        }
        // Sums of ≤ 256 values of |y| ≤ 500: the scans' rounding is ≲ 256·ε·|y|·256 ≈ 1e-9.
        let src = data(SCAN, 4);
        let (mut r1, mut r2) = (vec![0.0; SCAN], vec![0.0; SCAN]);
        let (o1, s1) = fast.prefix_block(&src, 100.0, &mut r1);
        let (o2, s2) = slow.prefix_block(&src, 100.0, &mut r2);
        assert_eq!(r1, r2);
        assert_eq!(o1, o2);
        assert_eq!(s1, s2);
        for (s, &v) in s1.iter().enumerate() {
            let plain: f64 = r1[s * SEG..(s + 1) * SEG].iter().sum();
            assert!(
                (v - plain).abs() <= 1e-10 * plain.abs().max(1.0),
                "segment {s}"
            );
        }
        assert_eq!(o1[0], 0.0);
        let mut run = 0.0;
        for (i, v) in src.iter().enumerate() {
            run += v - 100.0;
            let p = o1[i / SEG] + r1[i];
            assert!((p - run).abs() <= 1e-9, "prefix {i}: {p} vs {run}");
        }
    }
}
