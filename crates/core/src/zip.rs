//! Just enough of a ZIP reader for the archives mapit meets: PyTorch
//! checkpoints (`torch.save`) and NumPy's `.npz` (`np.savez_compressed`).
//!
//! `torch.save` writes an uncompressed ("stored") ZIP whose entries are padded
//! to 64-byte boundaries through the local header's extra field, switching to
//! ZIP64 records for large archives. Reading the central directory and slicing
//! stored entries straight out of the file buffer avoids copying hundreds of
//! megabytes. NumPy deflates each array of an `.npz` and marks its local
//! headers ZIP64; deflated entries are inflated with miniz_oxide.
//!
//! The archive is untrusted input: every offset and length read from it is
//! checked against the buffer before use (no arithmetic that can overflow),
//! bad input is a [`ZipError`], never a panic, and the only allocations are
//! the entry table (one record per central-directory entry actually present
//! in the buffer) and an inflated entry, which grows with the data inflated,
//! never with the size a header claims. CRCs are not checked: a corrupt
//! payload is caught by the format inside it (pickle, `.npy`).

use std::borrow::Cow;
use std::collections::HashMap;

/// Why a ZIP archive could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ZipError {
    /// No end-of-central-directory record was found.
    #[error("not a ZIP archive (no end-of-central-directory record)")]
    NotZip,
    /// A record points outside the file or has a bad signature.
    #[error("corrupt ZIP archive: {0}")]
    Corrupt(&'static str),
    /// An entry uses a compression method other than stored or deflate.
    #[error("ZIP entry {name:?} uses unsupported compression method {method}")]
    UnsupportedMethod {
        /// Entry name.
        name: String,
        /// ZIP method number.
        method: u16,
    },
    /// Inflating a deflated entry failed.
    #[error("ZIP entry {0:?} could not be inflated")]
    Inflate(String),
    /// The requested entry is not in the archive.
    #[error("ZIP entry {0:?} not found")]
    Missing(String),
}

#[derive(Debug, Clone)]
struct Entry {
    method: u16,
    compressed_size: u64,
    size: u64,
    local_header: u64,
}

/// A parsed ZIP central directory over a borrowed file buffer.
#[derive(Debug)]
pub struct ZipArchive<'a> {
    data: &'a [u8],
    names: Vec<String>,
    entries: HashMap<String, Entry>,
}

fn field(d: &[u8], at: usize, len: usize) -> Result<&[u8], ZipError> {
    at.checked_add(len)
        .and_then(|end| d.get(at..end))
        .ok_or(ZipError::Corrupt("record truncated"))
}

fn u16_at(d: &[u8], at: usize) -> Result<u16, ZipError> {
    field(d, at, 2).map(|b| u16::from_le_bytes([b[0], b[1]]))
}

fn u32_at(d: &[u8], at: usize) -> Result<u32, ZipError> {
    field(d, at, 4).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

fn u64_at(d: &[u8], at: usize) -> Result<u64, ZipError> {
    let b = field(d, at, 8)?;
    Ok(u64::from_le_bytes([
        b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7],
    ]))
}

fn to_usize(v: u64) -> Result<usize, ZipError> {
    usize::try_from(v).map_err(|_| ZipError::Corrupt("offset does not fit in memory"))
}

const EOCD_SIG: u32 = 0x0605_4b50;
const EOCD64_LOCATOR_SIG: u32 = 0x0706_4b50;
const EOCD64_SIG: u32 = 0x0606_4b50;
const CENTRAL_SIG: u32 = 0x0201_4b50;
const LOCAL_SIG: u32 = 0x0403_4b50;

impl<'a> ZipArchive<'a> {
    /// Reads the central directory of `data`.
    pub fn parse(data: &'a [u8]) -> Result<Self, ZipError> {
        if data.len() < 22 {
            return Err(ZipError::NotZip);
        }
        // The EOCD record is last, followed only by a comment of < 64 KiB.
        let lowest = data.len().saturating_sub(22 + 65_535);
        let eocd = (lowest..=data.len() - 22)
            .rev()
            .find(|&i| u32_at(data, i).ok() == Some(EOCD_SIG))
            .ok_or(ZipError::NotZip)?;
        let mut count = u64::from(u16_at(data, eocd + 10)?);
        let mut cd_size = u64::from(u32_at(data, eocd + 12)?);
        let mut cd_offset = u64::from(u32_at(data, eocd + 16)?);
        if eocd >= 20 && u32_at(data, eocd - 20)? == EOCD64_LOCATOR_SIG {
            let rec = to_usize(u64_at(data, eocd - 20 + 8)?)?;
            // A ZIP64 record is 56 bytes; checking it whole keeps the
            // offsets below in range.
            if rec > eocd.saturating_sub(56) || u32_at(data, rec)? != EOCD64_SIG {
                return Err(ZipError::Corrupt("bad ZIP64 end-of-central-directory"));
            }
            count = u64_at(data, rec + 32)?;
            cd_size = u64_at(data, rec + 40)?;
            cd_offset = u64_at(data, rec + 48)?;
        }
        let cd_start = to_usize(cd_offset)?;
        let cd_end = to_usize(cd_size)
            .ok()
            .and_then(|n| cd_start.checked_add(n))
            .filter(|&e| e <= data.len())
            .ok_or(ZipError::Corrupt("central directory outside the file"))?;
        let mut names = Vec::new();
        let mut entries = HashMap::new();
        let mut at = cd_start;
        for _ in 0..count {
            if at + 46 > cd_end || u32_at(data, at)? != CENTRAL_SIG {
                return Err(ZipError::Corrupt("bad central directory entry"));
            }
            let method = u16_at(data, at + 10)?;
            let mut compressed_size = u64::from(u32_at(data, at + 20)?);
            let mut size = u64::from(u32_at(data, at + 24)?);
            let name_len = usize::from(u16_at(data, at + 28)?);
            let extra_len = usize::from(u16_at(data, at + 30)?);
            let comment_len = usize::from(u16_at(data, at + 32)?);
            let mut local_header = u64::from(u32_at(data, at + 42)?);
            let name_bytes = data
                .get(at + 46..at + 46 + name_len)
                .ok_or(ZipError::Corrupt("entry name truncated"))?;
            let name = String::from_utf8_lossy(name_bytes).into_owned();
            let extra = data
                .get(at + 46 + name_len..at + 46 + name_len + extra_len)
                .ok_or(ZipError::Corrupt("extra field truncated"))?;
            // ZIP64 extended information: only the fields saturated in the
            // fixed header are present, in this order.
            let mut e = 0;
            while e + 4 <= extra.len() {
                let id = u16_at(extra, e)?;
                let len = usize::from(u16_at(extra, e + 2)?);
                if id == 1 {
                    let mut f = e + 4;
                    for field in [&mut size, &mut compressed_size, &mut local_header] {
                        if *field == 0xFFFF_FFFF {
                            *field = u64_at(extra, f)?;
                            f += 8;
                        }
                    }
                }
                e += 4 + len;
            }
            names.push(name.clone());
            entries.insert(
                name,
                Entry {
                    method,
                    compressed_size,
                    size,
                    local_header,
                },
            );
            at += 46 + name_len + extra_len + comment_len;
        }
        Ok(Self {
            data,
            names,
            entries,
        })
    }

    /// Entry names in central-directory order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The uncompressed bytes of entry `name`, borrowed when it is stored.
    pub fn read(&self, name: &str) -> Result<Cow<'a, [u8]>, ZipError> {
        let entry = self
            .entries
            .get(name)
            .ok_or_else(|| ZipError::Missing(name.to_string()))?;
        let lh = to_usize(entry.local_header)?;
        // The fixed part of a local header is 30 bytes.
        if lh > self.data.len().saturating_sub(30) || u32_at(self.data, lh)? != LOCAL_SIG {
            return Err(ZipError::Corrupt("bad local header"));
        }
        // The local header's extra field (torch's alignment padding, NumPy's
        // ZIP64 sizes) may differ in length from the central directory's.
        let start = lh
            + 30
            + usize::from(u16_at(self.data, lh + 26)?)
            + usize::from(u16_at(self.data, lh + 28)?);
        let end = to_usize(entry.compressed_size)
            .ok()
            .and_then(|n| start.checked_add(n))
            .filter(|&e| e <= self.data.len())
            .ok_or(ZipError::Corrupt("entry data outside the file"))?;
        let raw = &self.data[start..end];
        let wrong_size = || ZipError::Corrupt("entry size differs from the central directory");
        match entry.method {
            0 if entry.size == entry.compressed_size => Ok(Cow::Borrowed(raw)),
            0 => Err(wrong_size()),
            8 => {
                // The limit only stops inflation early; the buffer grows
                // with what is inflated, never to the size claimed.
                let limit = usize::try_from(entry.size).unwrap_or(usize::MAX);
                let out = miniz_oxide::inflate::decompress_to_vec_with_limit(raw, limit)
                    .map_err(|_| ZipError::Inflate(name.to_string()))?;
                if out.len() as u64 != entry.size {
                    return Err(wrong_size());
                }
                Ok(Cow::Owned(out))
            }
            method => Err(ZipError::UnsupportedMethod {
                name: name.to_string(),
                method,
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A stored, single-entry archive written byte by byte from the format
    /// description (APPNOTE 4.3), independent of the reader.
    fn tiny_zip(name: &str, payload: &[u8]) -> Vec<u8> {
        let mut z = Vec::new();
        let n = name.len() as u16;
        z.extend_from_slice(&LOCAL_SIG.to_le_bytes());
        z.extend_from_slice(&[20, 0, 0, 0, 0, 0, 0, 0, 0, 0]);
        z.extend_from_slice(&0u32.to_le_bytes()); // crc (unchecked)
        z.extend_from_slice(&(payload.len() as u32).to_le_bytes());
        z.extend_from_slice(&(payload.len() as u32).to_le_bytes());
        z.extend_from_slice(&n.to_le_bytes());
        z.extend_from_slice(&3u16.to_le_bytes());
        z.extend_from_slice(name.as_bytes());
        z.extend_from_slice(b"pad");
        z.extend_from_slice(payload);
        let cd = z.len() as u32;
        z.extend_from_slice(&CENTRAL_SIG.to_le_bytes());
        z.extend_from_slice(&[20, 0, 20, 0, 0, 0, 0, 0, 0, 0, 0, 0]);
        z.extend_from_slice(&0u32.to_le_bytes());
        z.extend_from_slice(&(payload.len() as u32).to_le_bytes());
        z.extend_from_slice(&(payload.len() as u32).to_le_bytes());
        z.extend_from_slice(&n.to_le_bytes());
        z.extend_from_slice(&[0; 12]);
        z.extend_from_slice(&0u32.to_le_bytes()); // local header offset
        z.extend_from_slice(name.as_bytes());
        let cd_len = z.len() as u32 - cd;
        z.extend_from_slice(&EOCD_SIG.to_le_bytes());
        z.extend_from_slice(&[0, 0, 0, 0, 1, 0, 1, 0]);
        z.extend_from_slice(&cd_len.to_le_bytes());
        z.extend_from_slice(&cd.to_le_bytes());
        z.extend_from_slice(&0u16.to_le_bytes());
        z
    }

    #[test]
    fn reads_stored_entry() {
        let z = tiny_zip("a/data.pkl", b"hello");
        let zip = ZipArchive::parse(&z).unwrap();
        assert_eq!(zip.names(), ["a/data.pkl"]);
        assert_eq!(&*zip.read("a/data.pkl").unwrap(), b"hello");
        assert!(matches!(zip.read("nope"), Err(ZipError::Missing(_))));
    }

    /// `tiny_zip` with the payload deflated (method 8) by miniz_oxide's
    /// compressor, an independent implementation of the other direction.
    fn deflated_zip(name: &str, payload: &[u8]) -> Vec<u8> {
        let packed = miniz_oxide::deflate::compress_to_vec(payload, 6);
        let mut z = tiny_zip(name, &packed);
        let n = name.len();
        z[8] = 8; // local header: method
        z[22..26].copy_from_slice(&(payload.len() as u32).to_le_bytes());
        let cd = 30 + n + 3 + packed.len();
        z[cd + 10] = 8; // central directory: method
        z[cd + 24..cd + 28].copy_from_slice(&(payload.len() as u32).to_le_bytes());
        z
    }

    #[test]
    fn reads_deflated_entry_and_checks_its_size() {
        let payload: Vec<u8> = (0..5000u32).map(|i| (i % 7) as u8).collect();
        let z = deflated_zip("arr_0.npy", &payload);
        let zip = ZipArchive::parse(&z).unwrap();
        assert_eq!(&*zip.read("arr_0.npy").unwrap(), &payload[..]);
        // A central directory that claims another size is corrupt, whether
        // it claims less (inflation stops early) or more.
        let cd = u32_at(&z, z.len() - 22 + 16).unwrap() as usize;
        for claimed in [4999u32, 5001, u32::MAX - 1] {
            let mut bad = z.clone();
            bad[cd + 24..cd + 28].copy_from_slice(&claimed.to_le_bytes());
            let zip = ZipArchive::parse(&bad).unwrap();
            assert!(zip.read("arr_0.npy").is_err(), "claimed {claimed}");
        }
    }

    #[test]
    fn offsets_from_the_file_never_overflow() {
        let z = tiny_zip("x", b"hello");
        let cd = 30 + 1 + 3 + 5;
        // Local header offset at the end of the address space.
        let mut bad = z.clone();
        bad[cd + 42..cd + 46].copy_from_slice(&u32::MAX.to_le_bytes());
        let zip = ZipArchive::parse(&bad).unwrap();
        assert!(matches!(zip.read("x"), Err(ZipError::Corrupt(_))));
        // A ZIP64 locator pointing at u64::MAX.
        let mut bad = z[..z.len() - 22].to_vec();
        bad.extend_from_slice(&EOCD64_LOCATOR_SIG.to_le_bytes());
        bad.extend_from_slice(&0u32.to_le_bytes());
        bad.extend_from_slice(&u64::MAX.to_le_bytes());
        bad.extend_from_slice(&1u32.to_le_bytes());
        bad.extend_from_slice(&z[z.len() - 22..]);
        assert!(matches!(ZipArchive::parse(&bad), Err(ZipError::Corrupt(_))));
    }

    #[test]
    fn every_truncation_and_byte_flip_is_an_error_or_a_value() {
        let z = deflated_zip("arr_0.npy", &[1u8; 300]);
        let try_all = |bytes: &[u8]| {
            if let Ok(zip) = ZipArchive::parse(bytes) {
                for n in zip.names().to_vec() {
                    let _ = zip.read(&n);
                }
            }
        };
        for cut in 0..z.len() {
            try_all(&z[..cut]);
        }
        for i in 0..z.len() {
            for v in [0u8, 0xFF, z[i] ^ 0x80] {
                let mut b = z.clone();
                b[i] = v;
                try_all(&b);
            }
        }
    }

    #[test]
    fn rejects_garbage_and_truncation() {
        assert!(matches!(
            ZipArchive::parse(b"not a zip at all, no sir, not one bit"),
            Err(ZipError::NotZip)
        ));
        let z = tiny_zip("x", b"hello");
        for cut in [5, 20, 40] {
            assert!(ZipArchive::parse(&z[..z.len() - cut]).is_err());
        }
    }
}
