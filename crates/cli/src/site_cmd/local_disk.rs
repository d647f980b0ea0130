//! The disk as `mapit-site` publishes into it.

use std::io;
use std::path::Path;

use mapit_site::publish::{Disk, Entry, Stamp};

use crate::fsio;

/// The disk as `mapit-site` publishes into it: every write atomic
/// (through `mapit-fsio`), so a killed run leaves only complete files.
pub(super) struct LocalDisk;

impl Disk for LocalDisk {
    fn read(&self, path: &Path) -> io::Result<Vec<u8>> {
        std::fs::read(path)
    }

    fn write_atomic(&self, path: &Path, bytes: &[u8]) -> io::Result<()> {
        fsio::write_atomic(path, bytes).map_err(|e| e.source)
    }

    fn create_dir_all(&self, path: &Path) -> io::Result<()> {
        std::fs::create_dir_all(path)
    }

    fn list(&self, dir: &Path) -> io::Result<Vec<Entry>> {
        std::fs::read_dir(dir)?
            .map(|e| {
                let e = e?;
                Ok(Entry {
                    is_dir: e.file_type().is_ok_and(|t| t.is_dir()),
                    path: e.path(),
                })
            })
            .collect()
    }

    fn remove_file(&self, path: &Path) -> io::Result<()> {
        std::fs::remove_file(path)
    }

    fn remove_dir(&self, path: &Path) -> io::Result<()> {
        std::fs::remove_dir(path)
    }

    fn stamp(&self, path: &Path) -> Option<Stamp> {
        let m = std::fs::metadata(path).ok()?;
        Some(Stamp {
            len: m.len(),
            modified: m.modified().ok()?,
        })
    }

    fn is_dir(&self, path: &Path) -> bool {
        path.is_dir()
    }

    fn is_file(&self, path: &Path) -> bool {
        path.is_file()
    }
}
