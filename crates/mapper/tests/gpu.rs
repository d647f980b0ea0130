//! The wgpu backend against independent references: the PyTorch goldens
//! (reduced model on the Lund photo) and the CPU backend's operators, which
//! are themselves verified against those goldens.
//!
//! Needs a GPU adapter; without one every test prints a notice and passes,
//! unless `MAPIT_REQUIRE_GPU=1`, which makes a missing adapter a failure (CI
//! installs lavapipe, a software Vulkan driver: `apt-get install -y
//! mesa-vulkan-drivers`).
#![cfg(feature = "wgpu")]

use std::sync::OnceLock;

use mapit_mapper::decoder::ConvSpec;
use mapit_mapper::ops::activation::{gelu, softmax_inplace};
use mapit_mapper::ops::conv::Conv2d;
use mapit_mapper::ops::matmul::{gemm, Bias, MatRef, PackedB};
use mapit_mapper::ops::norm::{instance_norm_hwc, layer_norm};
use mapit_mapper::ops::resize::resize_bilinear_hwc;
use mapit_mapper::wgpu::{
    api, request_device, GpuBackend, GpuError, GpuOptions, Kernels, WeightPrecision,
};
use mapit_mapper::{dtype, preprocess, CpuBackend, ForwardError, ModelCamera, Tensor, Weights};

mod common;
use common::{input, max_abs_diff, npy, read};

const INSTALL_HINT: &str = "apt-get update && apt-get install -y mesa-vulkan-drivers";

/// A device, or `None` (with a notice) when there is no adapter and
/// `MAPIT_REQUIRE_GPU` is not `1`.
fn device() -> Option<(api::Device, api::Queue)> {
    static DEVICE: OnceLock<Option<(api::Device, api::Queue)>> = OnceLock::new();
    DEVICE
        .get_or_init(|| match pollster::block_on(request_device()) {
            Ok((device, queue, info)) => {
                eprintln!("GPU adapter: {} ({:?}, {})", info.name, info.backend, info.driver_info);
                Some((device, queue))
            }
            Err(e) => {
                if std::env::var("MAPIT_REQUIRE_GPU").as_deref() == Ok("1") {
                    panic!("MAPIT_REQUIRE_GPU=1 but {e}\nA software Vulkan driver is enough: {INSTALL_HINT}");
                }
                eprintln!("skipping GPU tests: {e}\n(set MAPIT_REQUIRE_GPU=1 to make this a failure)");
                None
            }
        })
        .clone()
}

fn kernels() -> Option<&'static Kernels> {
    static K: OnceLock<Option<Kernels>> = OnceLock::new();
    K.get_or_init(|| {
        let (d, q) = device()?;
        Some(
            pollster::block_on(Kernels::new(d, q, GpuOptions::default())).expect("kernels compile"),
        )
    })
    .as_ref()
}

/// Deterministic values in [-1, 1).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 40) as f32 / (1u64 << 23) as f32 - 1.0
    }

    fn vec(&mut self, n: usize, scale: f32) -> Vec<f32> {
        (0..n).map(|_| scale * self.next()).collect()
    }
}

fn max_diff(got: &[f32], want: &[f32]) -> f32 {
    assert_eq!(got.len(), want.len(), "lengths");
    got.iter()
        .zip(want)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f32, f32::max)
}

fn max_abs(v: &[f32]) -> f32 {
    v.iter().map(|x| x.abs()).fold(0.0f32, f32::max)
}

/// Both backends sum `k` f32 products in different orders; their rounding
/// errors grow like √k ulps of the result's magnitude.
fn dot_tolerance(k: usize, want: &[f32]) -> f32 {
    2.0 * f32::EPSILON * (k as f32).sqrt() * max_abs(want).max(1.0)
}

fn cpu_linear(a: &[f32], m: usize, k: usize, w: &[f32], n: usize, bias: &[f32]) -> Vec<f32> {
    let mut c = vec![0.0f32; m * n];
    gemm(
        MatRef {
            data: a,
            m,
            stride: k,
        },
        &PackedB::from_nk(w, n, k),
        Bias::Col(bias),
        &mut c,
        n,
    );
    c
}

#[test]
fn matmul_matches_cpu_on_odd_sizes() {
    let Some(k) = kernels() else { return };
    let mut rng = Rng(1);
    for (m, kk, n) in [
        (1, 1, 1),
        (5, 3, 17),
        (70, 300, 33),
        (129, 65, 3),
        (64, 16, 64),
        (3, 1000, 130),
    ] {
        let a = rng.vec(m * kk, 1.0);
        let w = rng.vec(n * kk, 1.0);
        let b = rng.vec(n, 1.0);
        let got = pollster::block_on(k.matmul(&a, (m, kk, n), &w, Some(&b))).unwrap();
        let want = cpu_linear(&a, m, kk, &w, n, &b);
        let d = max_diff(&got, &want);
        eprintln!(
            "matmul {m}×{kk}×{n}: max |Δ| = {d:.2e} (max |ref| {:.2})",
            max_abs(&want)
        );
        assert!(d <= dot_tolerance(kk, &want), "{m}×{kk}×{n}: {d}");
    }
}

#[test]
fn gelu_matches_cpu_erf() {
    let Some(k) = kernels() else { return };
    let mut x: Vec<f32> = (0..60_000).map(|i| -15.0 + i as f32 * 5e-4).collect();
    x.extend([
        0.0,
        -0.0,
        0.875 * std::f32::consts::SQRT_2,
        6.0 * std::f32::consts::SQRT_2,
        1e-20,
        -1e-20,
        50.0,
        -50.0,
    ]);
    let got = pollster::block_on(k.gelu(&x)).unwrap();
    let mut worst = 0.0f32;
    for (&xi, &g) in x.iter().zip(&got) {
        let want = gelu(xi);
        // Within one f32 ulp of the result (the CPU rounds the exact value
        // once; the GPU's f32 evaluation adds < 1e-7 of erf error).
        let tol = 1.2e-7 * xi.abs().max(1.0);
        let d = (g - want).abs();
        worst = worst.max(d / xi.abs().max(1.0));
        assert!(d <= tol, "gelu({xi}) = {g}, CPU {want}");
    }
    eprintln!("gelu: max |Δ|/max(1,|x|) = {worst:.2e}");
}

#[test]
fn softmax_matches_cpu() {
    let Some(k) = kernels() else { return };
    let mut rng = Rng(2);
    for len in [1, 7, 256, 1301] {
        let x = rng.vec(5 * len, 30.0);
        let got = pollster::block_on(k.softmax_rows(&x, len)).unwrap();
        let mut want = x.clone();
        want.chunks_exact_mut(len).for_each(softmax_inplace);
        let d = max_diff(&got, &want);
        eprintln!("softmax rows of {len}: max |Δ| = {d:.2e}");
        assert!(d <= 1e-6, "len {len}: {d}");
    }
}

#[test]
fn layer_norm_matches_cpu() {
    let Some(k) = kernels() else { return };
    let mut rng = Rng(3);
    for d in [128, 768, 1000] {
        // A large common offset: the two-pass variance must not cancel.
        let x: Vec<f32> = rng.vec(9 * d, 3.0).iter().map(|v| v + 50.0).collect();
        let g = rng.vec(d, 1.0);
        let b = rng.vec(d, 1.0);
        let got = pollster::block_on(k.layer_norm(&x, &g, &b, 1e-6)).unwrap();
        let mut want = vec![0.0f32; x.len()];
        layer_norm(&x, d, &g, &b, 1e-6, &mut want);
        let diff = max_diff(&got, &want);
        eprintln!("layer norm d={d}: max |Δ| = {diff:.2e}");
        assert!(diff <= 2e-5, "d {d}: {diff}");
    }
}

/// Reference attention from the CPU operators, the way `vit.rs` computes it.
fn cpu_attention(qkv: &[f32], n: usize, heads: usize) -> Vec<f32> {
    let e = qkv.len() / (3 * n);
    let d = e / heads;
    let scale = (d as f32).powf(-0.5);
    let mut out = vec![0.0f32; n * e];
    let mut scores = vec![0.0f32; n * n];
    for h in 0..heads {
        let q: Vec<f32> = (0..n * d)
            .map(|i| qkv[(i / d) * 3 * e + h * d + i % d] * scale)
            .collect();
        let kt = PackedB::from_fn(d, n, |kk, j| qkv[j * 3 * e + e + h * d + kk]);
        gemm(
            MatRef {
                data: &q,
                m: n,
                stride: d,
            },
            &kt,
            Bias::None,
            &mut scores,
            n,
        );
        scores.chunks_exact_mut(n).for_each(softmax_inplace);
        let v = PackedB::from_fn(n, d, |kk, j| qkv[kk * 3 * e + 2 * e + h * d + j]);
        gemm(
            MatRef {
                data: &scores,
                m: n,
                stride: n,
            },
            &v,
            Bias::None,
            &mut out[h * d..],
            e,
        );
    }
    out
}

#[test]
fn attention_matches_cpu_across_chunks() {
    let Some(k) = kernels() else { return };
    let Some((device, queue)) = device() else {
        return;
    };
    let (n, heads) = (150, 3);
    let e = heads * 64;
    // 40 query rows per chunk: four chunks, the last one partial.
    let small = GpuOptions {
        attention_scratch_bytes: (4 * heads * n * 40) as u64,
        ..GpuOptions::default()
    };
    let chunked = pollster::block_on(Kernels::new(device, queue, small)).unwrap();
    let mut rng = Rng(4);
    let qkv = rng.vec(n * 3 * e, 2.0);
    let want = cpu_attention(&qkv, n, heads);
    for (label, kern) in [("one chunk", k), ("40-row chunks", &chunked)] {
        let got = pollster::block_on(kern.attention(&qkv, n, heads)).unwrap();
        let d = max_diff(&got, &want);
        eprintln!("attention {label}: max |Δ| = {d:.2e}");
        // Outputs are convex combinations of v (|v| < 2), over n keys.
        assert!(d <= dot_tolerance(n, &want), "{label}: {d}");
    }
}

#[test]
fn attention_that_cannot_fit_is_a_limit_error() {
    let Some((device, queue)) = device() else {
        return;
    };
    let tiny = GpuOptions {
        attention_scratch_bytes: 16,
        ..GpuOptions::default()
    };
    let kern = pollster::block_on(Kernels::new(device, queue, tiny)).unwrap();
    let err = pollster::block_on(kern.attention(&vec![0.0; 10 * 3 * 64], 10, 1)).unwrap_err();
    assert!(matches!(err, GpuError::Limit { .. }), "{err}");
    let err = pollster::block_on(kern.attention(&[0.0; 7], 10, 1)).unwrap_err();
    assert!(matches!(err, GpuError::Shape(_)), "{err}");
}

#[test]
fn conv_matches_cpu() {
    let Some(kern) = kernels() else { return };
    let mut rng = Rng(5);
    let (h, w, cin, cout) = (13, 11, 5, 7);
    for (k, stride, pad, bias) in [
        (7, 2, 3, true),
        (3, 1, 1, false),
        (3, 2, 1, true),
        (1, 1, 0, true),
        (1, 2, 0, false),
    ] {
        let spec = ConvSpec {
            weight: rng.vec(cout * cin * k * k, 0.5),
            bias: bias.then(|| rng.vec(cout, 1.0)),
            cout,
            cin,
            k,
            stride,
            pad,
        };
        let x = rng.vec(h * w * cin, 1.0);
        let (got, oh, ow) = pollster::block_on(kern.conv2d(&x, (h, w), &spec, false)).unwrap();
        let cpu = Conv2d::new(&spec.weight, cout, cin, k, stride, pad, spec.bias.clone());
        let (want, wh, ww) = cpu.forward(&x, h, w);
        assert_eq!((oh, ow), (wh, ww));
        let d = max_diff(&got, &want);
        eprintln!("conv {k}×{k} s{stride} p{pad}: max |Δ| = {d:.2e}");
        let tol = dot_tolerance(k * k * cin, &want);
        assert!(d <= tol, "conv {k} s{stride}: {d}");
        // Fused ReLU.
        let (got, _, _) = pollster::block_on(kern.conv2d(&x, (h, w), &spec, true)).unwrap();
        let relu: Vec<f32> = want.iter().map(|v| v.max(0.0)).collect();
        assert!(max_diff(&got, &relu) <= tol);
    }
}

#[test]
fn instance_norm_matches_cpu() {
    let Some(k) = kernels() else { return };
    let mut rng = Rng(6);
    for (hw, c) in [(137, 5), (10_000, 3)] {
        let x: Vec<f32> = rng.vec(hw * c, 2.0).iter().map(|v| v + 10.0).collect();
        let got = pollster::block_on(k.instance_norm(&x, c)).unwrap();
        let mut want = x.clone();
        instance_norm_hwc(&mut want, c, 1e-5);
        let d = max_diff(&got, &want);
        eprintln!("instance norm {hw}×{c}: max |Δ| = {d:.2e}");
        assert!(d <= 2e-5, "{hw}×{c}: {d}");
    }
}

#[test]
fn resize_matches_cpu() {
    let Some(k) = kernels() else { return };
    let mut rng = Rng(7);
    // The decoder's ×2 upsample (scale 1/2) and its 26 → 25 resize (26/25).
    for ((h, w, c), (oh, ow), scales) in [
        ((13, 13, 3), (26, 26), (0.5, 0.5)),
        ((26, 26, 4), (25, 25), (26.0 / 25.0, 26.0 / 25.0)),
        ((5, 9, 2), (10, 18), (0.5, 0.5)),
    ] {
        let x = rng.vec(h * w * c, 1.0);
        let got = pollster::block_on(k.resize_bilinear(&x, (h, w, c), (oh, ow), scales)).unwrap();
        let want = resize_bilinear_hwc(&x, (h, w, c), (oh, ow), scales);
        let d = max_diff(&got, &want);
        eprintln!("resize {h}×{w} → {oh}×{ow}: max |Δ| = {d:.2e}");
        assert!(d <= 1e-6, "{d}");
    }
}

#[test]
fn patch_embed_matches_cpu() {
    let Some(k) = kernels() else { return };
    let mut rng = Rng(8);
    let (h, w, p, n) = (28, 42, 14, 20);
    let img = rng.vec(3 * h * w, 1.0);
    let weight = rng.vec(n * 3 * p * p, 0.1);
    let bias = rng.vec(n, 1.0);
    let got = pollster::block_on(k.patch_embed(&img, (h, w), p, &weight, &bias)).unwrap();
    // Patchify in (c, ky, kx) order, as vit.rs does, then the CPU product.
    let (hp, wp) = (h / p, w / p);
    let mut patches = Vec::with_capacity(hp * wp * 3 * p * p);
    for py in 0..hp {
        for px in 0..wp {
            for c in 0..3 {
                for ky in 0..p {
                    let at = c * h * w + (py * p + ky) * w + px * p;
                    patches.extend_from_slice(&img[at..at + p]);
                }
            }
        }
    }
    let want = cpu_linear(&patches, hp * wp, 3 * p * p, &weight, n, &bias);
    let d = max_diff(&got, &want);
    eprintln!("patch embed: max |Δ| = {d:.2e}");
    assert!(d <= dot_tolerance(3 * p * p, &want), "{d}");
}

/// The reduced golden model end to end: PyTorch goldens and the CPU backend.
#[test]
fn golden_model_matches_reference_and_cpu() {
    let Some((device, queue)) = device() else {
        return;
    };
    let weights = Weights::from_bytes(&read("weights.ckpt")).unwrap();
    let gpu = pollster::block_on(GpuBackend::new(&weights, device, queue)).unwrap();
    let cpu = CpuBackend::new(&weights);
    let (rgb, w, h, cam, g, opts) = input();
    let mine = preprocess(&rgb, w, h, &cam, Some(g), &opts).unwrap();
    let pre = npy("preprocessed");
    let image = Tensor::new(pre.shape.clone(), pre.data.clone()).unwrap();

    let t = std::time::Instant::now();
    let p = pollster::block_on(gpu.forward(&image, &mine.camera)).unwrap();
    eprintln!(
        "reduced model on {:?}: {:.3} s",
        gpu.adapter_info().name,
        t.elapsed().as_secs_f64()
    );

    // Against PyTorch.
    let bev4 = &p.bev_features.data()[..4 * 100 * 101];
    for (name, got, shape, tol) in [
        (
            "image_features",
            p.image_features.data(),
            p.image_features.shape(),
            2e-5,
        ),
        (
            "scale_logits",
            p.scale_logits.data(),
            p.scale_logits.shape(),
            2e-5,
        ),
        (
            "polar_features",
            p.polar_features.data(),
            p.polar_features.shape(),
            2e-5,
        ),
        ("bev_features_c0_4", bev4, &[4usize, 100, 101][..], 2e-5),
        ("logits", p.logits.data(), p.logits.shape(), 5e-5),
        (
            "probabilities",
            p.probabilities.data(),
            p.probabilities.shape(),
            1e-5,
        ),
    ] {
        let want = npy(name);
        let d = max_abs_diff(name, got, &want, shape);
        let tol = tol * max_abs(&want.data).max(1.0);
        assert!(
            d <= tol,
            "GPU {name} off the PyTorch golden by {d} (tolerance {tol})"
        );
    }
    let want = npy("valid_bev");
    let mism = p
        .valid
        .iter()
        .zip(&want.data)
        .filter(|(a, b)| **a != (**b != 0.0))
        .count();
    assert_eq!(mism, 0, "frustum mismatches");

    // Against the CPU backend on the same input.
    let c = cpu.forward(&image, &mine.camera).unwrap();
    let dl = max_diff(p.logits.data(), c.logits.data());
    let dp = max_diff(p.probabilities.data(), c.probabilities.data());
    eprintln!("GPU vs CPU: max |Δ logit| = {dl:.2e}, max |Δ probability| = {dp:.2e}");
    assert!(
        dl <= 5e-5 && dp <= 1e-4,
        "GPU vs CPU: logits {dl}, probabilities {dp}"
    );
    assert_eq!(p.valid, c.valid);
    assert_eq!(p.network_input.shape(), c.network_input.shape());
    assert!(max_diff(p.network_input.data(), c.network_input.data()) <= 1e-6);
    assert_eq!(p.feature_camera, c.feature_camera);

    // End to end from the RGB bytes.
    let p2 = pollster::block_on(gpu.predict(&mine)).unwrap();
    let c2 = cpu.predict(&mine).unwrap();
    let dl = max_diff(p2.logits.data(), c2.logits.data());
    eprintln!("end to end GPU vs CPU: max |Δ logit| = {dl:.2e}");
    assert!(dl <= 5e-5);

    // Another input size (the top 112 rows: an 8 × 11 patch grid instead
    // of 11 × 11), then the first size again: what the backend keeps per
    // size (the positional embedding, resampled and on the device) follows.
    let top = 112;
    let cropped = Tensor::new(
        vec![3, top, 160],
        (0..3)
            .flat_map(|c| &pre.data[c * 160 * 160..c * 160 * 160 + top * 160])
            .copied()
            .collect(),
    )
    .unwrap();
    let cam = ModelCamera {
        height: top,
        ..mine.camera
    };
    let ps = pollster::block_on(gpu.forward(&cropped, &cam)).unwrap();
    // A fresh CPU backend: nothing kept from the first size.
    let cs = CpuBackend::new(&weights).forward(&cropped, &cam).unwrap();
    let dl = max_diff(ps.logits.data(), cs.logits.data());
    assert!(dl <= 5e-5, "GPU vs CPU at 160 × {top}: logits {dl}");
    let again = pollster::block_on(gpu.forward(&image, &mine.camera)).unwrap();
    assert_eq!(again.logits.data(), p.logits.data(), "the first size again");

    // Bad input is an error, not a panic.
    let err =
        pollster::block_on(gpu.forward(&Tensor::zeros(vec![3, 10, 10]), &mine.camera)).unwrap_err();
    assert!(
        matches!(err, GpuError::Input(ForwardError::Shape { .. })),
        "{err}"
    );
}

/// Whether the test device reads f16 weights; under `MAPIT_REQUIRE_GPU=1`
/// a device without `shader-f16` fails the f16 tests (lavapipe has it).
fn f16_device() -> Option<(api::Device, api::Queue)> {
    let (device, queue) = device()?;
    if device.features().contains(api::Features::SHADER_F16) {
        return Some((device, queue));
    }
    if std::env::var("MAPIT_REQUIRE_GPU").as_deref() == Ok("1") {
        panic!(
            "MAPIT_REQUIRE_GPU=1 but the adapter lacks shader-f16, so the f16 weights go untested"
        );
    }
    eprintln!("skipping the f16 tests: the adapter lacks shader-f16");
    None
}

fn rounded(v: &[f32]) -> Vec<f32> {
    v.iter()
        .map(|&x| dtype::f16_to_f32(dtype::f32_to_f16(x)))
        .collect()
}

/// f16 weights in the product and the convolution: with rounding asked for,
/// the GPU equals the CPU on the rounded weights (and not on the original
/// ones); by default, weights that are not exact in f16 stay f32.
#[test]
fn f16_weights_in_products_and_convolutions() {
    let Some((device, queue)) = f16_device() else {
        return;
    };
    let f16 = GpuOptions {
        weights: WeightPrecision::F16,
        ..GpuOptions::default()
    };
    let half = pollster::block_on(Kernels::new(device.clone(), queue.clone(), f16)).unwrap();
    let auto = pollster::block_on(Kernels::new(device, queue, GpuOptions::default())).unwrap();
    let mut rng = Rng(11);
    let (m, k, n) = (70, 67, 65);
    let a = rng.vec(m * k, 1.0);
    let w = rng.vec(n * k, 1.0);
    let bias = rng.vec(n, 0.5);
    let exact = cpu_linear(&a, m, k, &w, n, &bias);
    let of_rounded = cpu_linear(&a, m, k, &rounded(&w), n, &bias);
    let tol = dot_tolerance(k, &exact);
    // Rounding moves the products by far more than the tolerance.
    assert!(max_diff(&exact, &of_rounded) > 10.0 * tol);

    let got = pollster::block_on(half.matmul(&a, (m, k, n), &w, Some(&bias))).unwrap();
    let d = max_diff(&got, &of_rounded);
    eprintln!("f16 matmul vs CPU on rounded weights: max |Δ| = {d:.2e}");
    assert!(d <= tol, "{d}");
    let got = pollster::block_on(auto.matmul(&a, (m, k, n), &w, Some(&bias))).unwrap();
    assert!(
        max_diff(&got, &exact) <= tol,
        "inexact weights must stay f32"
    );

    let (h, wd, cin, cout, kk) = (9, 8, 5, 7, 3);
    let x = rng.vec(h * wd * cin, 1.0);
    let cw = rng.vec(cout * cin * kk * kk, 1.0);
    let spec = |weight: Vec<f32>| ConvSpec {
        weight,
        bias: None,
        cout,
        cin,
        k: kk,
        stride: 1,
        pad: 1,
    };
    let (got, ..) = pollster::block_on(half.conv2d(&x, (h, wd), &spec(cw.clone()), false)).unwrap();
    // Against the CPU convolution on the rounded weights…
    let (cpu, ..) = Conv2d::new(&rounded(&cw), cout, cin, kk, 1, 1, None).forward(&x, h, wd);
    let d = max_diff(&got, &cpu);
    eprintln!("f16 conv vs CPU conv on rounded weights: max |Δ| = {d:.2e}");
    assert!(d <= dot_tolerance(kk * kk * cin, &cpu), "{d}");
    // …and the f32 kernel on them: the same products, so all but equal.
    let (want, ..) =
        pollster::block_on(auto.conv2d(&x, (h, wd), &spec(rounded(&cw)), false)).unwrap();
    let d = max_diff(&got, &want);
    eprintln!("f16 conv vs f32 conv on rounded weights: max |Δ| = {d:.2e}");
    assert!(d <= 1e-6, "{d}");
}

/// The golden model's weights are exact in f16 (the reference rounded
/// them), so by default the transformer's matrices go to the device as f16
/// and the prediction is the f32 one.
#[test]
fn golden_model_with_f16_weights_equals_f32() {
    let Some((device, queue)) = f16_device() else {
        return;
    };
    let weights = Weights::from_bytes(&read("weights.ckpt")).unwrap();
    let f32_only = GpuOptions {
        weights: WeightPrecision::F32,
        ..GpuOptions::default()
    };
    let full = pollster::block_on(GpuBackend::with_options(
        &weights,
        device.clone(),
        queue.clone(),
        f32_only,
    ))
    .unwrap();
    let half = pollster::block_on(GpuBackend::new(&weights, device, queue)).unwrap();
    let (sf, sh) = (full.weight_storage(), half.weight_storage());
    eprintln!("weights on the device: f32 {sf:?}, auto {sh:?}");
    assert_eq!(sf.f16_matrices, 0);
    let depth = weights.config().vit.depth;
    // Patch embedding, four per block, the two projections at least.
    assert!(sh.f16_matrices >= 3 + 4 * depth, "{sh:?}");
    assert!(sh.bytes < sf.bytes);

    // PyTorch's own network input, so the logits compare with its goldens.
    let (rgb, w, h, cam, g, opts) = input();
    let camera = preprocess(&rgb, w, h, &cam, Some(g), &opts).unwrap().camera;
    let pre = npy("preprocessed");
    let image = Tensor::new(pre.shape.clone(), pre.data.clone()).unwrap();
    let a = pollster::block_on(full.forward(&image, &camera)).unwrap();
    let b = pollster::block_on(half.forward(&image, &camera)).unwrap();
    let dl = max_diff(a.logits.data(), b.logits.data());
    eprintln!("f16 vs f32 weights: max |Δ logit| = {dl:.2e}");
    assert!(dl <= 1e-5, "{dl}");
    assert_eq!(a.valid, b.valid);
    // And against PyTorch's logits, as the f32 path is.
    let want = npy("logits");
    let d = max_abs_diff("logits", b.logits.data(), &want, b.logits.shape());
    let tol = 5e-5 * max_abs(&want.data).max(1.0);
    assert!(
        d <= tol,
        "f16 weights off the PyTorch golden by {d} ({tol})"
    );
}

/// The browser worker's path on a `shader-f16` adapter: f32 weights (not
/// exact in f16) converted to f16 safetensors and read back go to the
/// device with the transformer in f16, and predict what the CPU backend
/// predicts on that converted file (what `mapit predict` does on `mapit
/// weights convert --f16`'s output).
#[test]
fn converted_f16_checkpoint_runs_in_f16_and_equals_the_cpu() {
    let Some((device, queue)) = f16_device() else {
        return;
    };
    // The trained checkpoint is already exact in f16 (the reference rounded
    // it); nudging every value by a relative 2^-14 makes it f32 weights.
    let exact = Weights::from_bytes(&read("weights_trained.ckpt")).unwrap();
    let nudged = exact
        .tensors()
        .iter()
        .map(|(name, t)| {
            let v = t.data().iter().map(|x| x * (1.0 + 1.0 / 16384.0)).collect();
            (name.clone(), Tensor::new(t.shape().to_vec(), v).unwrap())
        })
        .collect();
    let trained = Weights::from_tensors(nudged).unwrap();
    let plain = pollster::block_on(GpuBackend::new(&trained, device.clone(), queue.clone()))
        .unwrap()
        .weight_storage();
    assert_eq!(
        plain.f16_matrices, 0,
        "trained f32 weights are not exact in f16"
    );
    let converted =
        Weights::from_bytes(&trained.to_safetensors(mapit_mapper::StoreAs::F16)).unwrap();
    let gpu = pollster::block_on(GpuBackend::new(&converted, device, queue)).unwrap();
    let s = gpu.weight_storage();
    let depth = converted.config().vit.depth;
    assert!(s.f16_matrices >= 3 + 4 * depth, "{s:?}");
    let (rgb, w, h, cam, g, opts) = input();
    let pre = preprocess(&rgb, w, h, &cam, Some(g), &opts).unwrap();
    let p = pollster::block_on(gpu.predict(&pre)).unwrap();
    let c = CpuBackend::new(&converted).predict(&pre).unwrap();
    let dp = max_diff(p.probabilities.data(), c.probabilities.data());
    eprintln!("converted f16 weights ({s:?}): GPU vs CPU max |Δp| = {dp:.2e}");
    assert!(dp <= 1e-5, "{dp}");
}
