//! The micro-kernel of the matrix product: one 12 × 32 tile of `C` from a
//! packed `A` panel (`[k][MR]`) and a packed `B` panel (`[k][NR]`),
//! compiled once per instruction set.
//!
//! With AVX-512 the tile is 24 accumulator registers, and each step of k
//! needs 2 loads of B and 12 broadcasts of A for 24 FMAs, so the two FMA
//! ports, not the load ports, set the pace (a 16 × 16 tile needs 17 loads
//! per 16 FMAs and was load-bound). AVX2 and portable builds compute the
//! same tile as 6 × 16 and 4 × 8 sub-tiles that fit their 16 registers. The
//! tile's bias, accumulation and optional GELU ([`Epilogue`]) are applied
//! while it is still in cache, in the same instruction set as the kernel.

use super::activation::gelu_block;
use super::simd::Isa;

/// Columns per packed panel of `B`.
pub const NR: usize = 32;
/// Rows per packed panel of `A` (see
/// [`gemm_packed_seq`](super::matmul::gemm_packed_seq)).
pub const MR: usize = 12;

/// An element-wise function applied to every output after the bias.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Epilogue {
    /// The product (plus bias) as is.
    None,
    /// [`gelu`](super::activation::gelu), exactly as
    /// [`gelu_inplace`](super::activation::gelu_inplace) computes it.
    Gelu,
}

/// What the kernel does with a finished tile.
#[derive(Clone, Copy)]
pub(crate) struct Store<'a> {
    /// First K block: overwrite C (adding the bias) instead of adding to it.
    pub(crate) first: bool,
    /// Last K block: apply the epilogue.
    pub(crate) last: bool,
    /// This panel's bias, `cols` long.
    pub(crate) bias: Option<&'a [f32]>,
    pub(crate) epilogue: Epilogue,
}

/// The valid `rows × cols` of one tile of C, at row stride `ldc`.
pub(crate) struct CTile<'a> {
    pub(crate) c: &'a mut [f32],
    pub(crate) ldc: usize,
    pub(crate) rows: usize,
    pub(crate) cols: usize,
}

type Acc = [[f32; NR]; MR];

/// One 12 × 32 tile in the best instruction set the CPU has.
#[inline]
pub(crate) fn tile(isa: Isa, kc: usize, ap: &[f32], bp: &[f32], ct: CTile<'_>, st: Store<'_>) {
    match isa {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `isa()` checked that the CPU has AVX-512F and FMA.
        Isa::Avx512 => unsafe { tile_avx512(kc, ap, bp, ct, st) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `isa()` checked that the CPU has AVX2 and FMA.
        Isa::Avx2 => unsafe { tile_avx2(kc, ap, bp, ct, st) },
        Isa::Portable => tile_portable(kc, ap, bp, ct, st),
    }
}

/// Rows `R0..R0 + R`, columns `C0..C0 + C` of a tile, accumulated in
/// registers over `kc` steps. `FMA` selects fused multiply-adds (only where
/// the hardware has them: elsewhere `mul_add` is a slow library call).
#[cfg(not(all(target_arch = "wasm32", feature = "relaxed-simd")))]
#[inline(always)]
fn sub_tile<const R0: usize, const R: usize, const C0: usize, const C: usize, const FMA: bool>(
    kc: usize,
    ap: &[f32],
    bp: &[f32],
    acc: &mut Acc,
) {
    let mut s = [[0.0f32; C]; R];
    // Iterators, not indices: no bounds checks between the FMAs, so each B
    // vector is loaded once per step and A values are broadcast from memory.
    for (a, b) in ap.chunks_exact(MR).zip(bp.chunks_exact(NR)).take(kc) {
        for r in 0..R {
            for j in 0..C {
                let (av, bv) = (a[R0 + r], b[C0 + j]);
                s[r][j] = if FMA {
                    av.mul_add(bv, s[r][j])
                } else {
                    s[r][j] + av * bv
                };
            }
        }
    }
    for r in 0..R {
        acc[R0 + r][C0..C0 + C].copy_from_slice(&s[r]);
    }
}

/// Writes the valid `rows × cols` of a tile into C (see [`Store`]).
#[inline(always)]
fn store(acc: &mut Acc, ct: CTile<'_>, st: Store<'_>) {
    let CTile { c, ldc, rows, cols } = ct;
    if st.last && st.epilogue == Epilogue::Gelu {
        // Finish the sums in the tile itself, then GELU on all of it at
        // once: 384 contiguous values give the polynomial enough
        // independent lanes (the padding lanes are zeros).
        for (r, acc_row) in acc.iter_mut().enumerate().take(rows) {
            let crow = &c[r * ldc..r * ldc + cols];
            let acc_row = &mut acc_row[..cols];
            match (st.first, st.bias) {
                (true, None) => {}
                (true, Some(bv)) => acc_row.iter_mut().zip(bv).for_each(|(a, &b)| *a += b),
                (false, _) => acc_row.iter_mut().zip(crow).for_each(|(a, &cv)| *a += cv),
            }
        }
        gelu_block(acc.as_flattened_mut());
        for (r, acc_row) in acc.iter().enumerate().take(rows) {
            c[r * ldc..r * ldc + cols].copy_from_slice(&acc_row[..cols]);
        }
        return;
    }
    for (r, acc_row) in acc.iter().enumerate().take(rows) {
        let crow = &mut c[r * ldc..r * ldc + cols];
        let acc_row = &acc_row[..cols];
        match (st.first, st.bias) {
            (true, None) => crow.copy_from_slice(acc_row),
            (true, Some(bv)) => {
                for ((cv, &av), &b) in crow.iter_mut().zip(acc_row).zip(bv) {
                    *cv = av + b;
                }
            }
            (false, _) => {
                for (cv, &av) in crow.iter_mut().zip(acc_row) {
                    *cv += av;
                }
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn prefetch_tile(c: &[f32], ldc: usize, rows: usize, cols: usize) {
    use std::arch::x86_64::{_mm_prefetch, _MM_HINT_ET0};
    for r in 0..rows {
        let row = &c[r * ldc..r * ldc + cols];
        // SAFETY: a prefetch has no architectural effect, and both
        // addresses lie inside the row.
        unsafe {
            _mm_prefetch::<_MM_HINT_ET0>(row.as_ptr().cast());
            _mm_prefetch::<_MM_HINT_ET0>(row[cols - 1..].as_ptr().cast());
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
unsafe fn tile_avx512(kc: usize, ap: &[f32], bp: &[f32], ct: CTile<'_>, st: Store<'_>) {
    prefetch_tile(ct.c, ct.ldc, ct.rows, ct.cols);
    let mut acc = [[0.0f32; NR]; MR];
    sub_tile::<0, MR, 0, NR, true>(kc, ap, bp, &mut acc);
    store(&mut acc, ct, st);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn tile_avx2(kc: usize, ap: &[f32], bp: &[f32], ct: CTile<'_>, st: Store<'_>) {
    prefetch_tile(ct.c, ct.ldc, ct.rows, ct.cols);
    // 6 × 16: 12 accumulators + 2 B vectors of the 16 ymm registers.
    let mut acc = [[0.0f32; NR]; MR];
    sub_tile::<0, 6, 0, 16, true>(kc, ap, bp, &mut acc);
    sub_tile::<0, 6, 16, 16, true>(kc, ap, bp, &mut acc);
    sub_tile::<6, 6, 0, 16, true>(kc, ap, bp, &mut acc);
    sub_tile::<6, 6, 16, 16, true>(kc, ap, bp, &mut acc);
    store(&mut acc, ct, st);
}

#[cfg(not(all(target_arch = "wasm32", feature = "relaxed-simd")))]
fn tile_portable(kc: usize, ap: &[f32], bp: &[f32], ct: CTile<'_>, st: Store<'_>) {
    // 4 × 8: 8 accumulators of 4 lanes (SSE2, wasm SIMD) or scalars.
    let mut acc = [[0.0f32; NR]; MR];
    macro_rules! row_band {
        ($r0:literal) => {
            sub_tile::<$r0, 4, 0, 8, false>(kc, ap, bp, &mut acc);
            sub_tile::<$r0, 4, 8, 8, false>(kc, ap, bp, &mut acc);
            sub_tile::<$r0, 4, 16, 8, false>(kc, ap, bp, &mut acc);
            sub_tile::<$r0, 4, 24, 8, false>(kc, ap, bp, &mut acc);
        };
    }
    row_band!(0);
    row_band!(4);
    row_band!(8);
    store(&mut acc, ct, st);
}

/// The wasm32 tile with relaxed SIMD: the portable tile's 4 × 8 sub-tiles,
/// each step one `f32x4.relaxed_madd` per accumulator instead of a multiply
/// and an add (the engine fuses it where the CPU has FMA, as the native
/// AVX kernels do; the rounding differs from the portable copy's by as
/// much as theirs does).
#[cfg(all(target_arch = "wasm32", feature = "relaxed-simd"))]
#[target_feature(enable = "relaxed-simd")]
fn tile_portable(kc: usize, ap: &[f32], bp: &[f32], ct: CTile<'_>, st: Store<'_>) {
    let mut acc = [[0.0f32; NR]; MR];
    for r0 in (0..MR).step_by(4) {
        for c0 in (0..NR).step_by(8) {
            relaxed_sub_tile(r0, c0, kc, ap, bp, &mut acc);
        }
    }
    store(&mut acc, ct, st);
}

/// Rows `r0..r0 + 4`, columns `c0..c0 + 8` of a tile: 8 accumulators of 4
/// lanes, 2 loads of B and 4 broadcasts of A per step of k.
#[cfg(all(target_arch = "wasm32", feature = "relaxed-simd"))]
#[target_feature(enable = "relaxed-simd")]
#[inline]
fn relaxed_sub_tile(r0: usize, c0: usize, kc: usize, ap: &[f32], bp: &[f32], acc: &mut Acc) {
    use core::arch::wasm32::{f32x4, f32x4_relaxed_madd, f32x4_splat, v128};
    let lanes = |s: &[f32]| f32x4(s[0], s[1], s[2], s[3]);
    let mut s = [[f32x4_splat(0.0); 2]; 4];
    for (a, b) in ap.chunks_exact(MR).zip(bp.chunks_exact(NR)).take(kc) {
        let b = &b[c0..c0 + 8];
        let (b0, b1): (v128, v128) = (lanes(&b[..4]), lanes(&b[4..]));
        for (r, row) in s.iter_mut().enumerate() {
            let av = f32x4_splat(a[r0 + r]);
            row[0] = f32x4_relaxed_madd(av, b0, row[0]);
            row[1] = f32x4_relaxed_madd(av, b1, row[1]);
        }
    }
    for (r, row) in s.iter().enumerate() {
        for (h, v) in row.iter().enumerate() {
            let out = &mut acc[r0 + r][c0 + 4 * h..c0 + 4 * h + 4];
            out.copy_from_slice(&f32x4_lanes(*v));
        }
    }
}

/// The four lanes of `v`.
#[cfg(all(target_arch = "wasm32", feature = "relaxed-simd"))]
#[inline(always)]
fn f32x4_lanes(v: core::arch::wasm32::v128) -> [f32; 4] {
    use core::arch::wasm32::f32x4_extract_lane;
    [
        f32x4_extract_lane::<0>(v),
        f32x4_extract_lane::<1>(v),
        f32x4_extract_lane::<2>(v),
        f32x4_extract_lane::<3>(v),
    ]
}
