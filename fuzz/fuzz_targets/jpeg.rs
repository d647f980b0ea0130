//! Photo input (JPEG, PNG) through mapit-photo: any bytes decode to an
//! upright image with its EXIF, or a typed error; no allocation beyond the
//! `max_side` limit, whatever size the header claims.
#![no_main]

use libfuzzer_sys::fuzz_target;

/// Small enough to keep the fuzzer fast; the limit is what is under test.
const MAX_SIDE: u32 = 1024;

fuzz_target!(|data: &[u8]| {
    let Ok(photo) = mapit_photo::decode(data, MAX_SIDE) else {
        return;
    };
    let (w, h) = photo.stored_size;
    assert!(w <= MAX_SIDE && h <= MAX_SIDE, "{w}×{h} passed the limit");
    let _ = photo.exif.focal_ratio(photo.stored_size);
    let _ = photo.exif.sensor_size_mm(photo.stored_size);
});
