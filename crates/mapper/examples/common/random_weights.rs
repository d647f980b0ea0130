//! Random full-size weights for the benchmark examples (no checkpoint
//! needed): fan-in-scaled normals for matrices, positive BatchNorm
//! variances, norm and layer-scale weights around 1.

use std::collections::BTreeMap;

use mapit_mapper::config::Need;
use mapit_mapper::{MapperConfig, ModelCamera, Tensor, Weights};

/// A xorshift generator: deterministic, dependency-free.
pub struct Rng(pub u64);

impl Rng {
    /// Uniform in [0, 1).
    pub fn next(&mut self) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }

    /// Roughly standard normal.
    pub fn normal(&mut self) -> f32 {
        // Sum of uniforms: cheap and good enough for benchmark weights.
        (0..4).map(|_| self.next()).sum::<f32>() - 2.0
    }
}

/// Random but well-scaled weights for every tensor `config` needs.
pub fn random_weights(config: &MapperConfig) -> Weights {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let mut tensors = BTreeMap::new();
    for (name, shape, need) in config.expected_tensors() {
        if need == Need::Optional {
            continue;
        }
        let n: usize = shape.iter().product();
        let fan_in = if shape.len() >= 2 { n / shape[0] } else { 1 };
        let data: Vec<f32> = (0..n)
            .map(|_| {
                if name.ends_with("running_var") {
                    0.5 + rng.next()
                } else if shape.len() >= 2 && !name.contains("token") && !name.contains("pos_embed")
                {
                    rng.normal() / (fan_in as f32).sqrt()
                } else {
                    0.2 * rng.normal()
                        + if name.ends_with("weight") || name.ends_with("gamma") {
                            1.0
                        } else {
                            0.0
                        }
                }
            })
            .collect();
        tensors.insert(name, Tensor::new(shape, data).expect("sized"));
    }
    Weights::from_tensors(tensors).expect("weights built from the expected list")
}

/// The benchmarks' input: a random 512×512 image and a centred camera with
/// a 400 px focal length.
pub fn bench_input() -> (Tensor, ModelCamera) {
    let mut rng = Rng(42);
    let image = Tensor::new(
        vec![3, 512, 512],
        (0..3 * 512 * 512).map(|_| rng.next()).collect(),
    )
    .expect("sized");
    let camera = ModelCamera {
        width: 512,
        height: 512,
        fx: 400.0,
        fy: 400.0,
        cx: 255.5,
        cy: 255.5,
    };
    (image, camera)
}
