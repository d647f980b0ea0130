//! Element-wise functions: exact-erf GELU, sigmoid and softmax.
//!
//! DINOv2 uses `nn.GELU()` (the erf form); the common tanh approximation is
//! ~1e-3 off, far more than the golden tolerances allow. `erf` is not in
//! Rust's stable standard library, so it is evaluated here in `f64` from
//! Chebyshev expansions fitted for this crate (`tests/mapper_reference/
//! fit_erf.py`): erf(z)/z in z² on |z| < 2 (error < 2e-14) and the scaled
//! complementary function erfc(t)·e^{t²} on 2 ≤ t < 6 (relative error
//! < 3e-13); a continued fraction covers the far tail. That is far below
//! `f32` resolution and ~15× faster than a series, which matters because the
//! ViT-B MLPs evaluate GELU 48 million times per image.

/// Chebyshev coefficients of erf(z)/z in s = z²/2 − 1, for |z| < 2.
const ERF_SMALL: [f64; 15] = [
    0.741_555_282_042_401_6,
    -0.301_071_073_386_595,
    0.068_994_830_689_831_48,
    -0.013_916_271_264_722_27,
    0.002_420_799_522_433_471_4,
    -0.000_365_863_968_584_762_1,
    4.862_098_443_239_301e-5,
    -5.749_256_558_022_314_6e-6,
    6.113_243_578_186_41e-7,
    -5.899_101_539_120_947_6e-8,
    5.207_009_128_902_248e-9,
    -4.232_975_836_935_881e-10,
    3.188_116_139_429_802_7e-11,
    -2.236_165_706_635_757_7e-12,
    1.467_422_431_676_567_2e-13,
];

/// Chebyshev coefficients of erfc(t)·exp(t²) in s = (t − 4)/2, for 2 ≤ t < 6.
const ERFCX_MID: [f64; 19] = [
    0.154_548_932_544_114_2,
    -0.076_740_060_348_214_86,
    0.018_494_874_169_701_983,
    -0.004_337_233_595_514_181,
    0.000_991_683_907_723_805_1,
    -0.000_221_448_907_030_886_74,
    4.836_760_032_122_601e-5,
    -1.034_609_832_665_372_3e-5,
    2.169_871_943_176_304e-6,
    -4.466_493_754_971_409e-7,
    9.031_674_383_942_189e-8,
    -1.795_533_949_277_089_6e-8,
    3.512_080_056_221_724e-9,
    -6.763_532_430_041_171e-10,
    1.283_184_868_338_034_5e-10,
    -2.399_700_821_220_082_3e-11,
    4.425_945_165_581_447e-12,
    -8.054_665_830_348_286e-13,
    1.446_987_000_601_579_1e-13,
];

/// Σ c_k T_k(s) by Clenshaw's recurrence.
#[inline(always)]
fn chebyshev(c: &[f64], s: f64) -> f64 {
    let (mut b1, mut b2) = (0.0f64, 0.0f64);
    for &ck in c[1..].iter().rev() {
        let b0 = ck + 2.0 * s * b1 - b2;
        b2 = b1;
        b1 = b0;
    }
    c[0] + s * b1 - b2
}

/// erfc(t) for t ≥ 6 from the continued fraction
/// `erfc t = e^{-t²}/√π · 1/(t + (1/2)/(t + 1/(t + (3/2)/(t + …))))`.
fn erfc_far(t: f64) -> f64 {
    let mut f = t;
    for n in (1..=120).rev() {
        f = t + (f64::from(n) * 0.5) / f;
    }
    (-t * t).exp() / (std::f64::consts::PI.sqrt() * f)
}

/// erfc(t) for t ≥ 2.
fn erfc_tail(t: f64) -> f64 {
    if t < 6.0 {
        (-t * t).exp() * chebyshev(&ERFCX_MID, (t - 4.0) * 0.5)
    } else {
        erfc_far(t)
    }
}

/// The error function.
pub fn erf(x: f64) -> f64 {
    if x.is_nan() {
        x
    } else if x.abs() < 2.0 {
        x * chebyshev(&ERF_SMALL, x * x * 0.5 - 1.0)
    } else if x > 0.0 {
        1.0 - erfc_tail(x)
    } else {
        erfc_tail(-x) - 1.0
    }
}

/// The complementary error function, accurate in the upper tail.
pub fn erfc(x: f64) -> f64 {
    if x >= 2.0 {
        erfc_tail(x)
    } else {
        1.0 - erf(x)
    }
}

/// GELU with the exact erf: `x/2 · (1 + erf(x/√2))`.
#[inline]
pub fn gelu(x: f32) -> f32 {
    let x = f64::from(x);
    let z = x * std::f64::consts::FRAC_1_SQRT_2;
    // 1 + erf(z) = erfc(−z): the tail form keeps precision for very
    // negative x, where 1 + erf(z) would cancel.
    let phi2 = if z.abs() < 2.0 {
        1.0 + z * chebyshev(&ERF_SMALL, z * z * 0.5 - 1.0)
    } else if z > 0.0 {
        2.0 - erfc_tail(z)
    } else {
        erfc_tail(-z)
    };
    let y = (0.5 * x * phi2) as f32;
    // Flush the far negative tail (|y| < 1e-30, x < −11.3) to zero: tiny
    // values there would turn subnormal downstream and stall the fc2 GEMM.
    // PyTorch's own float GELU is already exactly 0 from x ≈ −5.5 on.
    if y.abs() < 1e-30 {
        0.0
    } else {
        y
    }
}

/// Applies [`gelu`] in place.
///
/// Most activations fall in |x| < 2√2, where GELU is one polynomial; that
/// branch-free form runs vectorised over a block, and the few tail values
/// are then recomputed from the saved inputs.
pub fn gelu_inplace(xs: &mut [f32]) {
    const TAIL: f32 = 2.0 * std::f32::consts::SQRT_2;
    super::par::for_each_chunk(xs, 1 << 14, |_, chunk| {
        let mut saved = [0.0f32; 256];
        for block in chunk.chunks_mut(256) {
            saved[..block.len()].copy_from_slice(block);
            for v in block.iter_mut() {
                let x = f64::from(*v);
                let z = (x * std::f64::consts::FRAC_1_SQRT_2).clamp(-2.0, 2.0);
                *v = (0.5 * x * (1.0 + z * chebyshev(&ERF_SMALL, z * z * 0.5 - 1.0))) as f32;
            }
            for (v, &x) in block.iter_mut().zip(&saved) {
                if x.abs() >= TAIL || x.is_nan() {
                    *v = gelu(x);
                }
            }
        }
    });
}

/// The logistic function.
pub fn sigmoid(x: f32) -> f32 {
    (1.0 / (1.0 + (-f64::from(x)).exp())) as f32
}

/// `exp` for arguments ≤ 0 (softmax after subtracting the maximum), within
/// 2 ulp of the exact value: `x = n·ln2 + r` with |r| ≤ ln2/2 (ln2 split
/// Cody–Waite style), a degree-7 Taylor polynomial for e^r (truncation
/// 6e-9, below `f32` resolution) and 2^n assembled in the exponent bits.
/// Branch-free so the softmax loop vectorises; rounding uses the 1.5·2^23
/// trick because x86-64's baseline has no vector round instruction.
///
/// Results below e^-75 (3e-33) are returned as 0: after normalisation they
/// would otherwise become subnormal, and one subnormal operand makes a
/// vector FMA ~100× slower (it cost ~40% of the ViT-B run time). Their
/// contribution to any attention output is below 1e-30.
#[inline(always)]
fn exp_nonpositive(x: f32) -> f32 {
    const LN2_HI: f32 = 0.693_359_4;
    const LN2_LO: f32 = -2.121_944_4e-4;
    const ROUND: f32 = 12_582_912.0; // 1.5 · 2^23
    let xc = x.max(-75.0);
    let shifted = xc * std::f32::consts::LOG2_E + ROUND;
    let n = shifted - ROUND;
    let r = (xc - n * LN2_HI) - n * LN2_LO;
    let p = 1.0
        + r * (1.0
            + r * (0.5
                + r * (1.0 / 6.0
                    + r * (1.0 / 24.0
                        + r * (1.0 / 120.0 + r * (1.0 / 720.0 + r * (1.0 / 5040.0)))))));
    // n as an integer, read from the mantissa: avoids a saturating cast
    // that would keep the loop scalar.
    let ni = shifted.to_bits() as i32 - ROUND.to_bits() as i32;
    let scale = f32::from_bits(((ni + 127) as u32) << 23);
    // A bit mask rather than `if`, which LLVM would turn into a branch.
    let keep = u32::from(x >= -75.0).wrapping_neg();
    f32::from_bits((p * scale).to_bits() & keep)
}

/// Numerically stable softmax of a slice, in place.
pub fn softmax_inplace(xs: &mut [f32]) {
    let max = xs.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    if !max.is_finite() {
        // All −inf (or NaN): fall back to the plain definition.
        let sum: f32 = xs.iter().map(|v| (v - max).exp()).sum();
        xs.iter_mut().for_each(|v| *v = (*v - max).exp() / sum);
        return;
    }
    let mut lanes = [0.0f32; 8];
    let mut chunks = xs.chunks_exact_mut(8);
    for c in &mut chunks {
        // A fixed-size view lets LLVM vectorise the eight lanes.
        let c: &mut [f32; 8] = c.try_into().expect("chunks of 8");
        for j in 0..8 {
            c[j] = exp_nonpositive(c[j] - max);
            lanes[j] += c[j];
        }
    }
    for v in chunks.into_remainder() {
        *v = exp_nonpositive(*v - max);
        lanes[0] += *v;
    }
    let sum: f64 = lanes.iter().map(|&l| f64::from(l)).sum();
    let inv = (1.0 / sum) as f32;
    xs.iter_mut().for_each(|v| *v *= inv);
}

#[cfg(test)]
mod tests {
    use super::*;

    const FRAC_2_SQRT_PI: f64 = std::f64::consts::FRAC_2_SQRT_PI;

    #[test]
    fn erf_reference_values() {
        // Reference values from CPython's math.erf / math.erfc.
        for (x, want) in [
            (0.0, 0.0),
            (0.1, 0.112_462_916_018_284_9),
            (0.5, 0.520_499_877_813_046_5),
            (1.0, 0.842_700_792_949_714_9),
            (2.0, 0.995_322_265_018_952_7),
            (2.4999, 0.999_592_830_099_666_6),
            (3.0, 0.999_977_909_503_001_4),
            (-1.5, -0.966_105_146_475_310_7),
        ] {
            assert!(
                (erf(x) - want).abs() < 2e-14,
                "erf({x}) = {} want {want}",
                erf(x)
            );
        }
        for (x, want) in [
            (2.5, 4.069_520_174_449_59e-4),
            (3.0, 2.209_049_699_858_544e-5),
            (5.0, 1.537_459_794_428_035e-12),
        ] {
            assert!(
                ((erfc(x) - want) / want).abs() < 5e-13,
                "erfc({x}) = {} want {want}",
                erfc(x)
            );
        }
    }

    #[test]
    fn gelu_values() {
        // gelu(1) = 0.5·(1 + erf(1/√2)) = 0.841344746…
        assert!((f64::from(gelu(1.0)) - 0.841_344_746_068_543).abs() < 1e-7);
        assert!((f64::from(gelu(-3.0)) + 0.004_049_694_094_890_287).abs() < 1e-9);
        assert_eq!(gelu(0.0), 0.0);
        assert_eq!(gelu(10.0), 10.0);
    }

    #[test]
    fn fast_exp_within_two_ulp() {
        let mut x = 0.0f32;
        while x > -90.0 {
            let (got, want) = (exp_nonpositive(x), f64::from(x).exp());
            if x >= -75.0 {
                let ulp = f64::from(f32::EPSILON) * want;
                assert!(
                    (f64::from(got) - want).abs() <= 2.0 * ulp,
                    "exp({x}) = {got}, want {want}"
                );
            }
            x -= 0.000_731;
        }
        assert_eq!(exp_nonpositive(-100.0), 0.0);
        assert_eq!(exp_nonpositive(-75.5), 0.0);
        assert_eq!(exp_nonpositive(0.0), 1.0);
    }

    #[test]
    fn gelu_matches_erf_definition_densely() {
        // The fitted expansions against the slow but simple Taylor series /
        // continued fraction definitions, across all three regions.
        let mut x = -12.0f64;
        while x < 12.0 {
            // Exactly the f32 argument, so only the function is compared.
            let x32 = x as f32;
            let xe = f64::from(x32);
            let want = 0.5 * xe * slow_erfc(-xe / std::f64::consts::SQRT_2);
            let got = f64::from(gelu(x32));
            let tol = f64::from(f32::EPSILON) * want.abs().max(1e-30)
                + if want.abs() < 1e-30 { 1e-30 } else { 0.0 };
            assert!(
                (got - want).abs() <= tol,
                "gelu({x32}) = {got}, want {want}"
            );
            x += 0.001_37;
        }
    }

    /// Reference erfc: Taylor series below 2.5, continued fraction above.
    fn slow_erfc(x: f64) -> f64 {
        if x.abs() < 2.5 {
            let (x2, mut term, mut sum, mut n) = (x * x, x, x, 0.0f64);
            loop {
                n += 1.0;
                term *= -x2 / n;
                let add = term / (2.0 * n + 1.0);
                sum += add;
                if add.abs() <= 1e-17 * sum.abs() {
                    break;
                }
            }
            1.0 - sum * FRAC_2_SQRT_PI
        } else if x > 0.0 {
            let mut f = x;
            for n in (1..=200).rev() {
                f = x + (f64::from(n) * 0.5) / f;
            }
            (-x * x).exp() / (std::f64::consts::PI.sqrt() * f)
        } else {
            2.0 - slow_erfc(-x)
        }
    }

    #[test]
    fn gelu_inplace_agrees_with_scalar() {
        let mut xs: Vec<f32> = (0..5000).map(|i| (i as f32 - 2500.0) * 0.0071).collect();
        xs.extend([
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            2.828_427,
            -2.828_427,
        ]);
        let want: Vec<f32> = xs.iter().map(|&x| gelu(x)).collect();
        gelu_inplace(&mut xs);
        for (g, w) in xs.iter().zip(&want) {
            assert!(
                g == w || (g.is_nan() && w.is_nan()) || (g - w).abs() <= 1e-7 * w.abs(),
                "{g} vs {w}"
            );
        }
    }

    #[test]
    fn softmax_sums_to_one() {
        let mut v = [1000.0f32, 1000.0, 999.0];
        softmax_inplace(&mut v);
        assert!((v.iter().sum::<f32>() - 1.0).abs() < 1e-6);
        assert!((v[0] - v[1]).abs() < 1e-9);
    }
}
