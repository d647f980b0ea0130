//! Inputs that once broke a reader (found by the fuzz targets in `fuzz/` or
//! while writing them, docs/reliability.md), each now a typed error.

use mapit_core::npy::{self, NpyError};

/// A header NumPy itself writes for a 2³² × 2³² `uint8` array, with no
/// data: the element count once wrapped to 0 in 64 bits, so the empty data
/// "matched" and a 2⁶⁴-element array came back.
#[test]
fn npy_shape_whose_size_overflows_matches_no_data() {
    let bytes = include_bytes!("fuzz/npy-shape-overflows.npy");
    match npy::decode(bytes) {
        Err(NpyError::Length {
            actual: 0, shape, ..
        }) => assert_eq!(shape, [1 << 32, 1 << 32]),
        other => panic!("expected a length error, got {other:?}"),
    }
}
