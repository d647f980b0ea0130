//! Times the CPU backend on the full-size ViT-B/14 model at 512×512 with
//! random weights generated here (no checkpoint needed).
//!
//! ```text
//! cargo run --release -p mapit-mapper --example bench_cpu -- [--runs N] [--torch] [--isas avx512,avx2] [--rounds R]
//! ```
//!
//! `--torch` also runs `tests/mapper_reference/reference.py bench` (needs
//! Python with torch) with the same thread count, for comparison.
//! `--isas` measures the CPU backend once per named instruction set (each
//! in a child process with `MAPIT_CPU_ISA` set, since the choice is read
//! once per process), so an AVX-512 machine reports its AVX2 figures in the
//! same run; every ratio is then printed against the one PyTorch time.
//! `--rounds` repeats the whole set (each instruction set, then PyTorch)
//! that many times, interleaved, so that a change of load on a shared
//! machine affects all of them alike; the figures are over all rounds.
//! The CPU's name and vector features and the load average are printed
//! with the results.

use std::time::Instant;

use mapit_mapper::ops::simd::{isa, ISA_ENV};
use mapit_mapper::{CpuBackend, MapperConfig};

#[path = "common/random_weights.rs"]
mod random_weights;
use random_weights::{bench_input, random_weights};

/// Best and mean seconds of the runs of one contender.
#[derive(Clone, Copy)]
struct Times {
    min: f64,
    mean: f64,
}

impl Times {
    /// The runs of two measurements together (`self` over `n` rounds).
    fn merge(self, other: Times, n: usize) -> Times {
        Times {
            min: self.min.min(other.min),
            mean: (self.mean * n as f64 + other.mean) / (n + 1) as f64,
        }
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let value = |name: &str| {
        let i = args.iter().position(|a| a == name)?;
        args.get(i + 1).cloned()
    };
    let runs: usize = value("--runs").and_then(|v| v.parse().ok()).unwrap_or(3);
    let rounds: usize = value("--rounds")
        .and_then(|v| v.parse().ok())
        .unwrap_or(1)
        .max(1);
    let torch = args.iter().any(|a| a == "--torch");
    let threads = mapit_mapper::ops::par::threads();
    let isas: Option<Vec<String>> =
        value("--isas").map(|l| l.split(',').map(String::from).collect());
    if isas.is_some() || torch {
        println!("{}", machine());
    }

    let mut results: Vec<(String, Times)> = Vec::new();
    let mut torch_times: Option<Times> = None;
    let record =
        |results: &mut Vec<(String, Times)>, name: &str, t: Times, round: usize| match results
            .iter_mut()
            .find(|(n, _)| n == name)
        {
            Some((_, all)) => *all = all.merge(t, round),
            None => results.push((name.to_string(), t)),
        };
    for round in 0..rounds {
        match &isas {
            Some(list) => {
                for name in list {
                    match in_child(name, runs) {
                        Some(t) => record(&mut results, name, t, round),
                        None => eprintln!("the {name} run failed"),
                    }
                }
            }
            None => record(
                &mut results,
                isa().name(),
                bench_mapit(runs, threads),
                round,
            ),
        }
        if torch {
            if let Some(t) = bench_torch(threads, runs) {
                torch_times = Some(match torch_times {
                    Some(all) => all.merge(t, round),
                    None => t,
                });
            }
        }
    }
    if rounds > 1 {
        for (name, t) in &results {
            println!(
                "mapit CPU [{name}] over {rounds} rounds: min {:.3} s, mean {:.3} s",
                t.min, t.mean
            );
        }
        if let Some(t) = torch_times {
            println!(
                "torch over {rounds} rounds: min {:.3} s, mean {:.3} s",
                t.min, t.mean
            );
        }
    }
    if let Some(t) = torch_times {
        for (name, m) in &results {
            println!(
                "ratio mapit ({name}) / torch: {:.2} (min), {:.2} (mean); below 1 is faster than PyTorch",
                m.min / t.min,
                m.mean / t.mean
            );
        }
    }
    if isas.is_some() || torch {
        println!("{}", load());
    }
}

/// The CPU's name and the vector features the kernels can use.
fn machine() -> String {
    let name = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|c| {
            c.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|n| n.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    #[allow(unused_mut)]
    let mut features: Vec<&str> = Vec::new();
    #[cfg(target_arch = "x86_64")]
    {
        for (f, has) in [
            ("avx2", std::arch::is_x86_feature_detected!("avx2")),
            ("fma", std::arch::is_x86_feature_detected!("fma")),
            ("avx512f", std::arch::is_x86_feature_detected!("avx512f")),
        ] {
            if has {
                features.push(f);
            }
        }
    }
    format!(
        "machine: {name}, {} logical CPUs, vector features [{}], widest kernels {}",
        std::thread::available_parallelism().map_or(0, |n| n.get()),
        features.join(" "),
        isa().name()
    )
}

/// The load average (Linux), which says how much others used the machine.
fn load() -> String {
    match std::fs::read_to_string("/proc/loadavg") {
        Ok(l) => format!(
            "load average (1, 5, 15 min): {}",
            l.split_whitespace().take(3).collect::<Vec<_>>().join(" ")
        ),
        Err(_) => "load average: unknown".into(),
    }
}

/// Runs this benchmark again in a child process whose kernels use `isa`.
fn in_child(isa_name: &str, runs: usize) -> Option<Times> {
    let exe = std::env::current_exe().ok()?;
    let out = std::process::Command::new(exe)
        .args(["--runs", &runs.to_string()])
        .env(ISA_ENV, isa_name)
        .stderr(std::process::Stdio::inherit())
        .output()
        .ok()?;
    let text = String::from_utf8_lossy(&out.stdout);
    print!("{text}");
    let line = text.lines().find(|l| l.starts_with("mapit CPU"))?;
    if !line.contains(&format!("[{isa_name}]")) {
        eprintln!("asked for {isa_name}, the child ran: {line}");
        return None;
    }
    Some(Times {
        min: number_after(line, "min ")?,
        mean: number_after(line, "mean ")?,
    })
}

/// The number that follows `key` on `line`.
fn number_after(line: &str, key: &str) -> Option<f64> {
    let rest = &line[line.find(key)? + key.len()..];
    rest.split_whitespace().next()?.parse().ok()
}

/// Times the full model on this process's instruction set.
fn bench_mapit(runs: usize, threads: usize) -> Times {
    let t = Instant::now();
    let weights = random_weights(&MapperConfig::vit_b14());
    let model = CpuBackend::new(&weights);
    println!("built ViT-B/14 model in {:.2} s", t.elapsed().as_secs_f64());

    let (image, camera) = bench_input();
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
    println!(
        "mapit CPU [{}], {threads} threads, ViT-B 512x512: min {min:.3} s, mean {mean:.3} s over {runs} runs",
        isa().name()
    );
    Times { min, mean }
}

/// PyTorch's times for the same model and thread count, from MIA's own
/// module (tests/mapper_reference/reference.py).
fn bench_torch(threads: usize, runs: usize) -> Option<Times> {
    let script = format!(
        "{}/../../tests/mapper_reference/reference.py",
        env!("CARGO_MANIFEST_DIR")
    );
    let out = std::process::Command::new("python3")
        .args([
            script.as_str(),
            "bench",
            "--threads",
            &threads.to_string(),
            "--runs",
            &runs.to_string(),
        ])
        .output();
    match out {
        Ok(o) if o.status.success() => {
            let text = String::from_utf8_lossy(&o.stdout);
            print!("{text}");
            // The reference prints "... min X s, mean Y s ..." like us.
            let line = text.lines().rev().find(|l| l.contains("min "))?;
            Some(Times {
                min: number_after(line, "min ")?,
                mean: number_after(line, "mean ")?,
            })
        }
        Ok(o) => {
            eprintln!(
                "the torch reference failed: {}",
                String::from_utf8_lossy(&o.stderr)
            );
            None
        }
        Err(e) => {
            eprintln!("could not run the torch reference: {e}");
            None
        }
    }
}
