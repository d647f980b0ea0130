//! MIA's mask files: `.npz` (a ZIP of `.npy`, as `np.savez_compressed`
//! writes) and `.npy`. Any bytes give a mask, an array or a typed error;
//! inflating is bounded by the entry's declared size.
#![no_main]

use libfuzzer_sys::fuzz_target;
use mapit_dataset::mask::{decode_semantic, decode_visibility, read_array};
use mapit_dataset::MaskFormat;

fuzz_target!(|data: &[u8]| {
    if read_array(data, MaskFormat::Npz).is_ok() {
        let _ = decode_semantic(data, MaskFormat::Npz);
        let _ = decode_visibility(data, MaskFormat::Npz);
    }
});
