//! The staging of contacts in AVX-512 registers: eight grains or pairs at a time,
//! masks and compression to the front of a register, the same operations as the
//! one-at-a-time loops of [`crate::engine::staging`], so the same entries and bits (its
//! tests compare the two). Runs only where [`crate::engine::isa::Isa::detect`] reports
//! AVX-512.

/// Whether the staging can run in AVX-512 registers here.
pub(crate) fn available() -> bool {
    #[cfg(target_arch = "x86_64")]
    return x86::available();
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// The staging in AVX-512 registers.
#[cfg(target_arch = "x86_64")]
pub(crate) mod x86 {
    use crate::engine::contact::Worst;
    use crate::engine::geometry::TwoPlanes;
    use crate::engine::kernel::{Batch, CHUNK};
    use crate::math::{Real, Vec3};
    use std::arch::x86_64::*;

    /// Whether the processor has what [`stage_pairs`] needs.
    pub(super) fn available() -> bool {
        crate::engine::isa::Isa::detect() == crate::engine::isa::Isa::Avx512
    }

    /// Lane `t` of x, y or z (`c`) of eight springs stored x y z x y z … in three
    /// registers: indices into the first two registers, then into (that, third).
    const fn deinterleave(c: usize) -> ([i64; 8], [i64; 8]) {
        let (mut first, mut second) = ([0; 8], [0; 8]);
        let mut t = 0;
        while t < 8 {
            let at = 3 * t + c;
            if at < 16 {
                first[t] = at as i64;
                second[t] = t as i64;
            } else {
                second[t] = (8 + at - 16) as i64;
            }
            t += 1;
        }
        (first, second)
    }

    /// Stages the wall contacts of grains `i..i + 8` as [`stage_walls_one_by_one`](crate::engine::staging)
    /// does, if none of them is within its radius of the profiles' highest point (so
    /// that the profiles give no contact and no overlap): the two planes' candidates,
    /// (i, a), (i, b), (i + 1, a), …, computed lane by lane with the same operations
    /// (n·x − offset as glam's dot, then R − dist), the touching ones compressed to the
    /// batch's end; the worst seen in that order. Returns false, staging nothing, if
    /// some grain is that close.
    ///
    /// # Safety
    /// The processor must have AVX-512F, VL, BW and DQ, and BMI2; the batch must have
    /// room for sixteen entries.
    #[target_feature(enable = "avx512f,avx512vl,avx512dq,avx512bw,popcnt,bmi2")]
    pub(crate) unsafe fn stage_walls(
        b: &mut Batch,
        pos: &[Vec3],
        i: usize,
        r: Real,
        nw: usize,
        two: &TwoPlanes,
        worst: &mut Worst,
    ) -> bool {
        assert!(i + 8 <= pos.len() && b.len + 16 <= CHUNK);
        assert!((i + 8) * nw < i32::MAX as usize);
        let p: *const f64 = pos.as_ptr().add(i).cast();
        let s = [
            _mm512_loadu_pd(p),
            _mm512_loadu_pd(p.add(8)),
            _mm512_loadu_pd(p.add(16)),
        ];
        const IDX: [([i64; 8], [i64; 8]); 3] = [deinterleave(0), deinterleave(1), deinterleave(2)];
        let mut c = [_mm512_setzero_pd(); 3];
        for (to, (f, z)) in c.iter_mut().zip(IDX.iter()) {
            let f = _mm512_loadu_si512(f.as_ptr().cast());
            let z = _mm512_loadu_si512(z.as_ptr().cast());
            *to = _mm512_permutex2var_pd(_mm512_permutex2var_pd(s[0], f, s[1]), z, s[2]);
        }
        let [x, y, z] = c;
        let rv = _mm512_set1_pd(r);
        // The profiles' first test: p.z − R > z_max, for every grain.
        let far = _mm512_cmp_pd_mask::<_CMP_GT_OQ>(_mm512_sub_pd(z, rv), _mm512_set1_pd(two.z_max));
        if far != 0xff {
            return false;
        }
        // dist = n·x − offset, glam's dot: (nx x + ny y) + nz z; touching: 0 ≤ dist < R.
        // (No closure: see `stage_pairs`.)
        let mut touch = [(0u8, _mm512_setzero_pd()); 2];
        for (to, &(_, n, off)) in touch.iter_mut().zip(two.planes.iter()) {
            let dot = _mm512_add_pd(
                _mm512_add_pd(
                    _mm512_mul_pd(_mm512_set1_pd(n.x), x),
                    _mm512_mul_pd(_mm512_set1_pd(n.y), y),
                ),
                _mm512_mul_pd(_mm512_set1_pd(n.z), z),
            );
            let dist = _mm512_sub_pd(dot, _mm512_set1_pd(off));
            let m = _mm512_cmp_pd_mask::<_CMP_GE_OQ>(dist, _mm512_setzero_pd())
                & _mm512_cmp_pd_mask::<_CMP_LT_OQ>(dist, rv);
            *to = (m, _mm512_sub_pd(rv, dist));
        }
        let [(ma, oa), (mb, ob)] = touch;
        // The worst: only if some touching candidate beats it, in candidate order.
        let beat = _mm512_set1_pd(worst.overlap);
        let beats = _mm512_mask_cmp_pd_mask::<_CMP_GT_OQ>(ma, oa, beat)
            | _mm512_mask_cmp_pd_mask::<_CMP_GT_OQ>(mb, ob, beat);
        if beats != 0 {
            let (mut va, mut vb) = ([0.0; 8], [0.0; 8]);
            _mm512_storeu_pd(va.as_mut_ptr(), _mm512_maskz_mov_pd(ma, oa));
            _mm512_storeu_pd(vb.as_mut_ptr(), _mm512_maskz_mov_pd(mb, ob));
            for t in 0..8 {
                worst.see(va[t], i + t, true, two.planes[0].0);
                worst.see(vb[t], i + t, true, two.planes[1].0);
            }
        }
        // Candidates in (grain, wall) order: a and b interleaved, four grains a register.
        let lo = _mm512_setr_epi64(0, 8, 1, 9, 2, 10, 3, 11);
        let hi = _mm512_setr_epi64(4, 12, 5, 13, 6, 14, 7, 15);
        let (ma, mb) = (ma as u32, mb as u32);
        let masks = [
            (_pdep_u32(ma & 0xf, 0x55) | _pdep_u32(mb & 0xf, 0xaa)) as u8,
            (_pdep_u32(ma >> 4, 0x55) | _pdep_u32(mb >> 4, 0xaa)) as u8,
        ];
        let (wa, na) = (two.planes[0].0, two.planes[0].1);
        let (wb, nb) = (two.planes[1].0, two.planes[1].1);
        let normal = [
            _mm512_setr_pd(na.x, nb.x, na.x, nb.x, na.x, nb.x, na.x, nb.x),
            _mm512_setr_pd(na.y, nb.y, na.y, nb.y, na.y, nb.y, na.y, nb.y),
            _mm512_setr_pd(na.z, nb.z, na.z, nb.z, na.z, nb.z, na.z, nb.z),
        ];
        let (i32_, nw32) = (i as i32, nw as i32);
        let mut len = b.len;
        for (half, (idx, m)) in [lo, hi].into_iter().zip(masks).enumerate() {
            let e = len;
            let overlap = _mm512_permutex2var_pd(oa, idx, ob);
            _mm512_storeu_pd(
                b.overlap.as_mut_ptr().add(e),
                _mm512_maskz_compress_pd(m, overlap),
            );
            for (c, n) in normal.iter().enumerate() {
                _mm512_storeu_pd(b.d[c].as_mut_ptr().add(e), _mm512_maskz_compress_pd(m, *n));
            }
            let g = i32_ + 4 * half as i32;
            let slot = _mm256_setr_epi32(g, g, g + 1, g + 1, g + 2, g + 2, g + 3, g + 3);
            let key = _mm256_add_epi32(
                _mm256_mullo_epi32(slot, _mm256_set1_epi32(nw32)),
                _mm256_setr_epi32(
                    wa as i32, wb as i32, wa as i32, wb as i32, wa as i32, wb as i32, wa as i32,
                    wb as i32,
                ),
            );
            _mm256_storeu_si256(
                b.key.as_mut_ptr().add(e).cast(),
                _mm256_maskz_compress_epi32(m, key),
            );
            _mm256_storeu_si256(
                b.slot.as_mut_ptr().add(e).cast(),
                _mm256_maskz_compress_epi32(m, slot),
            );
            len += m.count_ones() as usize;
        }
        b.len = len;
        true
    }

    /// Stages the first multiple of eight pairs of `block` as [`stage_pairs`](crate::engine::staging)
    /// does, eight at a time, with the same operations lane by lane (a select is a
    /// blend, a kept entry is compressed to the front of a register and stored at the
    /// batch's end); returns how many pairs it staged.
    ///
    /// # Safety
    /// The processor must have AVX-512F, VL, BW and DQ, and BMI2.
    #[target_feature(enable = "avx512f,avx512vl,avx512dq,avx512bw,popcnt,bmi2")]
    #[allow(clippy::too_many_arguments)]
    pub(crate) unsafe fn stage_pairs<const PERIODIC: bool>(
        b: &mut Batch,
        pos: &[Vec3],
        block: &[[u32; 2]],
        old: &[Vec3],
        new: &mut [Vec3],
        base: usize,
        width: Real,
        reach2: Real,
    ) -> usize {
        let groups = block.len() / 8;
        let mut len = b.len;
        // The block fits in the batch, so eight entries from `len` always do while
        // eight pairs remain.
        assert!(len + 8 * groups <= CHUNK && old.len() >= 8 * groups && new.len() >= 8 * groups);
        assert!(pos.len() < i32::MAX as usize);
        let n = _mm256_set1_epi32(pos.len() as i32);
        let half = _mm512_set1_pd(0.5 * width);
        let neg_half = _mm512_set1_pd(-(0.5 * width));
        let w = _mm512_set1_pd(width);
        let reach2 = _mm512_set1_pd(reach2);
        let lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
        // No closures here: one that takes a vector or a mask and is not inlined would
        // lack AVX-512 (LLVM then fails to build it, as in the doc tests' builds).
        const IDX: [([i64; 8], [i64; 8]); 3] = [deinterleave(0), deinterleave(1), deinterleave(2)];
        let mut idx = [(_mm512_setzero_si512(), _mm512_setzero_si512()); 3];
        for (to, (f, s)) in idx.iter_mut().zip(IDX.iter()) {
            *to = (
                _mm512_loadu_si512(f.as_ptr().cast()),
                _mm512_loadu_si512(s.as_ptr().cast()),
            );
        }
        // The separations first, one pair at a time (eight-lane gathers measured no
        // faster than this): loads in order, no dependence on `len`.
        let sep = &mut b.scratch;
        for (k, &[i, j]) in block[..8 * groups].iter().enumerate() {
            let d = pos[i as usize] - pos[j as usize];
            sep[0][k] = d.x;
            sep[1][k] = d.y;
            sep[2][k] = d.z;
        }
        for g in 0..groups {
            let k = 8 * g;
            // [i0 j0 i1 j1 …]: the low and high halves of eight 64-bit lanes.
            let ij = _mm512_loadu_si512(block.as_ptr().add(k).cast());
            let i = _mm512_cvtepi64_epi32(ij);
            let j = _mm512_cvtepi64_epi32(_mm512_srli_epi64::<32>(ij));
            let ok = _mm256_cmplt_epu32_mask(i, j) & _mm256_cmplt_epu32_mask(j, n);
            assert!(ok == 0xff, "pair list out of date");
            let mut dx = _mm512_loadu_pd(sep[0].as_ptr().add(k));
            let dy = _mm512_loadu_pd(sep[1].as_ptr().add(k));
            let dz = _mm512_loadu_pd(sep[2].as_ptr().add(k));
            if PERIODIC {
                let up = _mm512_mask_blend_pd(
                    _mm512_cmp_pd_mask::<_CMP_LT_OQ>(dx, neg_half),
                    dx,
                    _mm512_add_pd(dx, w),
                );
                dx = _mm512_mask_blend_pd(
                    _mm512_cmp_pd_mask::<_CMP_GT_OQ>(dx, half),
                    up,
                    _mm512_sub_pd(dx, w),
                );
            }
            let r2 = _mm512_add_pd(
                _mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy)),
                _mm512_mul_pd(dz, dz),
            );
            let m = _mm512_cmp_pd_mask::<_CMP_LT_OQ>(r2, reach2);
            // The springs, kept where touching, zero elsewhere; x y z x y z ….
            let sp: *const f64 = old.as_ptr().add(k).cast();
            let to: *mut f64 = new.as_mut_ptr().add(k).cast();
            let s = [
                _mm512_loadu_pd(sp),
                _mm512_loadu_pd(sp.add(8)),
                _mm512_loadu_pd(sp.add(16)),
            ];
            // Bit t of m to bits 3t, 3t + 1 and 3t + 2.
            let once = _pdep_u32(m as u32, 0x0024_9249);
            let spread = once | once << 1 | once << 2;
            for (q, s) in s.iter().enumerate() {
                let keep = (spread >> (8 * q)) as u8;
                _mm512_storeu_pd(to.add(8 * q), _mm512_maskz_mov_pd(keep, *s));
            }
            let e = len;
            let mut put = [dx, dy, dz, r2, dx, dx, dx];
            for (c, (a, z)) in idx.iter().enumerate() {
                put[4 + c] =
                    _mm512_permutex2var_pd(_mm512_permutex2var_pd(s[0], *a, s[1]), *z, s[2]);
            }
            let to = [
                b.d[0].as_mut_ptr(),
                b.d[1].as_mut_ptr(),
                b.d[2].as_mut_ptr(),
                b.dist.as_mut_ptr(),
                b.spring[0].as_mut_ptr(),
                b.spring[1].as_mut_ptr(),
                b.spring[2].as_mut_ptr(),
            ];
            for (to, v) in to.into_iter().zip(put) {
                _mm512_storeu_pd(to.add(e), _mm512_maskz_compress_pd(m, v));
            }
            let key = _mm256_add_epi32(_mm256_set1_epi32((base + k) as i32), lanes);
            let to = [
                b.key.as_mut_ptr(),
                b.slot.as_mut_ptr(),
                b.other.as_mut_ptr(),
            ];
            for (to, v) in to.into_iter().zip([key, i, j]) {
                _mm256_storeu_si256(to.add(e).cast(), _mm256_maskz_compress_epi32(m, v));
            }
            len += m.count_ones() as usize;
        }
        b.len = len;
        8 * groups
    }
}
