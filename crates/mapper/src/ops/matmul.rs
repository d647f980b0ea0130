//! Blocked single-precision matrix product `C = A·B (+ bias)`.
//!
//! `B` is always a weight-like operand packed once into column panels of
//! [`NR`] (`[panel][k][NR]`, zero padded), so the inner kernel streams both
//! operands contiguously; `A` is repacked per thread chunk into row panels of
//! `MR` (`[panel][k][MR]`), in a per-thread scratch buffer. The K dimension is
//! blocked by about `KC` so a B micro-panel (`KC × NR`, 32 KiB) stays in L1
//! while it is reused by all row panels of a thread's M chunk, and the
//! columns are walked in groups so the C block being accumulated stays in L2.
//!
//! The micro-kernel computes a 12 × 32 tile. With AVX-512 that is 24
//! accumulator registers, and each step of k needs 2 loads of B and 12
//! broadcasts of A for 24 FMAs, so the two FMA ports, not the load ports, set
//! the pace (a 16 × 16 tile needs 17 loads per 16 FMAs and was load-bound).
//! AVX2 and portable builds compute the same tile as 6 × 16 and 4 × 8
//! sub-tiles that fit their 16 registers. The tile's bias, accumulation and
//! optional GELU ([`Epilogue`]) are applied while it is still in cache, in
//! the same instruction set as the kernel.

use super::activation::gelu_block;
use super::par;
use super::simd::{isa, with_scratch, Isa, Slot};

/// Columns per packed panel of `B`.
pub const NR: usize = 32;
/// Rows per packed panel of `A` (see [`gemm_packed_seq`]).
pub const MR: usize = 12;
/// Target depth of a K block.
const KC: usize = 256;
/// Most rows per thread chunk (12 panels: a 144 × 768 `A` block is 432 KiB).
const MC_MAX: usize = 144;
/// Column panels per group: the `MC_MAX × 256` C block stays in L2.
const NC_PANELS: usize = 8;

/// `B` (K×N) packed into panels of [`NR`] columns.
#[derive(Debug, Clone)]
pub struct PackedB {
    k: usize,
    n: usize,
    data: Vec<f32>,
}

impl PackedB {
    /// Packs `B[kk][j] = f(kk, j)`.
    pub fn from_fn(k: usize, n: usize, f: impl Fn(usize, usize) -> f32) -> Self {
        let panels = n.div_ceil(NR);
        let mut data = vec![0.0; panels * k * NR];
        for p in 0..panels {
            let base = p * k * NR;
            let cols = NR.min(n - p * NR);
            for kk in 0..k {
                let row = &mut data[base + kk * NR..base + kk * NR + cols];
                for (jj, v) in row.iter_mut().enumerate() {
                    *v = f(kk, p * NR + jj);
                }
            }
        }
        Self { k, n, data }
    }

    /// Packs a row-major K×N matrix.
    pub fn from_kn(b: &[f32], k: usize, n: usize) -> Self {
        Self::from_fn(k, n, |kk, j| b[kk * n + j])
    }

    /// Packs the transpose of a row-major N×K matrix, i.e. a PyTorch
    /// `Linear` weight `(out, in)`, so that `C = A·Wᵀ`.
    pub fn from_nk(w: &[f32], n: usize, k: usize) -> Self {
        Self::from_fn(k, n, |kk, j| w[j * k + kk])
    }

    /// Inner dimension.
    pub fn k(&self) -> usize {
        self.k
    }

    /// Number of columns.
    pub fn n(&self) -> usize {
        self.n
    }
}

/// A bias added to the product.
#[derive(Debug, Clone, Copy)]
pub enum Bias<'a> {
    /// None.
    None,
    /// One value per output column (a `Linear` bias).
    Col(&'a [f32]),
}

/// An element-wise function applied to every output after the bias.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Epilogue {
    /// The product (plus bias) as is.
    None,
    /// [`gelu`](super::activation::gelu), exactly as
    /// [`gelu_inplace`](super::activation::gelu_inplace) computes it.
    Gelu,
}

/// A row-major view of `A`: `m` rows of `k` values, `stride` apart.
#[derive(Debug, Clone, Copy)]
pub struct MatRef<'a> {
    /// Elements.
    pub data: &'a [f32],
    /// Rows.
    pub m: usize,
    /// Distance between row starts.
    pub stride: usize,
}

fn check(a: MatRef<'_>, b: &PackedB, c: &[f32], ldc: usize) {
    let (m, k, n) = (a.m, b.k, b.n);
    assert!(
        ldc >= n && c.len() >= m.saturating_sub(1) * ldc + n,
        "output too small"
    );
    assert!(
        m == 0 || a.data.len() >= (m - 1) * a.stride + k,
        "A too small"
    );
}

/// [`gemm`] on the calling thread only, for callers that already run in
/// parallel (blocked attention).
pub fn gemm_seq(a: MatRef<'_>, b: &PackedB, bias: Bias<'_>, c: &mut [f32], ldc: usize) {
    check(a, b, c, ldc);
    let (m, n) = (a.m, b.n);
    if m == 0 || n == 0 {
        return;
    }
    let isa = isa();
    let c = &mut c[..(m - 1) * ldc + n];
    for (chunk, cblock) in c.chunks_mut(MC_MAX * ldc).enumerate() {
        let i0 = chunk * MC_MAX;
        let rows = MC_MAX.min(m - i0);
        gemm_block(isa, a, i0, rows, b, bias, Epilogue::None, cblock, ldc);
    }
}

/// `C[i][j] = Σ_k A[i][k]·B[k][j] + bias[j]`, written into `c` with row
/// stride `ldc` (only the first `b.n()` columns of each row are touched).
pub fn gemm(a: MatRef<'_>, b: &PackedB, bias: Bias<'_>, c: &mut [f32], ldc: usize) {
    gemm_ex(a, b, bias, Epilogue::None, c, ldc);
}

/// [`gemm`] followed by `epilogue` on every output.
pub fn gemm_ex(
    a: MatRef<'_>,
    b: &PackedB,
    bias: Bias<'_>,
    epilogue: Epilogue,
    c: &mut [f32],
    ldc: usize,
) {
    gemm_isa(isa(), a, b, bias, epilogue, c, ldc);
}

/// [`gemm_ex`] with the kernels of `isa` (tests run every copy).
fn gemm_isa(
    isa: Isa,
    a: MatRef<'_>,
    b: &PackedB,
    bias: Bias<'_>,
    epilogue: Epilogue,
    c: &mut [f32],
    ldc: usize,
) {
    check(a, b, c, ldc);
    let (m, n) = (a.m, b.n);
    if m == 0 || n == 0 {
        return;
    }
    // The fewest chunks of at most MC_MAX rows whose count is a multiple of
    // the thread count, so every thread gets the same number of equal
    // chunks (1301 ViT-B tokens on 2 threads: 10 chunks of 132 rows).
    let threads = par::threads().max(1);
    let panels = m.div_ceil(MR);
    let mut chunks = threads;
    while panels.div_ceil(chunks) > MC_MAX / MR {
        chunks += threads;
    }
    let mc = panels.div_ceil(chunks) * MR;
    let c = &mut c[..(m - 1) * ldc + n];
    par::for_each_chunk(c, mc * ldc, |chunk, cblock| {
        let i0 = chunk * mc;
        let rows = mc.min(m - i0);
        gemm_block(isa, a, i0, rows, b, bias, epilogue, cblock, ldc);
    });
}

/// What the kernel does with a finished tile.
#[derive(Clone, Copy)]
struct Store<'a> {
    /// First K block: overwrite C (adding the bias) instead of adding to it.
    first: bool,
    /// Last K block: apply the epilogue.
    last: bool,
    /// This panel's bias, `cols` long.
    bias: Option<&'a [f32]>,
    epilogue: Epilogue,
}

#[allow(clippy::too_many_arguments)]
fn gemm_block(
    isa: Isa,
    a: MatRef<'_>,
    i0: usize,
    rows: usize,
    b: &PackedB,
    bias: Bias<'_>,
    epilogue: Epilogue,
    c: &mut [f32],
    ldc: usize,
) {
    let k = b.k;
    with_scratch(Slot::GemmA, rows.div_ceil(MR) * MR * k, |apack| {
        if k > 0 {
            pack_a(a, i0, rows, k, apack);
        }
        gemm_packed_block(isa, apack, rows, b, bias, epilogue, c, ldc);
    });
}

/// [`gemm_seq`] with `A` (`m × b.k()`) already packed: row `i`, column `kk`
/// at `(i / MR)·MR·k + kk·MR + i % MR`, the `ceil(m / MR)·MR − m` padding
/// rows zero. For operands written straight into this layout (attention's
/// probabilities) or reused across calls (attention's keys).
pub fn gemm_packed_seq(
    apack: &[f32],
    m: usize,
    b: &PackedB,
    bias: Bias<'_>,
    c: &mut [f32],
    ldc: usize,
) {
    let (k, n) = (b.k, b.n);
    assert!(apack.len() >= m.div_ceil(MR) * MR * k, "packed A too small");
    assert!(
        ldc >= n && c.len() >= m.saturating_sub(1) * ldc + n,
        "output too small"
    );
    if m == 0 || n == 0 {
        return;
    }
    let isa = isa();
    let c = &mut c[..(m - 1) * ldc + n];
    for (chunk, cblock) in c.chunks_mut(MC_MAX * ldc).enumerate() {
        let i0 = chunk * MC_MAX;
        let rows = MC_MAX.min(m - i0);
        let ap = &apack[i0 * k..(i0 + rows.div_ceil(MR) * MR) * k];
        gemm_packed_block(isa, ap, rows, b, bias, Epilogue::None, cblock, ldc);
    }
}

/// The blocked loops over one chunk of `rows` packed rows.
#[allow(clippy::too_many_arguments)]
fn gemm_packed_block(
    isa: Isa,
    apack: &[f32],
    rows: usize,
    b: &PackedB,
    bias: Bias<'_>,
    epilogue: Epilogue,
    c: &mut [f32],
    ldc: usize,
) {
    let (k, n) = (b.k, b.n);
    let row_panels = rows.div_ceil(MR);
    let col_panels = n.div_ceil(NR);
    // Equal K blocks of at most KC (K = 1301 → 6 × 217, not 5 × 256 + 21).
    let k_blocks = k.div_ceil(KC).max(1);
    let kc_even = k.div_ceil(k_blocks);
    for g0 in (0..col_panels).step_by(NC_PANELS) {
        for kb in 0..k_blocks {
            let pc = kb * kc_even;
            let kc = kc_even.min(k - pc);
            for cp in g0..col_panels.min(g0 + NC_PANELS) {
                let bp = &b.data[cp * k * NR + pc * NR..cp * k * NR + (pc + kc) * NR];
                let cols = NR.min(n - cp * NR);
                let st = Store {
                    first: kb == 0,
                    last: kb + 1 == k_blocks,
                    bias: match bias {
                        Bias::None => None,
                        Bias::Col(bv) => Some(&bv[cp * NR..cp * NR + cols]),
                    },
                    epilogue,
                };
                for rp in 0..row_panels {
                    let ap = &apack[rp * MR * k + pc * MR..rp * MR * k + (pc + kc) * MR];
                    let r = MR.min(rows - rp * MR);
                    let ct = &mut c[rp * MR * ldc + cp * NR..];
                    tile(isa, kc, ap, bp, ct, ldc, r, cols, st);
                }
            }
        }
    }
}

/// Packs the `a.m × k` matrix `a` for [`gemm_packed_seq`].
pub fn pack_a_rows(a: MatRef<'_>, k: usize) -> Vec<f32> {
    assert!(
        a.m == 0 || a.data.len() >= (a.m - 1) * a.stride + k,
        "A too small"
    );
    let mut out = vec![0.0f32; a.m.div_ceil(MR) * MR * k];
    if k > 0 {
        pack_a(a, 0, a.m, k, &mut out);
    }
    out
}

/// Packs rows `i0..i0 + rows` of `A` as `[row panel][k][MR]`, zero padded.
fn pack_a(a: MatRef<'_>, i0: usize, rows: usize, k: usize, apack: &mut [f32]) {
    // K in steps that keep the panel being written in L1.
    const KT: usize = 256;
    for (rp, dst) in apack.chunks_exact_mut(MR * k).enumerate() {
        for k0 in (0..k).step_by(KT) {
            let kt = KT.min(k - k0);
            let dst = &mut dst[k0 * MR..(k0 + kt) * MR];
            for r in 0..MR {
                let i = rp * MR + r;
                if i < rows {
                    let at = (i0 + i) * a.stride + k0;
                    for (d, &v) in dst.chunks_exact_mut(MR).zip(&a.data[at..at + kt]) {
                        d[r] = v;
                    }
                } else {
                    dst.chunks_exact_mut(MR).for_each(|d| d[r] = 0.0);
                }
            }
        }
    }
}

type Acc = [[f32; NR]; MR];

/// One 12 × 32 tile in the best instruction set the CPU has.
#[allow(clippy::too_many_arguments)]
#[inline]
fn tile(
    isa: Isa,
    kc: usize,
    ap: &[f32],
    bp: &[f32],
    c: &mut [f32],
    ldc: usize,
    rows: usize,
    cols: usize,
    st: Store<'_>,
) {
    match isa {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `isa()` checked that the CPU has AVX-512F and FMA.
        Isa::Avx512 => unsafe { tile_avx512(kc, ap, bp, c, ldc, rows, cols, st) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `isa()` checked that the CPU has AVX2 and FMA.
        Isa::Avx2 => unsafe { tile_avx2(kc, ap, bp, c, ldc, rows, cols, st) },
        Isa::Portable => tile_portable(kc, ap, bp, c, ldc, rows, cols, st),
    }
}

/// Rows `R0..R0 + R`, columns `C0..C0 + C` of a tile, accumulated in
/// registers over `kc` steps. `FMA` selects fused multiply-adds (only where
/// the hardware has them: elsewhere `mul_add` is a slow library call).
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
fn store(acc: &mut Acc, c: &mut [f32], ldc: usize, rows: usize, cols: usize, st: Store<'_>) {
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
#[allow(clippy::too_many_arguments)]
unsafe fn tile_avx512(
    kc: usize,
    ap: &[f32],
    bp: &[f32],
    c: &mut [f32],
    ldc: usize,
    rows: usize,
    cols: usize,
    st: Store<'_>,
) {
    prefetch_tile(c, ldc, rows, cols);
    let mut acc = [[0.0f32; NR]; MR];
    sub_tile::<0, MR, 0, NR, true>(kc, ap, bp, &mut acc);
    store(&mut acc, c, ldc, rows, cols, st);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[allow(clippy::too_many_arguments)]
unsafe fn tile_avx2(
    kc: usize,
    ap: &[f32],
    bp: &[f32],
    c: &mut [f32],
    ldc: usize,
    rows: usize,
    cols: usize,
    st: Store<'_>,
) {
    prefetch_tile(c, ldc, rows, cols);
    // 6 × 16: 12 accumulators + 2 B vectors of the 16 ymm registers.
    let mut acc = [[0.0f32; NR]; MR];
    sub_tile::<0, 6, 0, 16, true>(kc, ap, bp, &mut acc);
    sub_tile::<0, 6, 16, 16, true>(kc, ap, bp, &mut acc);
    sub_tile::<6, 6, 0, 16, true>(kc, ap, bp, &mut acc);
    sub_tile::<6, 6, 16, 16, true>(kc, ap, bp, &mut acc);
    store(&mut acc, c, ldc, rows, cols, st);
}

#[allow(clippy::too_many_arguments)]
fn tile_portable(
    kc: usize,
    ap: &[f32],
    bp: &[f32],
    c: &mut [f32],
    ldc: usize,
    rows: usize,
    cols: usize,
    st: Store<'_>,
) {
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
    store(&mut acc, c, ldc, rows, cols, st);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn naive(a: &[f32], b: &[f32], m: usize, k: usize, n: usize) -> Vec<f64> {
        let mut c = vec![0.0f64; m * n];
        for i in 0..m {
            for j in 0..n {
                for kk in 0..k {
                    c[i * n + j] += f64::from(a[i * k + kk]) * f64::from(b[kk * n + j]);
                }
            }
        }
        c
    }

    /// Every kernel copy this CPU can run.
    fn isas() -> Vec<Isa> {
        let mut v = vec![Isa::Portable];
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                v.push(Isa::Avx2);
            }
            if isa() == Isa::Avx512 {
                v.push(Isa::Avx512);
            }
        }
        v
    }

    fn operands(m: usize, k: usize, n: usize) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
        let a: Vec<f32> = (0..m * k).map(|i| ((i * 7919) % 13) as f32 - 6.0).collect();
        let b: Vec<f32> = (0..k * n)
            .map(|i| ((i * 104_729) % 11) as f32 * 0.5 - 2.0)
            .collect();
        let bias: Vec<f32> = (0..n).map(|j| j as f32).collect();
        (a, b, bias)
    }

    // Sizes cross every blocking boundary: ragged row panels (MR) and
    // column panels (NR), several K blocks of unequal split (KC), more
    // than one column group (NC_PANELS · NR) and thread chunk (MC_MAX).
    const SIZES: [(usize, usize, usize); 8] = [
        (1, 1, 1),
        (5, 3, 17),
        (70, 300, 33),
        (9, 513, 16),
        (3, 0, 4),
        (13, 1301, 64),
        (300, 40, 300),
        (150, 70, 12),
    ];

    #[test]
    fn matches_naive_on_ragged_sizes() {
        for isa in isas() {
            for &(m, k, n) in &SIZES {
                let (a, b, bias) = operands(m, k, n);
                let pb = PackedB::from_kn(&b, k, n);
                let mut c = vec![f32::NAN; m * n];
                let a_ref = MatRef {
                    data: &a,
                    m,
                    stride: k,
                };
                gemm_isa(isa, a_ref, &pb, Bias::Col(&bias), Epilogue::None, &mut c, n);
                let want = naive(&a, &b, m, k, n);
                for i in 0..m * n {
                    // Small integers: every partial sum is exact in f32.
                    assert_eq!(
                        f64::from(c[i]),
                        want[i] + (i % n) as f64,
                        "{isa:?} ({m},{k},{n}) at {i}"
                    );
                }
            }
        }
    }

    #[test]
    fn gelu_epilogue_equals_gelu_after_the_product() {
        for isa in isas() {
            for &(m, k, n) in &SIZES {
                let (a, b, bias) = operands(m, k, n);
                // Scaled so the outputs span GELU's polynomial and tails.
                let a: Vec<f32> = a.iter().map(|v| v * 0.05).collect();
                let pb = PackedB::from_kn(&b, k, n);
                let a_ref = MatRef {
                    data: &a,
                    m,
                    stride: k,
                };
                let mut want = vec![0.0f32; m * n];
                gemm_isa(
                    isa,
                    a_ref,
                    &pb,
                    Bias::Col(&bias),
                    Epilogue::None,
                    &mut want,
                    n,
                );
                super::super::activation::gelu_inplace(&mut want);
                let mut got = vec![f32::NAN; m * n];
                gemm_isa(
                    isa,
                    a_ref,
                    &pb,
                    Bias::Col(&bias),
                    Epilogue::Gelu,
                    &mut got,
                    n,
                );
                assert_eq!(got, want, "{isa:?} ({m},{k},{n})");
            }
        }
    }

    #[test]
    fn packed_a_matches_gemm_with_row_stride() {
        for &(m, k, n) in &SIZES {
            let (a, b, _) = operands(m, k + 3, n);
            // Rows of k values, k + 3 apart, written into a wider C.
            let a_ref = MatRef {
                data: &a,
                m,
                stride: k + 3,
            };
            let pb = PackedB::from_kn(&b[..k * n], k, n);
            let ldc = n + 5;
            let mut want = vec![-1.0f32; m * ldc];
            gemm_seq(a_ref, &pb, Bias::None, &mut want, ldc);
            let mut got = vec![-1.0f32; m * ldc];
            gemm_packed_seq(&pack_a_rows(a_ref, k), m, &pb, Bias::None, &mut got, ldc);
            assert_eq!(got, want, "({m},{k},{n})");
        }
    }
}
