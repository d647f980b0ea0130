//! Mask files from their bytes: `.npy`, or `.npz` as MIA's BEV stage saves
//! them.
//!
//! `np.savez_compressed(path, mask)` writes a ZIP archive with one deflated
//! entry, `arr_0.npy`, holding the array as a `.npy` file (NumPy marks the
//! entry ZIP64 whatever its size). An archive saved with a keyword
//! (`mask=...`) names the entry after it; one with a single entry is read
//! whatever its name. Both masks have fixed dtypes and shapes, checked here:
//!
//! - semantic: `bool (224, 224, 9)`, channels in MIA's order
//!   ([`mapit_core::BevClass`]);
//! - visibility (`flood_fill`): `uint8 (224, 224)`, 0 where the camera sees
//!   the ground, 127 behind buildings.

use mapit_core::mask::{MASK_SIZE, NUM_CLASSES};
use mapit_core::npy::{self, Array, Dtype, NpyError};
use mapit_core::zip::{ZipArchive, ZipError};
use mapit_core::{BevMask, VisibilityMask};

use crate::layout::MaskFormat;

/// The entry `np.savez` gives its first positional array.
pub const NPZ_ENTRY: &str = "arr_0.npy";

/// Why a mask file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum MaskError {
    /// The `.npy` data does not decode.
    #[error("{0}")]
    Npy(#[from] NpyError),
    /// The `.npz` archive does not read.
    #[error(".npz: {0}")]
    Zip(#[from] ZipError),
    /// The `.npz` archive holds no `arr_0.npy` and more than one array.
    #[error(".npz holds no {NPZ_ENTRY} but {0:?}; expected one array")]
    NoArray(Vec<String>),
    /// The array is not of the mask's dtype and shape.
    #[error("expected {expected}, found {dtype:?} {shape:?}")]
    Shape {
        /// What the mask must be.
        expected: &'static str,
        /// The dtype found.
        dtype: Dtype,
        /// The shape found.
        shape: Vec<usize>,
    },
}

/// The array of a mask file in `format`.
pub fn read_array(bytes: &[u8], format: MaskFormat) -> Result<Array, MaskError> {
    match format {
        MaskFormat::Npy => Ok(npy::decode(bytes)?),
        MaskFormat::Npz => {
            let zip = ZipArchive::parse(bytes)?;
            let entry = match zip.names() {
                names if names.iter().any(|n| n == NPZ_ENTRY) => NPZ_ENTRY.to_string(),
                [only] => only.clone(),
                names => return Err(MaskError::NoArray(names.to_vec())),
            };
            Ok(npy::decode(&zip.read(&entry)?)?)
        }
    }
}

/// A semantic mask, `bool (224, 224, 9)`.
pub fn decode_semantic(bytes: &[u8], format: MaskFormat) -> Result<BevMask, MaskError> {
    let a = read_array(bytes, format)?;
    let shape = [MASK_SIZE, MASK_SIZE, NUM_CLASSES];
    if a.dtype != Dtype::Bool || a.shape != shape {
        return Err(MaskError::Shape {
            expected: "bool (224, 224, 9)",
            dtype: a.dtype,
            shape: a.shape,
        });
    }
    let (dtype, shape) = (a.dtype, a.shape.clone());
    BevMask::from_bytes(a.data).ok_or(MaskError::Shape {
        expected: "bool (224, 224, 9)",
        dtype,
        shape,
    })
}

/// A visibility mask (`flood_fill`), `uint8 (224, 224)`.
pub fn decode_visibility(bytes: &[u8], format: MaskFormat) -> Result<VisibilityMask, MaskError> {
    let a = read_array(bytes, format)?;
    if a.dtype != Dtype::U8 || a.shape != [MASK_SIZE, MASK_SIZE] {
        return Err(MaskError::Shape {
            expected: "uint8 (224, 224)",
            dtype: a.dtype,
            shape: a.shape,
        });
    }
    Ok(VisibilityMask { data: a.data })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn npy_masks_decode_or_say_why_not() {
        let mut raw = vec![0u8; 224 * 224 * 9];
        raw[9 * 5] = 1; // road at (0, 5)
        let m = decode_semantic(
            &npy::encode(Dtype::Bool, &[224, 224, 9], &raw),
            MaskFormat::Npy,
        )
        .unwrap();
        assert!(m.get(0, 5, mapit_core::BevClass::Road));
        assert!(matches!(
            decode_semantic(
                &npy::encode(Dtype::U8, &[224, 224], &[0; 224 * 224]),
                MaskFormat::Npy
            ),
            Err(MaskError::Shape { .. })
        ));
        assert!(matches!(
            decode_semantic(b"garbage", MaskFormat::Npy),
            Err(MaskError::Npy(_))
        ));
        assert!(matches!(
            decode_semantic(b"garbage", MaskFormat::Npz),
            Err(MaskError::Zip(_))
        ));
        let v = decode_visibility(
            &npy::encode(Dtype::U8, &[224, 224], &[127; 224 * 224]),
            MaskFormat::Npy,
        )
        .unwrap();
        assert_eq!(v.visible_count(), 0);
        assert!(decode_visibility(
            &npy::encode(Dtype::Bool, &[224, 224, 9], &raw),
            MaskFormat::Npy
        )
        .is_err());
    }
}
