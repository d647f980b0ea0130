//! NumPy `.npy`: any bytes decode to an array or a typed error; a decoded
//! array re-encodes to a file that decodes to the same array (round trip).
#![no_main]

use libfuzzer_sys::fuzz_target;
use mapit_core::npy;

fuzz_target!(|data: &[u8]| {
    let Ok(a) = npy::decode(data) else { return };
    let again = npy::encode(a.dtype, &a.shape, &a.data);
    assert_eq!(npy::decode(&again).as_ref(), Ok(&a));
    if let Some(values) = a.to_f32() {
        assert_eq!(values.len() * 4, a.data.len());
    }
});
