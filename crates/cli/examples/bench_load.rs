//! Times loading full-size ViT-B/14 weights (random, generated here: about
//! 360 MB of f32) the old way, reading the file into memory and parsing it
//! (`Weights::from_bytes`), against the way `mapit predict` loads them now,
//! mapping the file and using its f32 tensors in place
//! (`src/weights_file.rs`, compiled in here as it is).
//!
//! ```text
//! cargo run --release -p mapit-cli --example bench_load -- [--dir DIR] [--runs N]
//! ```
//!
//! Three files are written to `DIR` (default: a folder in the temporary
//! directory, reused when present): safetensors in f32 and in f16 (as
//! `mapit weights convert [--f16]` writes them) and a Lightning-style
//! `.ckpt` (`{"state_dict": {"model.…": …}, "epoch", …}`) written by
//! `torch.save` through `python3` (skipped when torch is not importable:
//! mapit has no checkpoint writer of its own). Each way is run `N` times
//! (default 3) per file, each run in a fresh child process as `mapit
//! predict` is (a warm process would reuse memory it already faulted in);
//! the first run only warms the page cache, the best of the others is
//! reported, and the ratio is old / new. Loading a mapped file leaves the
//! reading of the pages to the first use of the weights, so the last
//! columns add one pass over every weight (what building a backend does)
//! to both ways.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use mapit_mapper::{MapperConfig, StoreAs, Weights};

#[path = "../../mapper/examples/common/random_weights.rs"]
#[allow(dead_code)]
mod random_weights;
#[path = "../src/weights_file.rs"]
#[allow(dead_code)]
mod weights_file;

/// Writes the state_dict of a safetensors file as a Lightning checkpoint.
const TORCH_SAVE: &str = r#"
import sys, torch
from collections import OrderedDict
from safetensors.torch import load_file
sd = OrderedDict(("model." + k, v) for k, v in load_file(sys.argv[1]).items())
torch.save({"epoch": 0, "global_step": 0, "pytorch-lightning_version": "2.2.0",
            "state_dict": sd}, sys.argv[2])
"#;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if let [_, flag, way, path] = args.as_slice() {
        if flag == "--child" {
            child(way, Path::new(path));
            return;
        }
    }
    let value = |name: &str| {
        let i = args.iter().position(|a| a == name)?;
        args.get(i + 1).cloned()
    };
    let runs: usize = value("--runs")
        .and_then(|v| v.parse().ok())
        .unwrap_or(3)
        .max(2);
    let dir = value("--dir")
        .map(PathBuf::from)
        .unwrap_or_else(|| std::env::temp_dir().join("mapit-bench-load"));
    std::fs::create_dir_all(&dir).expect("creating the benchmark folder");
    let files = write_files(&dir);

    println!("CPU: {}", cpu_flags());
    println!(
        "{:<20} {:>6}  {:>10} {:>10} {:>7}  {:>10} {:>10} {:>7}  in place / copied (MB)",
        "file", "MB", "read+parse", "map+parse", "ratio", "+one pass", "+one pass", "ratio",
    );
    for (label, path) in files {
        let size = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
        let old = best(runs, "read", &path);
        let new = best(runs, "map", &path);
        println!(
            "{label:<20} {:>6.1}  {:>8.3} s {:>8.3} s {:>6.1}×  {:>8.3} s {:>8.3} s {:>6.1}×  {:.1} / {:.1}",
            size as f64 / 1e6,
            old.load,
            new.load,
            old.load / new.load,
            old.load + old.pass,
            new.load + new.pass,
            (old.load + old.pass) / (new.load + new.pass),
            new.in_place as f64 / 1e6,
            new.copied as f64 / 1e6,
        );
    }
}

/// One run in this process: loads `path` the `way` named (`read`: into
/// memory and `Weights::from_bytes`; `map`: as `mapit predict` does), makes
/// one pass over every weight, and prints the seconds of both and the
/// footprint.
fn child(way: &str, path: &Path) {
    let t0 = Instant::now();
    let weights = match way {
        "read" => Weights::from_bytes(&std::fs::read(path).expect("reading the file")),
        _ => Ok(weights_file::load(path).expect("mapping the file").weights),
    }
    .expect("valid weights");
    let load = t0.elapsed();
    let t1 = Instant::now();
    let sum: f64 = weights
        .tensors()
        .values()
        .map(|t| t.data().iter().map(|&x| f64::from(x)).sum::<f64>())
        .sum();
    std::hint::black_box(sum);
    let pass = t1.elapsed();
    let f = weights.footprint();
    println!(
        "{} {} {} {}",
        load.as_secs_f64(),
        pass.as_secs_f64(),
        f.in_place,
        f.copied
    );
}

/// The benchmark's files, generated once: (label, path).
fn write_files(dir: &Path) -> Vec<(&'static str, PathBuf)> {
    let f32_path = dir.join("vitb14_f32.safetensors");
    let f16_path = dir.join("vitb14_f16.safetensors");
    let ckpt_path = dir.join("vitb14.ckpt");
    if !f32_path.is_file() || !f16_path.is_file() {
        eprintln!("generating random ViT-B/14 weights in {}", dir.display());
        let weights = random_weights::random_weights(&MapperConfig::vit_b14());
        std::fs::write(&f32_path, weights.to_safetensors(StoreAs::F32)).expect("writing");
        std::fs::write(&f16_path, weights.to_safetensors(StoreAs::F16)).expect("writing");
    }
    let mut files = vec![
        ("safetensors f32", f32_path.clone()),
        ("safetensors f16", f16_path),
    ];
    if !ckpt_path.is_file() {
        eprintln!("writing {} with torch.save", ckpt_path.display());
        let ok = Command::new("python3")
            .args(["-c", TORCH_SAVE])
            .arg(&f32_path)
            .arg(&ckpt_path)
            .status()
            .is_ok_and(|s| s.success());
        if !ok {
            eprintln!("no .ckpt: python3 with torch and safetensors is needed to write one");
        }
    }
    if ckpt_path.is_file() {
        files.push(("Lightning .ckpt f32", ckpt_path));
    }
    files
}

/// One way's best run (least load + pass) over `runs` child processes
/// less the first, and its footprint.
struct Timing {
    load: f64,
    pass: f64,
    in_place: usize,
    copied: usize,
}

fn best(runs: usize, way: &str, path: &Path) -> Timing {
    let me = std::env::current_exe().expect("the benchmark's own path");
    let mut best: Option<Timing> = None;
    for run in 0..runs {
        let out = Command::new(&me)
            .args(["--child", way])
            .arg(path)
            .output()
            .expect("running a child");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let text = String::from_utf8_lossy(&out.stdout);
        let v: Vec<f64> = text
            .split_whitespace()
            .map(|w| w.parse().expect("a number"))
            .collect();
        let t = Timing {
            load: v[0],
            pass: v[1],
            in_place: v[2] as usize,
            copied: v[3] as usize,
        };
        if run > 0
            && best
                .as_ref()
                .is_none_or(|b| t.load + t.pass < b.load + b.pass)
        {
            best = Some(t);
        }
    }
    best.expect("at least two runs")
}

/// The CPU model and its vector extensions, as docs/performance.md quotes
/// them.
fn cpu_flags() -> String {
    let info = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let model = info
        .lines()
        .find_map(|l| l.strip_prefix("model name"))
        .map(|l| l.trim_start_matches([' ', '\t', ':']).to_string())
        .unwrap_or_else(|| "unknown".into());
    let flags: Vec<&str> = ["avx2", "avx512f"]
        .into_iter()
        .filter(|f| {
            info.lines()
                .filter(|l| l.starts_with("flags"))
                .any(|l| l.split_whitespace().any(|w| w == *f))
        })
        .collect();
    format!(
        "{model}, flags: {}; {} cores",
        flags.join(" "),
        std::thread::available_parallelism().map_or(1, |n| n.get())
    )
}
