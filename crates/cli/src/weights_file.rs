//! A weights file on disk loaded in place: the file is memory-mapped and
//! handed to `mapit-mapper` as shared bytes, whose tensors stored as
//! aligned little-endian `f32` then read the file's pages where they lie
//! (no copy, and the page cache holds them once for every process);
//! f16/bf16 tensors and strided views are converted as from bytes in memory.
//! Reading the whole file first would copy every byte, the optimizer state
//! of a Lightning checkpoint included.

use std::fs::File;
use std::path::Path;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use mapit_mapper::{SharedBytes, Weights};
use memmap2::Mmap;

/// Validated weights and what loading them took.
pub struct Loaded {
    pub weights: Weights,
    /// Bytes of the file (all mapped; only the pages read are ever loaded).
    pub file_len: u64,
    /// From opening the file to validated weights.
    pub elapsed: Duration,
}

impl Loaded {
    /// The line `-v` prints: how long the load took and how much of the
    /// weights is used in place or was copied.
    pub fn summary(&self) -> String {
        let f = self.weights.footprint();
        let mb = |b: f64| b / 1e6;
        format!(
            "weights loaded in {:.3} s ({:.1} MB mapped, {:.1} MB used in place, {:.1} MB copied)",
            self.elapsed.as_secs_f64(),
            mb(self.file_len as f64),
            mb(f.in_place as f64),
            mb(f.copied as f64),
        )
    }
}

/// Maps the file at `path`.
pub fn map(path: &Path) -> Result<SharedBytes> {
    let file = File::open(path).with_context(|| format!("reading {}", path.display()))?;
    // SAFETY: the mapping is read-only and private to this process; what
    // another process writing or truncating the file underneath would do
    // (change the weights, or fault on a vanished page) is the usual
    // caveat of mapping a file, as for any reader that maps instead of
    // copying.
    let map = unsafe { Mmap::map(&file) }.with_context(|| format!("mapping {}", path.display()))?;
    Ok(SharedBytes::new(map))
}

/// Maps and loads the `.ckpt` or `.safetensors` file at `path`; an error
/// names the file.
pub fn load(path: &Path) -> Result<Loaded> {
    let t0 = Instant::now();
    let bytes = map(path)?;
    let weights = Weights::from_shared(&bytes).with_context(|| format!("{}", path.display()))?;
    Ok(Loaded {
        weights,
        file_len: bytes.len() as u64,
        elapsed: t0.elapsed(),
    })
}

#[cfg(test)]
mod tests {
    use std::path::PathBuf;

    use mapit_fixtures::Scratch;
    use mapit_mapper::StoreAs;

    use super::*;

    fn golden(name: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../mapper/tests/golden")
            .join(name)
    }

    fn same(a: &Weights, b: &Weights) -> bool {
        a.config() == b.config() && a.tensors() == b.tensors()
    }

    #[test]
    fn mapped_golden_files_load_as_they_do_from_memory() {
        for name in [
            "weights.ckpt",
            "weights.safetensors",
            "weights_trained.ckpt",
            "weights_legacy.ckpt",
        ] {
            let path = golden(name);
            let mapped = load(&path).unwrap();
            let read = Weights::from_bytes(&std::fs::read(&path).unwrap()).unwrap();
            assert!(same(&mapped.weights, &read), "{name}");
            assert_eq!(mapped.weights.ignored(), read.ignored(), "{name}");
            assert!(mapped.summary().starts_with("weights loaded in "), "{name}");
        }
    }

    /// The f32 tensors of a mapped file point into the mapping; the f16
    /// ones are converted.
    #[test]
    fn f32_tensors_of_a_mapped_file_lie_in_the_mapping() {
        let f16_path = golden("weights.safetensors");
        let f16 = load(&f16_path).unwrap().weights;
        assert!(f16.tensors().values().all(|t| !t.is_in_place()));
        let dir = Scratch::new("weights-file-in-place");
        let f32_path = dir.join("f32.safetensors");
        std::fs::write(&f32_path, f16.to_safetensors(StoreAs::F32)).unwrap();
        for path in [f32_path, golden("weights_trained.ckpt")] {
            let bytes = map(&path).unwrap();
            let mapping = bytes.as_slice().as_ptr_range();
            let w = Weights::from_shared(&bytes).unwrap();
            // The tensors keep the mapping alive.
            drop(bytes);
            let read = Weights::from_bytes(&std::fs::read(&path).unwrap()).unwrap();
            assert!(same(&w, &read), "{}", path.display());
            for (name, t) in w.tensors() {
                let d = t.data().as_ptr_range();
                assert!(
                    t.is_in_place()
                        && mapping.start <= d.start.cast()
                        && d.end.cast() <= mapping.end,
                    "{}: {name}",
                    path.display()
                );
            }
            assert_eq!(w.footprint().copied, 0);
        }
    }

    #[test]
    fn truncated_corrupt_and_missing_files_are_errors_naming_the_file() {
        let file = std::fs::read(golden("weights_trained.ckpt")).unwrap();
        let dir = Scratch::new("weights-file-bad");
        let cut = dir.join("cut.ckpt");
        std::fs::write(&cut, &file[..file.len() / 2]).unwrap();
        let empty = dir.join("empty.safetensors");
        std::fs::write(&empty, b"").unwrap();
        let garbage = dir.join("garbage.safetensors");
        std::fs::write(&garbage, b"\x10\0\0\0\0\0\0\0{\"a\": 1}").unwrap();
        for path in [cut, empty, garbage, dir.join("absent.ckpt")] {
            let err = format!("{:#}", load(&path).err().unwrap());
            assert!(err.contains(&path.display().to_string()), "{err}");
        }
    }
}
