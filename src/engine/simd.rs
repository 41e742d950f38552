//! The staging of contacts in vector registers: in AVX-512, eight grains or pairs at a
//! time, masks and compression to the front of a register; in AVX2, four at a time,
//! the compression a permutation looked up from the mask. The same operations as the
//! one-at-a-time loops of [`crate::engine::staging`], so the same entries and bits (its
//! tests compare them). Each path runs only where [`crate::engine::isa::Isa::detect`]
//! reports its instruction set (or a wider one).

/// The staging in AVX-512 and in AVX2 registers.
#[cfg(target_arch = "x86_64")]
pub(crate) mod x86 {
    use crate::engine::contact::Worst;
    use crate::engine::geometry::TwoPlanes;
    use crate::engine::kernel::{Batch, CHUNK};
    use crate::math::{Real, Vec3};
    use std::arch::x86_64::*;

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
        let [(ma, oa), (mb, ob)] = plane_touches(x, y, z, rv, two);
        see_planes_worst(worst, (ma, oa), (mb, ob), i, two);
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
        springs: &mut [Vec3],
        base: usize,
        width: Real,
        reach2: Real,
    ) -> usize {
        let groups = block.len() / 8;
        let mut len = b.len;
        // The block fits in the batch, so eight entries from `len` always do while
        // eight pairs remain.
        assert!(len + 8 * groups <= CHUNK && springs.len() >= 8 * groups);
        assert!(pos.len() < i32::MAX as usize);
        let n = _mm256_set1_epi32(pos.len() as i32);
        let half = _mm512_set1_pd(0.5 * width);
        let neg_half = _mm512_set1_pd(-(0.5 * width));
        let w = _mm512_set1_pd(width);
        let reach2 = _mm512_set1_pd(reach2);
        let lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
        // No closures here: one that takes a vector or a mask and is not inlined would
        // lack AVX-512 (LLVM then fails to build it, as in the doc tests' builds); the
        // helpers are `#[inline(always)]`.
        let idx = deinterleave_indices();
        separations(&mut b.scratch, pos, &block[..8 * groups]);
        let sep = &b.scratch;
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
                // `periodic::image_dx`, lane by lane.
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
            let s = keep_springs(springs.as_mut_ptr().add(k).cast(), m);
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

    /// The separations xᵢ − xⱼ of `block`'s pairs into `sep` (the batch's scratch),
    /// one pair at a time (eight-lane gathers measured no faster than this): loads in
    /// order, no dependence on the batch's length. The caller checks the pairs' order.
    #[inline(always)]
    fn separations(sep: &mut [[Real; CHUNK]; 3], pos: &[Vec3], block: &[[u32; 2]]) {
        for (k, &[i, j]) in block.iter().enumerate() {
            let d = pos[i as usize] - pos[j as usize];
            sep[0][k] = d.x;
            sep[1][k] = d.y;
            sep[2][k] = d.z;
        }
    }

    /// The two planes' tests of eight grains (x, y, z lanes), `rv` = R: for each plane,
    /// the touching lanes and R − dist, with dist = n·x − offset as glam's dot,
    /// (nx x + ny y) + nz z; touching: 0 ≤ dist < R. (Part of [`stage_walls`], inlined
    /// into it; no closure: see [`stage_pairs`].)
    #[inline(always)]
    unsafe fn plane_touches(
        x: __m512d,
        y: __m512d,
        z: __m512d,
        rv: __m512d,
        two: &TwoPlanes,
    ) -> [(u8, __m512d); 2] {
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
        touch
    }

    /// The worst overlap of [`stage_walls`]' candidates of grains `i..i + 8` (touching
    /// lanes and overlaps of plane a and of plane b): seen only if some touching
    /// candidate beats it, then in candidate order. Inlined into [`stage_walls`].
    #[inline(always)]
    unsafe fn see_planes_worst(
        worst: &mut Worst,
        (ma, oa): (u8, __m512d),
        (mb, ob): (u8, __m512d),
        i: usize,
        two: &TwoPlanes,
    ) {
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
    }

    /// The index registers of [`deinterleave`] for x, y and z, loaded.
    #[inline(always)]
    unsafe fn deinterleave_indices() -> [(__m512i, __m512i); 3] {
        const IDX: [([i64; 8], [i64; 8]); 3] = [deinterleave(0), deinterleave(1), deinterleave(2)];
        let mut idx = [(_mm512_setzero_si512(), _mm512_setzero_si512()); 3];
        for (to, (f, s)) in idx.iter_mut().zip(IDX.iter()) {
            *to = (
                _mm512_loadu_si512(f.as_ptr().cast()),
                _mm512_loadu_si512(s.as_ptr().cast()),
            );
        }
        idx
    }

    /// Eight springs at `to` (x y z x y z …), kept where `m` says the pair touches,
    /// zero elsewhere, in place (all three vectors loaded before any store); returns
    /// them as loaded. Inlined into [`stage_pairs`].
    #[inline(always)]
    unsafe fn keep_springs(to: *mut f64, m: u8) -> [__m512d; 3] {
        let sp: *const f64 = to;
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
        s
    }

    /// For each mask of four lanes, the 32-bit lanes that move the kept 64-bit lanes
    /// to the front of a register, in order (`_mm256_permutevar8x32`); the lanes after
    /// them repeat lane 0 (what they hold is never read).
    const COMPRESS_F64: [[i32; 8]; 16] = compress_table(2);
    /// The same for four 32-bit lanes (the low half of the register).
    const COMPRESS_U32: [[i32; 8]; 16] = compress_table(1);

    /// The table of [`COMPRESS_F64`] (`width` 2: two 32-bit lanes a value) or of
    /// [`COMPRESS_U32`] (`width` 1).
    const fn compress_table(width: i32) -> [[i32; 8]; 16] {
        let mut t = [[0; 8]; 16];
        let mut m = 0;
        while m < 16 {
            let mut out = 0;
            let mut lane = 0;
            while lane < 4 {
                if m >> lane & 1 == 1 {
                    let mut w = 0;
                    while w < width {
                        t[m][(out * width + w) as usize] = lane * width + w;
                        w += 1;
                    }
                    out += 1;
                }
                lane += 1;
            }
            m += 1;
        }
        t
    }

    /// Two bits to bits 0 and 2 (the first of each pair of candidates).
    const SPREAD2: [u32; 4] = [0b0000, 0b0001, 0b0100, 0b0101];

    /// The lanes of `v` kept by `m` (four bits), moved to the front.
    #[inline(always)]
    unsafe fn compress_pd(m: usize, v: __m256d) -> __m256d {
        let idx = _mm256_loadu_si256(COMPRESS_F64[m].as_ptr().cast());
        _mm256_castps_pd(_mm256_permutevar8x32_ps(_mm256_castpd_ps(v), idx))
    }

    /// The 32-bit lanes of `v` kept by `m` (four bits), moved to the front.
    #[inline(always)]
    unsafe fn compress_u32(m: usize, v: __m128i) -> __m128i {
        let idx = _mm256_loadu_si256(COMPRESS_U32[m].as_ptr().cast());
        _mm256_castsi256_si128(_mm256_permutevar8x32_epi32(_mm256_castsi128_si256(v), idx))
    }

    /// Four vectors stored x y z x y z … (twelve values from `p`, which must be
    /// readable; AVX2) as their x, y and z lanes: moves only, no arithmetic.
    #[inline(always)]
    unsafe fn deinterleave4(p: *const f64) -> [__m256d; 3] {
        // s0 = x0 y0 z0 x1, s1 = y1 z1 x2 y2, s2 = z2 x3 y3 z3.
        let (s0, s1, s2) = (
            _mm256_loadu_pd(p),
            _mm256_loadu_pd(p.add(4)),
            _mm256_loadu_pd(p.add(8)),
        );
        // x0 x3 x2 x1, y1 y0 y3 y2, z2 z1 z0 z3, then each into order.
        let x = _mm256_blend_pd::<0b0010>(_mm256_blend_pd::<0b0100>(s0, s1), s2);
        let y = _mm256_blend_pd::<0b0100>(_mm256_blend_pd::<0b1001>(s0, s1), s2);
        let z = _mm256_blend_pd::<0b1001>(_mm256_blend_pd::<0b0010>(s0, s1), s2);
        [
            _mm256_permute4x64_pd::<0b01_10_11_00>(x),
            _mm256_permute4x64_pd::<0b10_11_00_01>(y),
            _mm256_permute4x64_pd::<0b11_00_01_10>(z),
        ]
    }

    /// Four springs at `to` (x y z x y z …), kept where `touching` (a lane mask of the
    /// four pairs), zero elsewhere, in place; returns their x, y and z lanes, read
    /// again after the stores (a kept lane's bits are unchanged, and only kept lanes
    /// are staged). Inlined into [`stage_pairs_avx2`].
    #[inline(always)]
    unsafe fn keep_springs_avx2(to: *mut f64, touching: __m256d) -> [__m256d; 3] {
        let sp: *const f64 = to;
        let keep = [
            _mm256_permute4x64_pd::<0b01_00_00_00>(touching),
            _mm256_permute4x64_pd::<0b10_10_01_01>(touching),
            _mm256_permute4x64_pd::<0b11_11_11_10>(touching),
        ];
        for (q, keep) in keep.into_iter().enumerate() {
            _mm256_storeu_pd(
                to.add(4 * q),
                _mm256_and_pd(keep, _mm256_loadu_pd(sp.add(4 * q))),
            );
        }
        deinterleave4(sp)
    }

    /// [`stage_walls`] four grains at a time in AVX2 registers: grains `i..i + 4`, the
    /// same test, candidates, order and worst. Returns false, staging nothing, if some
    /// grain is within its radius of the profiles' highest point.
    ///
    /// # Safety
    /// The processor must have AVX2; the batch must have room for eight entries.
    #[target_feature(enable = "avx2")]
    pub(crate) unsafe fn stage_walls_avx2(
        b: &mut Batch,
        pos: &[Vec3],
        i: usize,
        r: Real,
        nw: usize,
        two: &TwoPlanes,
        worst: &mut Worst,
    ) -> bool {
        assert!(i + 4 <= pos.len() && b.len + 8 <= CHUNK);
        assert!((i + 4) * nw < i32::MAX as usize);
        let [x, y, z] = deinterleave4(pos.as_ptr().add(i).cast());
        let rv = _mm256_set1_pd(r);
        // The profiles' first test: p.z − R > z_max, for every grain.
        let far = _mm256_cmp_pd::<_CMP_GT_OQ>(_mm256_sub_pd(z, rv), _mm256_set1_pd(two.z_max));
        if _mm256_movemask_pd(far) != 0xf {
            return false;
        }
        // dist = n·x − offset, glam's dot: (nx x + ny y) + nz z; touching: 0 ≤ dist < R.
        let mut touch = [(0usize, _mm256_setzero_pd()); 2];
        for (to, &(_, n, off)) in touch.iter_mut().zip(two.planes.iter()) {
            let dot = _mm256_add_pd(
                _mm256_add_pd(
                    _mm256_mul_pd(_mm256_set1_pd(n.x), x),
                    _mm256_mul_pd(_mm256_set1_pd(n.y), y),
                ),
                _mm256_mul_pd(_mm256_set1_pd(n.z), z),
            );
            let dist = _mm256_sub_pd(dot, _mm256_set1_pd(off));
            let m = _mm256_and_pd(
                _mm256_cmp_pd::<_CMP_GE_OQ>(dist, _mm256_setzero_pd()),
                _mm256_cmp_pd::<_CMP_LT_OQ>(dist, rv),
            );
            // A miss offers overlap 0, as one by one.
            let overlap = _mm256_and_pd(m, _mm256_sub_pd(rv, dist));
            *to = (_mm256_movemask_pd(m) as usize, overlap);
        }
        let [(ma, oa), (mb, ob)] = touch;
        // The worst: only if some touching candidate beats it, in candidate order.
        let beat = _mm256_set1_pd(worst.overlap);
        let beats = _mm256_movemask_pd(_mm256_or_pd(
            _mm256_cmp_pd::<_CMP_GT_OQ>(oa, beat),
            _mm256_cmp_pd::<_CMP_GT_OQ>(ob, beat),
        ));
        if beats != 0 {
            let (mut va, mut vb) = ([0.0; 4], [0.0; 4]);
            _mm256_storeu_pd(va.as_mut_ptr(), oa);
            _mm256_storeu_pd(vb.as_mut_ptr(), ob);
            for t in 0..4 {
                worst.see(va[t], i + t, true, two.planes[0].0);
                worst.see(vb[t], i + t, true, two.planes[1].0);
            }
        }
        // Candidates in (grain, wall) order: a and b interleaved, two grains a register.
        let (ab_even, ab_odd) = (_mm256_unpacklo_pd(oa, ob), _mm256_unpackhi_pd(oa, ob));
        let overlaps = [
            _mm256_permute2f128_pd::<0x20>(ab_even, ab_odd),
            _mm256_permute2f128_pd::<0x31>(ab_even, ab_odd),
        ];
        let masks = [
            (SPREAD2[ma & 3] | SPREAD2[mb & 3] << 1) as usize,
            (SPREAD2[ma >> 2] | SPREAD2[mb >> 2] << 1) as usize,
        ];
        let (wa, na) = (two.planes[0].0, two.planes[0].1);
        let (wb, nb) = (two.planes[1].0, two.planes[1].1);
        let normal = [
            _mm256_setr_pd(na.x, nb.x, na.x, nb.x),
            _mm256_setr_pd(na.y, nb.y, na.y, nb.y),
            _mm256_setr_pd(na.z, nb.z, na.z, nb.z),
        ];
        let (i32_, nw32) = (i as i32, nw as i32);
        let mut len = b.len;
        for (half, (overlap, m)) in overlaps.into_iter().zip(masks).enumerate() {
            let e = len;
            _mm256_storeu_pd(b.overlap.as_mut_ptr().add(e), compress_pd(m, overlap));
            for (c, n) in normal.iter().enumerate() {
                _mm256_storeu_pd(b.d[c].as_mut_ptr().add(e), compress_pd(m, *n));
            }
            let g = i32_ + 2 * half as i32;
            let slot = _mm_setr_epi32(g, g, g + 1, g + 1);
            let key = _mm_add_epi32(
                _mm_mullo_epi32(slot, _mm_set1_epi32(nw32)),
                _mm_setr_epi32(wa as i32, wb as i32, wa as i32, wb as i32),
            );
            _mm_storeu_si128(b.key.as_mut_ptr().add(e).cast(), compress_u32(m, key));
            _mm_storeu_si128(b.slot.as_mut_ptr().add(e).cast(), compress_u32(m, slot));
            len += m.count_ones() as usize;
        }
        b.len = len;
        true
    }

    /// [`stage_pairs`] four pairs at a time in AVX2 registers: the first multiple of
    /// four pairs of `block`, the same operations lane by lane (a select is a blend or
    /// a mask, a kept entry is moved to the front of a register by a permutation and
    /// stored at the batch's end); returns how many pairs it staged.
    ///
    /// # Safety
    /// The processor must have AVX2.
    #[target_feature(enable = "avx2")]
    #[allow(clippy::too_many_arguments)]
    pub(crate) unsafe fn stage_pairs_avx2<const PERIODIC: bool>(
        b: &mut Batch,
        pos: &[Vec3],
        block: &[[u32; 2]],
        springs: &mut [Vec3],
        base: usize,
        width: Real,
        reach2: Real,
    ) -> usize {
        let groups = block.len() / 4;
        let mut len = b.len;
        // The block fits in the batch, so four entries from `len` always do while four
        // pairs remain.
        assert!(len + 4 * groups <= CHUNK && springs.len() >= 4 * groups);
        assert!(pos.len() < i32::MAX as usize);
        let n = _mm_set1_epi32(pos.len() as i32);
        let half = _mm256_set1_pd(0.5 * width);
        let neg_half = _mm256_set1_pd(-(0.5 * width));
        let w = _mm256_set1_pd(width);
        let reach2 = _mm256_set1_pd(reach2);
        let lanes = _mm_setr_epi32(0, 1, 2, 3);
        separations(&mut b.scratch, pos, &block[..4 * groups]);
        let sep = &b.scratch;
        let (even, odd) = (
            _mm256_setr_epi32(0, 2, 4, 6, 0, 0, 0, 0),
            _mm256_setr_epi32(1, 3, 5, 7, 0, 0, 0, 0),
        );
        for g in 0..groups {
            let k = 4 * g;
            let mut dx = _mm256_loadu_pd(sep[0].as_ptr().add(k));
            let dy = _mm256_loadu_pd(sep[1].as_ptr().add(k));
            let dz = _mm256_loadu_pd(sep[2].as_ptr().add(k));
            if PERIODIC {
                // `periodic::image_dx`, lane by lane.
                let up = _mm256_blendv_pd(
                    dx,
                    _mm256_add_pd(dx, w),
                    _mm256_cmp_pd::<_CMP_LT_OQ>(dx, neg_half),
                );
                dx = _mm256_blendv_pd(
                    up,
                    _mm256_sub_pd(dx, w),
                    _mm256_cmp_pd::<_CMP_GT_OQ>(dx, half),
                );
            }
            let r2 = _mm256_add_pd(
                _mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy)),
                _mm256_mul_pd(dz, dz),
            );
            let touching = _mm256_cmp_pd::<_CMP_LT_OQ>(r2, reach2);
            let m = _mm256_movemask_pd(touching) as usize;
            let [sx, sy, sz] = keep_springs_avx2(springs.as_mut_ptr().add(k).cast(), touching);
            let e = len;
            let to = [
                b.d[0].as_mut_ptr(),
                b.d[1].as_mut_ptr(),
                b.d[2].as_mut_ptr(),
                b.dist.as_mut_ptr(),
                b.spring[0].as_mut_ptr(),
                b.spring[1].as_mut_ptr(),
                b.spring[2].as_mut_ptr(),
            ];
            for (to, v) in to.into_iter().zip([dx, dy, dz, r2, sx, sy, sz]) {
                _mm256_storeu_pd(to.add(e), compress_pd(m, v));
            }
            // [i0 j0 i1 j1 i2 j2 i3 j3]: the pairs' grains.
            let ij = _mm256_loadu_si256(block.as_ptr().add(k).cast());
            let i = _mm256_castsi256_si128(_mm256_permutevar8x32_epi32(ij, even));
            let j = _mm256_castsi256_si128(_mm256_permutevar8x32_epi32(ij, odd));
            // Indices below 2³¹ (asserted), so signed comparisons are the unsigned ones.
            let ok = _mm_and_si128(_mm_cmpgt_epi32(j, i), _mm_cmpgt_epi32(n, j));
            assert!(
                _mm_movemask_ps(_mm_castsi128_ps(ok)) == 0xf,
                "pair list out of date"
            );
            let key = _mm_add_epi32(_mm_set1_epi32((base + k) as i32), lanes);
            let to = [
                b.key.as_mut_ptr(),
                b.slot.as_mut_ptr(),
                b.other.as_mut_ptr(),
            ];
            for (to, v) in to.into_iter().zip([key, i, j]) {
                _mm_storeu_si128(to.add(e).cast(), compress_u32(m, v));
            }
            len += m.count_ones() as usize;
        }
        b.len = len;
        4 * groups
    }
}
