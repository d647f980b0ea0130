//! Weights loaded from a shared buffer, as the CLI hands over a memory
//! mapping: the same tensors as a load from borrowed bytes, with the `f32`
//! ones used where they lie in the buffer (their data pointers inside it)
//! and the rest converted; broken files are errors, never panics.

mod common;

use common::{assert_same, read};
use mapit_core::zip::{self, Tail};
use mapit_mapper::{SharedBytes, StoreAs, Weights, WeightsError};

/// A buffer starting `skew` bytes past an 8-byte boundary, whatever the
/// allocator does for a `Vec<u8>` (a mapping starts on a page).
struct Skewed {
    words: Vec<u64>,
    skew: usize,
    len: usize,
}

impl AsRef<[u8]> for Skewed {
    fn as_ref(&self) -> &[u8] {
        &bytemuck::cast_slice(&self.words)[self.skew..self.skew + self.len]
    }
}

fn shared(bytes: &[u8], skew: usize) -> SharedBytes {
    let mut words = vec![0u64; (bytes.len() + skew).div_ceil(8)];
    bytemuck::cast_slice_mut(&mut words)[skew..skew + bytes.len()].copy_from_slice(bytes);
    SharedBytes::new(Skewed {
        words,
        skew,
        len: bytes.len(),
    })
}

fn lies_in(t: &mapit_mapper::Tensor, buffer: &SharedBytes) -> bool {
    let b = buffer.as_slice().as_ptr_range();
    let d = t.data().as_ptr_range();
    let (start, end) = (d.start.cast::<u8>(), d.end.cast::<u8>());
    b.start <= start && end <= b.end
}

#[test]
fn a_mapped_f32_checkpoint_is_used_in_place_and_equals_the_copied_load() {
    let file = read("weights_trained.ckpt");
    let buffer = shared(&file, 0);
    let mapped = Weights::from_shared(&buffer).unwrap();
    assert_same(
        &mapped,
        &Weights::from_bytes(&file).unwrap(),
        "trained ckpt",
    );
    assert!(!mapped.tensors().is_empty());
    for (name, t) in mapped.tensors() {
        assert!(t.is_in_place() && lies_in(t, &buffer), "{name}");
    }
    let f = mapped.footprint();
    assert_eq!(f.copied, 0);
    assert!(f.in_place > 0 && f.in_place <= buffer.len());
    // The bytes from borrowed memory are all copies.
    let copied = Weights::from_bytes(&file).unwrap().footprint();
    assert_eq!((copied.in_place, copied.copied), (0, f.in_place));
}

#[test]
fn mixed_storages_are_in_place_only_where_contiguous_f32() {
    let file = read("weights.ckpt");
    let buffer = shared(&file, 0);
    let mapped = Weights::from_shared(&buffer).unwrap();
    assert_same(&mapped, &Weights::from_bytes(&file).unwrap(), "golden ckpt");
    let bb = "image_encoder.backbone_model.";
    let in_place = |n: &str| mapped.get(&format!("{bb}{n}")).unwrap().is_in_place();
    // FloatStorage, and two views of one FloatStorage (offsets 0 and E).
    assert!(in_place("cls_token"));
    assert!(in_place("norm.weight") && in_place("norm.bias"));
    // A strided f32 view is gathered; bf16 and f16 storages are converted.
    assert!(!in_place("blocks.0.attn.qkv.weight"));
    assert!(!in_place("blocks.0.ls1.gamma"));
    assert!(!in_place("blocks.0.attn.proj.weight"));
}

#[test]
fn safetensors_are_in_place_when_f32_and_converted_when_f16() {
    let f16_file = read("weights.safetensors");
    let f16 = Weights::from_shared(&shared(&f16_file, 0)).unwrap();
    assert_same(&f16, &Weights::from_bytes(&f16_file).unwrap(), "f16");
    assert_eq!(f16.footprint().in_place, 0);
    assert!(f16.tensors().values().all(|t| !t.is_in_place()));

    let f32_file = f16.to_safetensors(StoreAs::F32);
    let buffer = shared(&f32_file, 0);
    let f32 = Weights::from_shared(&buffer).unwrap();
    assert_same(&f32, &f16, "f32");
    for (name, t) in f32.tensors() {
        assert!(t.is_in_place() && lies_in(t, &buffer), "{name}");
    }
    assert_eq!(f32.footprint().copied, 0);
}

#[test]
fn misaligned_buffers_are_converted_with_the_same_values() {
    for name in ["weights_trained.ckpt", "weights.ckpt"] {
        let file = read(name);
        let copied = Weights::from_bytes(&file).unwrap();
        let mapped = Weights::from_shared(&shared(&file, 1)).unwrap();
        assert_same(&mapped, &copied, name);
        assert_eq!(mapped.footprint().in_place, 0, "{name}");
    }
}

/// Truncated and corrupted shared files fail with an error, never a panic,
/// and an error about a tensor's storage names the tensor.
#[test]
fn broken_shared_files_are_errors() {
    let st = read("weights.safetensors");
    let f32_file = Weights::from_bytes(&st)
        .unwrap()
        .to_safetensors(StoreAs::F32);
    for file in [read("weights_trained.ckpt"), read("weights.ckpt"), f32_file] {
        for cut in [1, 100, file.len() / 2, file.len() - 8] {
            let cut_file = &file[..file.len() - cut];
            assert!(
                Weights::from_shared(&shared(cut_file, 0)).is_err(),
                "cut {cut}"
            );
        }
        let mut state = 0x2545_f491_4f6c_dd1du64;
        for _ in 0..60 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let mut b = file.clone();
            let at = state as usize % b.len();
            b[at] ^= (state >> 32) as u8 | 1;
            let _ = Weights::from_shared(&shared(&b, 0));
        }
    }
    // Storage entries whose local headers are broken inside an intact
    // archive: the error names a tensor read from them.
    let mut file = read("weights_trained.ckpt");
    let full = Weights::from_bytes(&file).unwrap();
    let Tail::Directory(dir) = zip::read_tail(&file, file.len() as u64).unwrap() else {
        panic!("the whole file holds the directory")
    };
    for e in dir.entries.iter().filter(|e| e.name.contains("/data/")) {
        file[e.local_header as usize] ^= 0xff;
    }
    let err = Weights::from_shared(&shared(&file, 0)).unwrap_err();
    let WeightsError::Storage { name, reason } = &err else {
        panic!("{err}")
    };
    assert!(full.get(name).is_some(), "{err}");
    assert!(reason.contains("local header"), "{err}");
}
