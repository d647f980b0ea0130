use mapit_mapper::ops::activation::{gelu_inplace, softmax_inplace};
use mapit_mapper::ops::matmul::{gemm, Bias, MatRef, PackedB};
use std::time::Instant;
fn main() {
    let (m, k, n) = (1301, 768, 3072);
    let a: Vec<f32> = (0..m * k).map(|i| (i % 17) as f32 * 0.01).collect();
    let b: Vec<f32> = (0..k * n).map(|i| (i % 13) as f32 * 0.01).collect();
    let pb = PackedB::from_kn(&b, k, n);
    let mut c = vec![0.0; m * n];
    for _ in 0..3 {
        let t = Instant::now();
        gemm(MatRef { data: &a, m, stride: k }, &pb, Bias::None, &mut c, n);
        let dt = t.elapsed().as_secs_f64();
        println!("gemm {:.3} s, {:.1} GFLOP/s", dt, 2.0 * (m * k * n) as f64 / dt / 1e9);
    }
    let mut g: Vec<f32> = (0..m * n).map(|i| ((i % 1000) as f32 - 500.0) * 0.01).collect();
    let t = Instant::now();
    gelu_inplace(&mut g);
    println!("gelu {} elems {:.3} s (x12 blocks)", g.len(), t.elapsed().as_secs_f64());
    let mut s: Vec<f32> = (0..1301 * 1301).map(|i| (i % 100) as f32 * 0.1).collect();
    let t = Instant::now();
    s.chunks_exact_mut(1301).for_each(softmax_inplace);
    println!("softmax 1301^2 {:.4} s single-thread (x144)", t.elapsed().as_secs_f64());
}
