//! PyTorch / Lightning checkpoints: the ZIP reader, the pickle VM and the
//! tensor views they describe. Any bytes give weights or a typed error; no
//! storage view reads past its entry, and no tensor is allocated larger than
//! the bytes that back it.
#![no_main]

use libfuzzer_sys::fuzz_target;
use mapit_core::zip::ZipArchive;
use mapit_mapper::Weights;

fuzz_target!(|data: &[u8]| {
    if let Ok(zip) = ZipArchive::parse(data) {
        for name in zip.names() {
            let _ = zip.read(name);
        }
    }
    let _ = Weights::from_checkpoint(data);
});
