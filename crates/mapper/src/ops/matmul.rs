//! Blocked single-precision matrix product `C = A·B (+ bias)`.
//!
//! `B` is always a weight-like operand packed once into column panels of
//! [`NR`] (`[panel][k][NR]`, zero padded, cache-line aligned), so the inner
//! kernel streams both operands contiguously; `A` is packed per thread chunk
//! into row panels of [`MR`] (`[panel][k][MR]`, see `ops/pack.rs`), in a
//! per-thread scratch buffer. The K dimension is blocked by about `KC`: a B
//! micro-panel (`KC × NR`, 96 KiB) and the chunk's A block stay in L2 while
//! all row panels of a thread's M chunk reuse them, and each tile's
//! accumulators go through memory once per K block (K blocks of 256, with
//! the B micro-panel in L1, were ~8 % slower: three times the tile
//! epilogues). The columns are walked in groups so the C block being
//! accumulated stays in L2. The 12 × 32 micro-kernel and its epilogues are
//! in `ops/tile.rs`.

use super::aligned::AlignedVec;
pub use super::pack::{pack_a_rows, MatRef, RowSource};
use super::pack::{pack_panels, pack_rows};
use super::par;
use super::simd::{isa, with_scratch, Isa, Slot};
use super::tile::{tile, CTile, Store};
pub use super::tile::{Epilogue, MR, NR};

/// Target depth of a K block.
const KC: usize = 768;
/// Most rows per thread chunk (12 panels: a 144 × 768 `A` block is 432 KiB).
const MC_MAX: usize = 144;
/// Column panels per group: the `MC_MAX × 256` C block stays in L2.
const NC_PANELS: usize = 8;

/// `B` (K×N) packed into panels of [`NR`] columns.
#[derive(Debug, Clone)]
pub struct PackedB {
    k: usize,
    n: usize,
    data: AlignedVec,
}

impl PackedB {
    /// Packs `B[kk][j] = f(kk, j)`.
    pub fn from_fn(k: usize, n: usize, f: impl Fn(usize, usize) -> f32) -> Self {
        let panels = n.div_ceil(NR);
        let mut buf = AlignedVec::zeroed(panels * k * NR);
        let data = buf.as_mut_slice();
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
        Self { k, n, data: buf }
    }

    /// Packs a row-major K×N matrix.
    pub fn from_kn(b: &[f32], k: usize, n: usize) -> Self {
        Self::from_rows(
            MatRef {
                data: b,
                m: k,
                stride: n,
            },
            n,
        )
    }

    /// Packs the first `n` columns of the `b.m` rows of `b` (K = `b.m`):
    /// whole runs of [`NR`] values are copied, nothing is transposed.
    pub fn from_rows(b: MatRef<'_>, n: usize) -> Self {
        let k = b.m;
        b.assert_holds(n, "B");
        let panels = n.div_ceil(NR);
        let mut buf = AlignedVec::zeroed(panels * k * NR);
        let data = buf.as_mut_slice();
        for (p, panel) in data
            .chunks_exact_mut((k * NR).max(1))
            .enumerate()
            .take(panels)
        {
            let cols = NR.min(n - p * NR);
            for (kk, dst) in panel.chunks_exact_mut(NR).enumerate() {
                let at = kk * b.stride + p * NR;
                dst[..cols].copy_from_slice(&b.data[at..at + cols]);
            }
        }
        Self { k, n, data: buf }
    }

    /// Packs the transpose of a row-major N×K matrix, i.e. a PyTorch
    /// `Linear` weight `(out, in)`, so that `C = A·Wᵀ`.
    pub fn from_nk(w: &[f32], n: usize, k: usize) -> Self {
        Self::from_transposed(
            MatRef {
                data: w,
                m: n,
                stride: k,
            },
            k,
            1.0,
        )
    }

    /// Packs `scale · Aᵀ` for the `a.m × k` matrix `a` (N = `a.m`), reading
    /// each row of `a` once (attention's `Qᵀ`, with the query scale).
    pub fn from_transposed(a: MatRef<'_>, k: usize, scale: f32) -> Self {
        let n = a.m;
        a.assert_holds(k, "A");
        let mut data = AlignedVec::zeroed(n.div_ceil(NR) * k * NR);
        pack_panels::<NR>(&a, 0, n, k, scale, data.as_mut_slice());
        Self { k, n, data }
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

fn check(a: MatRef<'_>, b: &PackedB, c: &[f32], ldc: usize) {
    check_out(a.m, b.n, c, ldc);
    a.assert_holds(b.k, "A");
}

fn check_out(m: usize, n: usize, c: &[f32], ldc: usize) {
    assert!(
        ldc >= n && c.len() >= m.saturating_sub(1) * ldc + n,
        "output too small"
    );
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
    check(a, b, c, ldc);
    gemm_isa(isa(), a, b, bias, epilogue, c, ldc);
}

/// [`gemm_ex`] with `A`'s rows (`b.k()` values each) read from `a` as they
/// are packed, e.g. a convolution's receptive fields gathered on the fly.
pub fn gemm_rows(
    a: impl RowSource,
    b: &PackedB,
    bias: Bias<'_>,
    epilogue: Epilogue,
    c: &mut [f32],
    ldc: usize,
) {
    check_out(a.rows(), b.n, c, ldc);
    gemm_isa(isa(), a, b, bias, epilogue, c, ldc);
}

/// [`gemm_rows`] with the kernels of `isa` (tests run every copy).
fn gemm_isa(
    isa: Isa,
    a: impl RowSource,
    b: &PackedB,
    bias: Bias<'_>,
    epilogue: Epilogue,
    c: &mut [f32],
    ldc: usize,
) {
    let (m, n) = (a.rows(), b.n);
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
        let dest = Dest {
            c: cblock,
            ldc,
            bias,
            epilogue,
        };
        gemm_block(isa, &a, i0, rows, b, dest);
    });
}

/// Where a block of rows of the product goes and what happens to it on
/// the way: `c` with row stride `ldc`, then the bias and the epilogue.
struct Dest<'a> {
    c: &'a mut [f32],
    ldc: usize,
    bias: Bias<'a>,
    epilogue: Epilogue,
}

/// Packs rows `i0..i0 + rows` of `a` and multiplies them into `dest`.
fn gemm_block(isa: Isa, a: &impl RowSource, i0: usize, rows: usize, b: &PackedB, dest: Dest<'_>) {
    let k = b.k;
    with_scratch(Slot::GemmA, rows.div_ceil(MR) * MR * k, |apack| {
        pack_rows(a, i0, rows, k, apack);
        gemm_packed_block(isa, apack, rows, b.rows(0, k), false, dest);
    });
}

/// [`gemm`] on the calling thread only (for callers that already run in
/// parallel), with `A` (`m × b.k()`) already packed: row `i`, column `kk`
/// at `(i / MR)·MR·k + kk·MR + i % MR`, the `ceil(m / MR)·MR − m` padding
/// rows zero. For operands written straight into this layout or reused
/// across calls (attention's keys).
pub fn gemm_packed_seq(
    apack: &[f32],
    m: usize,
    b: &PackedB,
    bias: Bias<'_>,
    c: &mut [f32],
    ldc: usize,
) {
    gemm_packed_rows(apack, m, b.rows(0, b.k), bias, false, c, ldc);
}

/// [`gemm_packed_seq`] with `A` (`m × keys.len()`, packed) multiplied by
/// rows `keys` of `b` only, added to what `c` holds when `accumulate`
/// (`C += A·B[keys]`), else written over it. For products summed over
/// blocks of the inner dimension (attention's key blocks).
pub fn gemm_packed_rows_of(
    apack: &[f32],
    m: usize,
    b: &PackedB,
    keys: std::ops::Range<usize>,
    accumulate: bool,
    c: &mut [f32],
    ldc: usize,
) {
    let view = b.rows(keys.start, keys.len());
    gemm_packed_rows(apack, m, view, Bias::None, accumulate, c, ldc);
}

/// Rows `k0..k0 + k` of a [`PackedB`]: in every column panel they are
/// contiguous, `b.k()·NR` floats from the next panel's.
#[derive(Clone, Copy)]
struct PanelRows<'a> {
    data: &'a [f32],
    /// Rows per panel in `data`.
    panel_k: usize,
    k0: usize,
    k: usize,
    n: usize,
}

impl PanelRows<'_> {
    /// Rows `pc..pc + kc` (of this view) of column panel `cp`.
    fn block(&self, cp: usize, pc: usize, kc: usize) -> &[f32] {
        let at = cp * self.panel_k * NR + (self.k0 + pc) * NR;
        &self.data[at..at + kc * NR]
    }
}

impl PackedB {
    fn rows(&self, k0: usize, k: usize) -> PanelRows<'_> {
        assert!(k0 + k <= self.k, "rows out of range");
        PanelRows {
            data: self.data.as_slice(),
            panel_k: self.k,
            k0,
            k,
            n: self.n,
        }
    }
}

fn gemm_packed_rows(
    apack: &[f32],
    m: usize,
    b: PanelRows<'_>,
    bias: Bias<'_>,
    accumulate: bool,
    c: &mut [f32],
    ldc: usize,
) {
    let (k, n) = (b.k, b.n);
    assert!(apack.len() >= m.div_ceil(MR) * MR * k, "packed A too small");
    check_out(m, n, c, ldc);
    if m == 0 || n == 0 {
        return;
    }
    let isa = isa();
    let c = &mut c[..(m - 1) * ldc + n];
    for (chunk, cblock) in c.chunks_mut(MC_MAX * ldc).enumerate() {
        let i0 = chunk * MC_MAX;
        let rows = MC_MAX.min(m - i0);
        let ap = &apack[i0 * k..(i0 + rows.div_ceil(MR) * MR) * k];
        let dest = Dest {
            c: cblock,
            ldc,
            bias,
            epilogue: Epilogue::None,
        };
        gemm_packed_block(isa, ap, rows, b, accumulate, dest);
    }
}

/// The blocked loops over one chunk of `rows` packed rows; `accumulate`
/// adds to C instead of overwriting it.
fn gemm_packed_block(
    isa: Isa,
    apack: &[f32],
    rows: usize,
    b: PanelRows<'_>,
    accumulate: bool,
    dest: Dest<'_>,
) {
    let Dest {
        c,
        ldc,
        bias,
        epilogue,
    } = dest;
    let (k, n) = (b.k, b.n);
    if k == 0 && accumulate {
        return;
    }
    let row_panels = rows.div_ceil(MR);
    let col_panels = n.div_ceil(NR);
    // Equal K blocks of at most KC (K = 6272 → 9 × 697, not 8 × 768 + 128).
    let k_blocks = k.div_ceil(KC).max(1);
    let kc_even = k.div_ceil(k_blocks);
    for g0 in (0..col_panels).step_by(NC_PANELS) {
        for kb in 0..k_blocks {
            let pc = kb * kc_even;
            let kc = kc_even.min(k - pc);
            for cp in g0..col_panels.min(g0 + NC_PANELS) {
                let bp = b.block(cp, pc, kc);
                let cols = NR.min(n - cp * NR);
                let st = Store {
                    first: kb == 0 && !accumulate,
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
                    let ct = CTile {
                        c: &mut c[rp * MR * ldc + cp * NR..],
                        ldc,
                        rows: r,
                        cols,
                    };
                    tile(isa, kc, ap, bp, ct, st);
                }
            }
        }
    }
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
        #[cfg_attr(not(target_arch = "x86_64"), allow(unused_mut))]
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
    fn from_transposed_packs_the_scaled_transpose() {
        for (n, k) in [(1, 1), (5, 3), (33, 300), (70, 513), (32, 0)] {
            let stride = k + 2;
            let a: Vec<f32> = (0..n * stride).map(|i| i as f32 * 0.25 - 7.0).collect();
            let a_ref = MatRef {
                data: &a,
                m: n,
                stride,
            };
            let got = PackedB::from_transposed(a_ref, k, 0.125);
            let want = PackedB::from_fn(k, n, |kk, j| a[j * stride + kk] * 0.125);
            assert_eq!(got.data.as_slice(), want.data.as_slice(), "({n},{k})");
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
            gemm(a_ref, &pb, Bias::None, &mut want, ldc);
            let mut got = vec![-1.0f32; m * ldc];
            gemm_packed_seq(&pack_a_rows(a_ref, k), m, &pb, Bias::None, &mut got, ldc);
            assert_eq!(got, want, "({m},{k},{n})");
        }
    }
}
