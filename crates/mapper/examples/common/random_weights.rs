//! Random full-size weights for the benchmark examples (no checkpoint
//! needed): fan-in-scaled normals for matrices, positive BatchNorm
//! variances, norm and layer-scale weights around 1.

use std::collections::BTreeMap;

use mapit_mapper::spec::{Affine, BatchNormPart};
use mapit_mapper::{MapperConfig, ModelCamera, ModelSpec, Role, Tensor, Weights};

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
    for t in ModelSpec::new(config).tensors() {
        if !t.role.is_read() {
            continue;
        }
        let n: usize = t.shape.iter().product();
        let fan_in = if t.shape.len() >= 2 {
            n / t.shape[0]
        } else {
            1
        };
        let centre = match t.role {
            Role::LayerNorm(Affine::Scale) | Role::BatchNorm(BatchNormPart::Scale) => 1.0,
            Role::LayerScale => 1.0,
            _ => 0.0,
        };
        let data: Vec<f32> = (0..n)
            .map(|_| match t.role {
                Role::BatchNorm(BatchNormPart::Var) => 0.5 + rng.next(),
                r if r.is_matrix() => rng.normal() / (fan_in as f32).sqrt(),
                _ => 0.2 * rng.normal() + centre,
            })
            .collect();
        tensors.insert(
            t.name.clone(),
            Tensor::new(t.shape.clone(), data).expect("sized"),
        );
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
