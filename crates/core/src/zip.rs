//! Just enough of a ZIP reader for the archives mapit meets: PyTorch
//! checkpoints (`torch.save`) and NumPy's `.npz` (`np.savez_compressed`).
//!
//! `torch.save` writes an uncompressed ("stored") ZIP whose entries are padded
//! to 64-byte boundaries through the local header's extra field, switching to
//! ZIP64 records for large archives. Reading the central directory and slicing
//! stored entries straight out of the file buffer avoids copying hundreds of
//! megabytes, and [`ZipArchive::stored_range`] says where such an entry lies,
//! so a caller holding the file mapped uses its bytes in place. NumPy deflates each array of an `.npz` and marks its local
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
use std::ops::Range;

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

/// One central-directory entry: what it is and where its bytes are.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EntryInfo {
    /// Entry name (`archive/data/0`).
    pub name: String,
    /// ZIP method: 0 stored, 8 deflated.
    pub method: u16,
    /// Bytes of its data in the file.
    pub compressed_size: u64,
    /// Bytes once inflated.
    pub size: u64,
    /// Offset of its local header in the file.
    pub local_header: u64,
}

/// A ZIP archive's central directory, read from the end of the file.
#[derive(Debug, Clone)]
pub struct Directory {
    /// Entries in central-directory order.
    pub entries: Vec<EntryInfo>,
    /// Offset of the central directory in the file: where entry data ends.
    pub start: u64,
}

/// What the last bytes of a file told [`read_tail`].
#[derive(Debug, Clone)]
pub enum Tail {
    /// The whole central directory was in the bytes given.
    Directory(Directory),
    /// Part of the end records or the central directory lies before the
    /// bytes given: supply the file from this offset to its end.
    NeedFrom(u64),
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

/// The most bytes the end-of-central-directory record can sit from the end
/// of the file: the record (22) and a comment of up to 64 KiB.
pub const MAX_EOCD_DISTANCE: u64 = 22 + 65_535;

/// Reads the central directory from `tail`, the last `tail.len()` bytes of a
/// file of `file_len` bytes (the whole file when they are equal). A reader
/// of a remote file starts with a few KiB and supplies more when asked;
/// every offset read is checked against `file_len` and the bytes present.
pub fn read_tail(tail: &[u8], file_len: u64) -> Result<Tail, ZipError> {
    let tail_len = tail.len() as u64;
    let base = file_len
        .checked_sub(tail_len)
        .ok_or(ZipError::Corrupt("more bytes than the file holds"))?;
    if file_len < 22 {
        return Err(ZipError::NotZip);
    }
    if tail.len() < 22 {
        return Ok(Tail::NeedFrom(file_len - 22));
    }
    let lowest = tail.len().saturating_sub(MAX_EOCD_DISTANCE as usize);
    let Some(eocd) = (lowest..=tail.len() - 22)
        .rev()
        .find(|&i| u32_at(tail, i).ok() == Some(EOCD_SIG))
    else {
        // A comment may hide the record further back.
        let furthest = file_len.saturating_sub(MAX_EOCD_DISTANCE);
        return if base > furthest {
            Ok(Tail::NeedFrom(furthest))
        } else {
            Err(ZipError::NotZip)
        };
    };
    let eocd_at = base + eocd as u64;
    // Room for a ZIP64 locator before the record, but not in the bytes given.
    if eocd < 20 && eocd_at >= 20 {
        return Ok(Tail::NeedFrom(eocd_at - 20));
    }
    let mut count = u64::from(u16_at(tail, eocd + 10)?);
    let mut cd_size = u64::from(u32_at(tail, eocd + 12)?);
    let mut cd_offset = u64::from(u32_at(tail, eocd + 16)?);
    if eocd >= 20 && u32_at(tail, eocd - 20)? == EOCD64_LOCATOR_SIG {
        let rec = u64_at(tail, eocd - 20 + 8)?;
        // A ZIP64 record is 56 bytes and lies before its locator.
        if rec > eocd_at.saturating_sub(20 + 56) {
            return Err(ZipError::Corrupt("bad ZIP64 end-of-central-directory"));
        }
        if rec < base {
            return Ok(Tail::NeedFrom(rec));
        }
        let rec = to_usize(rec - base)?;
        if u32_at(tail, rec)? != EOCD64_SIG {
            return Err(ZipError::Corrupt("bad ZIP64 end-of-central-directory"));
        }
        count = u64_at(tail, rec + 32)?;
        cd_size = u64_at(tail, rec + 40)?;
        cd_offset = u64_at(tail, rec + 48)?;
    }
    let cd_end = cd_offset
        .checked_add(cd_size)
        .filter(|&e| e <= file_len)
        .ok_or(ZipError::Corrupt("central directory outside the file"))?;
    if cd_offset < base {
        return Ok(Tail::NeedFrom(cd_offset));
    }
    let cd_start = to_usize(cd_offset - base)?;
    let cd_end = to_usize(cd_end - base)?;
    let mut entries = Vec::new();
    let mut at = cd_start;
    for _ in 0..count {
        if at + 46 > cd_end || u32_at(tail, at)? != CENTRAL_SIG {
            return Err(ZipError::Corrupt("bad central directory entry"));
        }
        let method = u16_at(tail, at + 10)?;
        let mut compressed_size = u64::from(u32_at(tail, at + 20)?);
        let mut size = u64::from(u32_at(tail, at + 24)?);
        let name_len = usize::from(u16_at(tail, at + 28)?);
        let extra_len = usize::from(u16_at(tail, at + 30)?);
        let comment_len = usize::from(u16_at(tail, at + 32)?);
        let mut local_header = u64::from(u32_at(tail, at + 42)?);
        let name_bytes = tail
            .get(at + 46..at + 46 + name_len)
            .ok_or(ZipError::Corrupt("entry name truncated"))?;
        let name = String::from_utf8_lossy(name_bytes).into_owned();
        let extra = tail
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
        entries.push(EntryInfo {
            name,
            method,
            compressed_size,
            size,
            local_header,
        });
        at += 46 + name_len + extra_len + comment_len;
    }
    Ok(Tail::Directory(Directory {
        entries,
        start: cd_offset,
    }))
}

/// Where an entry's data lies in `span` (the file's bytes from its local
/// header on), as the archive holds it: stored or deflated.
fn data_range(entry: &EntryInfo, span: &[u8]) -> Result<Range<usize>, ZipError> {
    // The fixed part of a local header is 30 bytes.
    if span.len() < 30 || u32_at(span, 0)? != LOCAL_SIG {
        return Err(ZipError::Corrupt("bad local header"));
    }
    // The local header's extra field (torch's alignment padding, NumPy's
    // ZIP64 sizes) may differ in length from the central directory's.
    let start = 30 + usize::from(u16_at(span, 26)?) + usize::from(u16_at(span, 28)?);
    let end = to_usize(entry.compressed_size)
        .ok()
        .and_then(|n| start.checked_add(n))
        .filter(|&e| e <= span.len())
        .ok_or(ZipError::Corrupt("entry data outside the file"))?;
    Ok(start..end)
}

fn wrong_size() -> ZipError {
    ZipError::Corrupt("entry size differs from the central directory")
}

/// Whether an entry's data is its content as it lies in the file (stored),
/// rather than deflated; any other method, or a stored entry whose two
/// sizes disagree, is an error.
fn is_stored(entry: &EntryInfo) -> Result<bool, ZipError> {
    match entry.method {
        0 if entry.size == entry.compressed_size => Ok(true),
        0 => Err(wrong_size()),
        8 => Ok(false),
        method => Err(ZipError::UnsupportedMethod {
            name: entry.name.clone(),
            method,
        }),
    }
}

/// The bytes of one entry, from `span`: the file's bytes starting at the
/// entry's local header and reaching at least to the end of its data.
/// Borrowed when the entry is stored.
pub fn entry_bytes<'a>(entry: &EntryInfo, span: &'a [u8]) -> Result<Cow<'a, [u8]>, ZipError> {
    let raw = &span[data_range(entry, span)?];
    if is_stored(entry)? {
        return Ok(Cow::Borrowed(raw));
    }
    // The limit only stops inflation early; the buffer grows with what is
    // inflated, never to the size claimed.
    let limit = usize::try_from(entry.size).unwrap_or(usize::MAX);
    let out = miniz_oxide::inflate::decompress_to_vec_with_limit(raw, limit)
        .map_err(|_| ZipError::Inflate(entry.name.clone()))?;
    if out.len() as u64 != entry.size {
        return Err(wrong_size());
    }
    Ok(Cow::Owned(out))
}

/// A parsed ZIP central directory over a borrowed file buffer.
#[derive(Debug)]
pub struct ZipArchive<'a> {
    data: &'a [u8],
    names: Vec<String>,
    entries: HashMap<String, EntryInfo>,
}

impl<'a> ZipArchive<'a> {
    /// Reads the central directory of `data`.
    pub fn parse(data: &'a [u8]) -> Result<Self, ZipError> {
        let directory = match read_tail(data, data.len() as u64)? {
            Tail::Directory(d) => d,
            // Every offset lies in the file, and all of it is here.
            Tail::NeedFrom(_) => return Err(ZipError::Corrupt("record truncated")),
        };
        let names = directory.entries.iter().map(|e| e.name.clone()).collect();
        let entries = directory
            .entries
            .into_iter()
            .map(|e| (e.name.clone(), e))
            .collect();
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
        let (entry, span) = self.locate(name)?;
        entry_bytes(entry, span)
    }

    /// Where the content of entry `name` lies in the buffer given to
    /// [`parse`](Self::parse) when the entry is stored, for a caller that
    /// holds that buffer shared and uses the content in place (a mapped
    /// checkpoint's tensors); `None` when it is deflated, to be read with
    /// [`read`](Self::read).
    pub fn stored_range(&self, name: &str) -> Result<Option<Range<usize>>, ZipError> {
        let (entry, span) = self.locate(name)?;
        let range = data_range(entry, span)?;
        if !is_stored(entry)? {
            return Ok(None);
        }
        // `span` starts at the local header, which lies in the buffer.
        let base = to_usize(entry.local_header)?;
        Ok(Some(base + range.start..base + range.end))
    }

    /// Entry `name` and the buffer from its local header on.
    fn locate(&self, name: &str) -> Result<(&EntryInfo, &'a [u8]), ZipError> {
        let entry = self
            .entries
            .get(name)
            .ok_or_else(|| ZipError::Missing(name.to_string()))?;
        let span = self
            .data
            .get(to_usize(entry.local_header)?..)
            .ok_or(ZipError::Corrupt("bad local header"))?;
        Ok((entry, span))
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

    #[test]
    fn a_stored_entry_is_located_in_the_buffer_and_a_deflated_one_is_not() {
        let z = tiny_zip("a/data/0", b"hello");
        let zip = ZipArchive::parse(&z).unwrap();
        let range = zip.stored_range("a/data/0").unwrap().unwrap();
        assert_eq!(&z[range], b"hello");
        assert!(matches!(
            zip.stored_range("nope"),
            Err(ZipError::Missing(_))
        ));
        let z = deflated_zip("arr_0.npy", &[7u8; 300]);
        let zip = ZipArchive::parse(&z).unwrap();
        assert_eq!(zip.stored_range("arr_0.npy").unwrap(), None);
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
                    if let Ok(Some(r)) = zip.stored_range(&n) {
                        assert!(r.end <= bytes.len());
                    }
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
