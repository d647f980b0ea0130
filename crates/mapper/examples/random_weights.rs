//! Writes the benchmarks' random full-size weights (ViT-B/14, the shapes of
//! MIA's released Mapper) as safetensors, for benchmarks that load a file:
//! the browser's (`scripts/bench-browser.sh`) and `mapit predict`.
//!
//! ```text
//! cargo run --release -p mapit-mapper --example random_weights -- OUT.safetensors
//! ```

use mapit_mapper::{MapperConfig, StoreAs};

// Shared with the benchmarks, whose input this example does not need.
#[allow(dead_code)]
#[path = "common/random_weights.rs"]
mod random_weights;

fn main() {
    let Some(out) = std::env::args().nth(1) else {
        eprintln!("usage: random_weights OUT.safetensors");
        std::process::exit(2);
    };
    let bytes =
        random_weights::random_weights(&MapperConfig::vit_b14()).to_safetensors(StoreAs::F32);
    let tmp = format!("{out}.tmp");
    if let Err(e) = std::fs::write(&tmp, &bytes).and_then(|()| std::fs::rename(&tmp, &out)) {
        eprintln!("{out}: {e}");
        std::process::exit(1);
    }
    println!("{out}: {} bytes", bytes.len());
}
