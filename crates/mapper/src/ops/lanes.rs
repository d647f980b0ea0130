//! A few `f32` vector operations over whole registers, so that a kernel is
//! written once over [`Lanes`] and each of its instruction-set copies
//! ([`super::simd`]) works on that set's register width. Written per lane
//! in one long loop, the attention softmax's exponential left LLVM's
//! vectoriser with one dependent chain at a time; written per register,
//! several chains run side by side.
//!
//! Every operation is the IEEE operation of the scalar code (no fused
//! multiply-add), so all lane types give bit-identical results.

/// A vector of [`Lanes::N`] `f32` values.
pub(crate) trait Lanes: Copy {
    /// Values per vector.
    const N: usize;
    /// [`Lanes::N`] `f64` accumulators.
    type Sums: Copy;

    /// Every lane `v`.
    fn splat(v: f32) -> Self;
    /// The first [`Lanes::N`] values of `s`.
    fn load(s: &[f32]) -> Self;
    /// The first `len` values of `s`, the other lanes `fill`.
    fn load_partial(s: &[f32], len: usize, fill: f32) -> Self;
    /// Lanes `from..N` written to `d[0..N - from]`.
    fn store_from(self, from: usize, d: &mut [f32]);
    /// Lanes `0..len` written to `d[0..len]`.
    fn store_prefix(self, len: usize, d: &mut [f32]);
    /// `self + o`.
    fn add(self, o: Self) -> Self;
    /// `self − o`.
    fn sub(self, o: Self) -> Self;
    /// `self · o`.
    fn mul(self, o: Self) -> Self;
    /// `if self > o { self } else { o }` per lane (NaN in `self` gives `o`).
    fn max_or(self, o: Self) -> Self;
    /// `self` in the lanes where `x >= lim`, `+0` in the others (NaN `x`
    /// included).
    fn zero_unless_ge(self, x: Self, lim: Self) -> Self;
    /// `2^n` for the lanes of `shifted = n + ROUND` (see [`super::exp`]):
    /// `n` read from the mantissa and placed in the exponent bits.
    fn pow2_of_rounded(shifted: Self, round: Self) -> Self;
    /// Zero accumulators.
    fn wide_zero() -> Self::Sums;
    /// `acc + f64::from(self)` per lane.
    fn wide_add(acc: Self::Sums, v: Self) -> Self::Sums;
    /// The accumulators into `d[0..N]`.
    fn wide_store(acc: Self::Sums, d: &mut [f64]);
}

/// One value: the scalar definitions the vector types must reproduce.
impl Lanes for f32 {
    const N: usize = 1;
    type Sums = f64;

    #[inline(always)]
    fn splat(v: f32) -> Self {
        v
    }
    #[inline(always)]
    fn load(s: &[f32]) -> Self {
        s[0]
    }
    #[inline(always)]
    fn load_partial(s: &[f32], len: usize, fill: f32) -> Self {
        if len > 0 {
            s[0]
        } else {
            fill
        }
    }
    #[inline(always)]
    fn store_from(self, from: usize, d: &mut [f32]) {
        if from == 0 {
            d[0] = self;
        }
    }
    #[inline(always)]
    fn store_prefix(self, len: usize, d: &mut [f32]) {
        if len > 0 {
            d[0] = self;
        }
    }
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        self + o
    }
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        self - o
    }
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        self * o
    }
    #[inline(always)]
    fn max_or(self, o: Self) -> Self {
        // `if` rather than `f32::max`: the same result (NaN included), and
        // LLVM vectorises a compare-and-select but not `max`'s NaN rule.
        if self > o {
            self
        } else {
            o
        }
    }
    #[inline(always)]
    fn zero_unless_ge(self, x: Self, lim: Self) -> Self {
        // A bit mask rather than `if`, which LLVM would turn into a branch.
        let keep = u32::from(x >= lim).wrapping_neg();
        f32::from_bits(self.to_bits() & keep)
    }
    #[inline(always)]
    fn pow2_of_rounded(shifted: Self, round: Self) -> Self {
        pow2_of_rounded(shifted, round)
    }
    #[inline(always)]
    fn wide_zero() -> f64 {
        0.0
    }
    #[inline(always)]
    fn wide_add(acc: f64, v: Self) -> f64 {
        acc + f64::from(v)
    }
    #[inline(always)]
    fn wide_store(acc: f64, d: &mut [f64]) {
        d[0] = acc;
    }
}

/// `N` lanes as an array: LLVM turns each of these element-wise loops into
/// one vector instruction of the instruction set the kernel was compiled
/// for (`N = 16` in the AVX-512 copy, 8 in the AVX2 and baseline ones).
#[derive(Clone, Copy)]
pub(crate) struct Vector<const N: usize>([f32; N]);

/// The baseline copy's lanes (two SSE registers, or two SIMD128 vectors
/// on wasm32 built with `+simd128`, as the app is: `.cargo/config.toml`).
pub(crate) type Portable = Vector<8>;

impl<const N: usize> Lanes for Vector<N> {
    const N: usize = N;
    type Sums = [f64; N];

    #[inline(always)]
    fn splat(v: f32) -> Self {
        Vector([v; N])
    }
    #[inline(always)]
    fn load(s: &[f32]) -> Self {
        Vector(s[..N].try_into().expect("N lanes"))
    }
    #[inline(always)]
    fn load_partial(s: &[f32], len: usize, fill: f32) -> Self {
        let mut v = [fill; N];
        v[..len].copy_from_slice(&s[..len]);
        Vector(v)
    }
    #[inline(always)]
    fn store_from(self, from: usize, d: &mut [f32]) {
        d[..N - from].copy_from_slice(&self.0[from..]);
    }
    #[inline(always)]
    fn store_prefix(self, len: usize, d: &mut [f32]) {
        d[..len].copy_from_slice(&self.0[..len]);
    }
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Vector(std::array::from_fn(|i| self.0[i] + o.0[i]))
    }
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Vector(std::array::from_fn(|i| self.0[i] - o.0[i]))
    }
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        Vector(std::array::from_fn(|i| self.0[i] * o.0[i]))
    }
    #[inline(always)]
    fn max_or(self, o: Self) -> Self {
        Vector(std::array::from_fn(|i| self.0[i].max_or(o.0[i])))
    }
    #[inline(always)]
    fn zero_unless_ge(self, x: Self, lim: Self) -> Self {
        Vector(std::array::from_fn(|i| {
            self.0[i].zero_unless_ge(x.0[i], lim.0[i])
        }))
    }
    #[inline(always)]
    fn pow2_of_rounded(shifted: Self, round: Self) -> Self {
        Vector(std::array::from_fn(|i| {
            pow2_of_rounded(shifted.0[i], round.0[i])
        }))
    }
    #[inline(always)]
    fn wide_zero() -> [f64; N] {
        [0.0; N]
    }
    #[inline(always)]
    fn wide_add(acc: [f64; N], v: Self) -> [f64; N] {
        std::array::from_fn(|i| acc[i] + f64::from(v.0[i]))
    }
    #[inline(always)]
    fn wide_store(acc: [f64; N], d: &mut [f64]) {
        d[..N].copy_from_slice(&acc);
    }
}

/// `2^n` from `shifted = n + round` (`round` = 1.5·2^23), for one value.
#[inline(always)]
pub(crate) fn pow2_of_rounded(shifted: f32, round: f32) -> f32 {
    // n as an integer, read from the mantissa: no saturating cast, which
    // would keep a loop scalar.
    let n = shifted.to_bits() as i32 - round.to_bits() as i32;
    f32::from_bits(((n + 127) as u32) << 23)
}
