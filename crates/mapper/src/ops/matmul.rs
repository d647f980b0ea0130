//! Blocked single-precision matrix product `C = A·B (+ bias)`.
//!
//! `B` is always a weight-like operand packed once into column panels of
//! [`NR`] (`[panel][k][NR]`, zero padded), so the inner kernel streams both
//! operands contiguously; `A` is repacked per cache block. The K dimension is
//! blocked by `KC` so a B block stays in L2 while it is reused by all row
//! panels of a thread's M chunk. On x86-64 an AVX2+FMA copy of the kernel is
//! chosen at run time; elsewhere the portable kernel auto-vectorises.

use super::par;

/// Columns per packed panel of `B`.
pub const NR: usize = 16;
const MR: usize = 4;
const KC: usize = 256;
const MC_MAX: usize = 64;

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

/// [`gemm`] on the calling thread only, for callers that already run in
/// parallel (blocked attention).
pub fn gemm_seq(a: MatRef<'_>, b: &PackedB, bias: Bias<'_>, c: &mut [f32], ldc: usize) {
    let (m, k, n) = (a.m, b.k, b.n);
    assert!(
        ldc >= n && c.len() >= m.saturating_sub(1) * ldc + n,
        "output too small"
    );
    assert!(
        m == 0 || a.data.len() >= (m - 1) * a.stride + k,
        "A too small"
    );
    if m == 0 || n == 0 {
        return;
    }
    let c = &mut c[..(m - 1) * ldc + n];
    for (chunk, cblock) in c.chunks_mut(MC_MAX * ldc).enumerate() {
        let i0 = chunk * MC_MAX;
        gemm_block(a, i0, MC_MAX.min(m - i0), b, bias, cblock, ldc);
    }
}

/// `C[i][j] = Σ_k A[i][k]·B[k][j] + bias[j]`, written into `c` with row
/// stride `ldc` (only the first `b.n()` columns of each row are touched).
pub fn gemm(a: MatRef<'_>, b: &PackedB, bias: Bias<'_>, c: &mut [f32], ldc: usize) {
    let (m, k, n) = (a.m, b.k, b.n);
    assert!(
        ldc >= n && c.len() >= m.saturating_sub(1) * ldc + n,
        "output too small"
    );
    assert!(
        m == 0 || a.data.len() >= (m - 1) * a.stride + k,
        "A too small"
    );
    if m == 0 || n == 0 {
        return;
    }
    // Enough chunks for every thread, but no taller than MC_MAX rows.
    let mc = (m.div_ceil(4 * par::threads()).div_ceil(MR) * MR).clamp(MR, MC_MAX);
    let c = &mut c[..(m - 1) * ldc + n];
    par::for_each_chunk(c, mc * ldc, |chunk, cblock| {
        let i0 = chunk * mc;
        let rows = mc.min(m - i0);
        gemm_block(a, i0, rows, b, bias, cblock, ldc);
    });
}

fn gemm_block(
    a: MatRef<'_>,
    i0: usize,
    rows: usize,
    b: &PackedB,
    bias: Bias<'_>,
    c: &mut [f32],
    ldc: usize,
) {
    let (k, n) = (b.k, b.n);
    let row_panels = rows.div_ceil(MR);
    let mut apack = vec![0.0f32; row_panels * MR * KC];
    let col_panels = n.div_ceil(NR);
    let mut pc = 0;
    while pc < k.max(1) {
        let kc = KC.min(k - pc);
        // Pack A[i0.., pc..pc+kc] as [row panel][kk][MR], zero padded.
        for rp in 0..row_panels {
            let dst = &mut apack[rp * MR * kc..(rp + 1) * MR * kc];
            for r in 0..MR {
                let i = rp * MR + r;
                if i < rows {
                    let src = &a.data[(i0 + i) * a.stride + pc..(i0 + i) * a.stride + pc + kc];
                    for (kk, &v) in src.iter().enumerate() {
                        dst[kk * MR + r] = v;
                    }
                } else {
                    for kk in 0..kc {
                        dst[kk * MR + r] = 0.0;
                    }
                }
            }
        }
        let wide = wide_kernel_available();
        for cp in 0..col_panels {
            let bp = &b.data[cp * k * NR + pc * NR..cp * k * NR + (pc + kc) * NR];
            let cols = NR.min(n - cp * NR);
            let mut store = |rp: usize, acc: &Acc| {
                let rmax = MR.min(rows - rp * MR);
                for (r, acc_row) in acc.iter().enumerate().take(rmax) {
                    let at = (rp * MR + r) * ldc + cp * NR;
                    let crow = &mut c[at..at + cols];
                    if pc == 0 {
                        match bias {
                            Bias::None => crow.copy_from_slice(&acc_row[..cols]),
                            Bias::Col(bv) => {
                                for (jj, cv) in crow.iter_mut().enumerate() {
                                    *cv = acc_row[jj] + bv[cp * NR + jj];
                                }
                            }
                        }
                    } else {
                        for (cv, &av) in crow.iter_mut().zip(acc_row) {
                            *cv += av;
                        }
                    }
                }
            };
            let panel = |rp: usize| &apack[rp * MR * kc..(rp + 1) * MR * kc];
            let mut rp = 0;
            while rp < row_panels {
                if wide && rp + 3 < row_panels {
                    let accs = kernel_quad(
                        kc,
                        [panel(rp), panel(rp + 1), panel(rp + 2), panel(rp + 3)],
                        bp,
                    );
                    for (q, acc) in accs.iter().enumerate() {
                        store(rp + q, acc);
                    }
                    rp += 4;
                } else if wide && rp + 1 < row_panels {
                    let [a0, a1] = kernel_pair(kc, panel(rp), panel(rp + 1), bp);
                    store(rp, &a0);
                    store(rp + 1, &a1);
                    rp += 2;
                } else {
                    store(rp, &kernel(kc, panel(rp), bp));
                    rp += 1;
                }
            }
        }
        if k == 0 {
            break;
        }
        pc += kc;
    }
}

type Acc = [[f32; NR]; MR];

#[inline(always)]
fn kernel_portable(kc: usize, ap: &[f32], bp: &[f32]) -> Acc {
    let mut acc = [[0.0f32; NR]; MR];
    for (a, b) in ap.chunks_exact(MR).zip(bp.chunks_exact(NR)).take(kc) {
        for r in 0..MR {
            for j in 0..NR {
                acc[r][j] += a[r] * b[j];
            }
        }
    }
    acc
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn kernel_fma(kc: usize, ap: &[f32], bp: &[f32]) -> Acc {
    let mut acc = [[0.0f32; NR]; MR];
    for (a, b) in ap.chunks_exact(MR).zip(bp.chunks_exact(NR)).take(kc) {
        for r in 0..MR {
            for j in 0..NR {
                acc[r][j] = a[r].mul_add(b[j], acc[r][j]);
            }
        }
    }
    acc
}

/// Eight rows at once with AVX-512: each 16-wide B row fills one register,
/// so 8 accumulators keep both FMA ports busy (AVX2 would run out of
/// registers at this size).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
unsafe fn kernel_pair_avx512(kc: usize, ap0: &[f32], ap1: &[f32], bp: &[f32]) -> [Acc; 2] {
    let mut acc0 = [[0.0f32; NR]; MR];
    let mut acc1 = [[0.0f32; NR]; MR];
    for ((a0, a1), b) in ap0
        .chunks_exact(MR)
        .zip(ap1.chunks_exact(MR))
        .zip(bp.chunks_exact(NR))
        .take(kc)
    {
        for r in 0..MR {
            for j in 0..NR {
                acc0[r][j] = a0[r].mul_add(b[j], acc0[r][j]);
                acc1[r][j] = a1[r].mul_add(b[j], acc1[r][j]);
            }
        }
    }
    [acc0, acc1]
}

/// Sixteen rows at once with AVX-512: sixteen accumulators hide the FMA
/// latency (eight, as in the pair kernel, only just cover two ports of
/// four-cycle FMAs), and each B row loaded is used sixteen times.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
unsafe fn kernel_quad_avx512(kc: usize, ap: [&[f32]; 4], bp: &[f32]) -> [Acc; 4] {
    let mut acc = [[[0.0f32; NR]; MR]; 4];
    // Iterators, not indices: no bounds checks between the FMAs, so the B
    // row is loaded once per step.
    let steps = ap[0]
        .chunks_exact(MR)
        .zip(ap[1].chunks_exact(MR))
        .zip(ap[2].chunks_exact(MR))
        .zip(ap[3].chunks_exact(MR))
        .zip(bp.chunks_exact(NR))
        .take(kc);
    for ((((a0, a1), a2), a3), b) in steps {
        for (q, a) in [a0, a1, a2, a3].into_iter().enumerate() {
            for r in 0..MR {
                for j in 0..NR {
                    acc[q][r][j] = a[r].mul_add(b[j], acc[q][r][j]);
                }
            }
        }
    }
    acc
}

#[inline]
fn kernel_quad(kc: usize, ap: [&[f32]; 4], bp: &[f32]) -> [Acc; 4] {
    #[cfg(target_arch = "x86_64")]
    {
        // SAFETY: only called when wide_kernel_available() said yes.
        unsafe { kernel_quad_avx512(kc, ap, bp) }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        ap.map(|a| kernel(kc, a, bp))
    }
}

fn wide_kernel_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx512f") && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

#[inline]
fn kernel_pair(kc: usize, ap0: &[f32], ap1: &[f32], bp: &[f32]) -> [Acc; 2] {
    #[cfg(target_arch = "x86_64")]
    {
        // SAFETY: only called when wide_kernel_available() said yes.
        unsafe { kernel_pair_avx512(kc, ap0, ap1, bp) }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        [kernel(kc, ap0, bp), kernel(kc, ap1, bp)]
    }
}

#[inline]
fn kernel(kc: usize, ap: &[f32], bp: &[f32]) -> Acc {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the CPU supports the features the function enables.
            return unsafe { kernel_fma(kc, ap, bp) };
        }
    }
    kernel_portable(kc, ap, bp)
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

    #[test]
    fn matches_naive_on_ragged_sizes() {
        for &(m, k, n) in &[
            (1, 1, 1),
            (5, 3, 17),
            (70, 300, 33),
            (9, 513, 16),
            (3, 0, 4),
        ] {
            let a: Vec<f32> = (0..m * k).map(|i| ((i * 7919) % 13) as f32 - 6.0).collect();
            let b: Vec<f32> = (0..k * n)
                .map(|i| ((i * 104_729) % 11) as f32 * 0.5 - 2.0)
                .collect();
            let bias: Vec<f32> = (0..n).map(|j| j as f32).collect();
            let pb = PackedB::from_kn(&b, k, n);
            let mut c = vec![f32::NAN; m * n];
            gemm(
                MatRef {
                    data: &a,
                    m,
                    stride: k,
                },
                &pb,
                Bias::Col(&bias),
                &mut c,
                n,
            );
            let want = naive(&a, &b, m, k, n);
            for i in 0..m * n {
                // Small integers: every partial sum is exact in f32.
                assert_eq!(
                    f64::from(c[i]),
                    want[i] + (i % n) as f64,
                    "({m},{k},{n}) at {i}"
                );
            }
        }
    }
}
