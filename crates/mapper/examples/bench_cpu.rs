//! Times the CPU backend on the full-size ViT-B/14 model at 512×512 with
//! random weights generated here (no checkpoint needed).
//!
//! ```text
//! cargo run --release -p mapit-mapper --example bench_cpu -- [--runs N] [--torch]
//! ```
//!
//! `--torch` also runs `tests/mapper_reference/reference.py bench` (needs
//! Python with torch) with the same thread count, for comparison.

use std::time::Instant;

use mapit_mapper::{CpuBackend, MapperConfig};

#[path = "common/random_weights.rs"]
mod random_weights;
use random_weights::{bench_input, random_weights};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let runs = args
        .iter()
        .position(|a| a == "--runs")
        .and_then(|i| args.get(i + 1)?.parse().ok())
        .unwrap_or(3);
    let torch = args.iter().any(|a| a == "--torch");

    let t = Instant::now();
    let weights = random_weights(&MapperConfig::vit_b14());
    let model = CpuBackend::new(&weights);
    println!("built ViT-B/14 model in {:.2} s", t.elapsed().as_secs_f64());

    let (image, camera) = bench_input();
    let threads = mapit_mapper::ops::par::threads();
    let mut times = Vec::new();
    for i in 0..=runs {
        let t = Instant::now();
        let p = model.forward(&image, &camera).expect("valid input");
        let dt = t.elapsed().as_secs_f64();
        std::hint::black_box(&p);
        if i > 0 {
            times.push(dt);
        }
        println!("{} {dt:.3} s", if i == 0 { "warm-up" } else { "run" });
    }
    let min = times.iter().copied().fold(f64::INFINITY, f64::min);
    let mean = times.iter().sum::<f64>() / times.len().max(1) as f64;
    println!("mapit CPU, {threads} threads, ViT-B 512x512: min {min:.3} s, mean {mean:.3} s over {runs} runs");
    if torch {
        let script = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../tests/mapper_reference/reference.py"
        );
        let status = std::process::Command::new("python3")
            .args([
                script,
                "bench",
                "--threads",
                &threads.to_string(),
                "--runs",
                &runs.to_string(),
            ])
            .status();
        if let Err(e) = status {
            eprintln!("could not run the torch reference: {e}");
        }
    }
}
