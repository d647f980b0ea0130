//! An in-memory [`Disk`] for the tests: publishing's decisions checked
//! without touching the file system, with a clock that ticks on every
//! write so freshness is exact.

use std::collections::{BTreeMap, BTreeSet};
use std::io;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::{Duration, SystemTime};

use super::disk::{Disk, Entry, Stamp};

#[derive(Default)]
struct State {
    files: BTreeMap<PathBuf, (Vec<u8>, SystemTime)>,
    dirs: BTreeSet<PathBuf>,
    ticks: u64,
}

/// Files and directories in memory; every write is a second later than
/// the one before.
#[derive(Default)]
pub(super) struct MemDisk(Mutex<State>);

fn not_found(path: &Path) -> io::Error {
    io::Error::new(io::ErrorKind::NotFound, path.display().to_string())
}

impl MemDisk {
    /// Writes `bytes` at `path`, creating its directories.
    pub(super) fn add(&self, path: &Path, bytes: &[u8]) {
        self.create_dir_all(path.parent().unwrap()).unwrap();
        self.write_atomic(path, bytes).unwrap();
    }

    /// Every file, with its contents.
    pub(super) fn files(&self) -> BTreeMap<PathBuf, Vec<u8>> {
        let s = self.0.lock().unwrap();
        s.files
            .iter()
            .map(|(p, (b, _))| (p.clone(), b.clone()))
            .collect()
    }

    /// Every directory.
    pub(super) fn dirs(&self) -> BTreeSet<PathBuf> {
        self.0.lock().unwrap().dirs.clone()
    }
}

impl Disk for MemDisk {
    fn read(&self, path: &Path) -> io::Result<Vec<u8>> {
        let s = self.0.lock().unwrap();
        s.files
            .get(path)
            .map(|(b, _)| b.clone())
            .ok_or_else(|| not_found(path))
    }

    fn write_atomic(&self, path: &Path, bytes: &[u8]) -> io::Result<()> {
        let mut s = self.0.lock().unwrap();
        if !s.dirs.contains(path.parent().unwrap()) {
            return Err(not_found(path));
        }
        s.ticks += 1;
        let t = SystemTime::UNIX_EPOCH + Duration::from_secs(s.ticks);
        s.files.insert(path.to_path_buf(), (bytes.to_vec(), t));
        Ok(())
    }

    fn create_dir_all(&self, path: &Path) -> io::Result<()> {
        let mut s = self.0.lock().unwrap();
        for a in path.ancestors().filter(|a| !a.as_os_str().is_empty()) {
            s.dirs.insert(a.to_path_buf());
        }
        Ok(())
    }

    fn list(&self, dir: &Path) -> io::Result<Vec<Entry>> {
        let s = self.0.lock().unwrap();
        if !s.dirs.contains(dir) {
            return Err(not_found(dir));
        }
        let child = |p: &Path| p.parent() == Some(dir);
        let dirs = s.dirs.iter().filter(|p| child(p)).map(|p| Entry {
            path: p.clone(),
            is_dir: true,
        });
        let files = s.files.keys().filter(|p| child(p)).map(|p| Entry {
            path: p.clone(),
            is_dir: false,
        });
        Ok(dirs.chain(files).collect())
    }

    fn remove_file(&self, path: &Path) -> io::Result<()> {
        let mut s = self.0.lock().unwrap();
        s.files
            .remove(path)
            .map(|_| ())
            .ok_or_else(|| not_found(path))
    }

    fn remove_dir(&self, path: &Path) -> io::Result<()> {
        let mut s = self.0.lock().unwrap();
        let inside = |p: &Path| p.parent() == Some(path);
        if s.dirs.iter().any(|p| inside(p)) || s.files.keys().any(|p| inside(p)) {
            return Err(io::Error::other("directory not empty"));
        }
        s.dirs
            .remove(path)
            .then_some(())
            .ok_or_else(|| not_found(path))
    }

    fn stamp(&self, path: &Path) -> Option<Stamp> {
        let s = self.0.lock().unwrap();
        s.files.get(path).map(|(b, t)| Stamp {
            len: b.len() as u64,
            modified: *t,
        })
    }

    fn is_dir(&self, path: &Path) -> bool {
        self.0.lock().unwrap().dirs.contains(path)
    }

    fn is_file(&self, path: &Path) -> bool {
        self.0.lock().unwrap().files.contains_key(path)
    }
}
