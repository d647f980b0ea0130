//! The files of one run in the output directory: pages are rewritten only
//! when their bytes change (so a rerun leaves modification times, and
//! caches, alone), and what an earlier run left that this one did not
//! produce (a sample gone, fewer gallery pages, an app no longer copied) is
//! swept, so the directory ends as a fresh run would leave it.
//!
//! A place's folders are swept as soon as the place is done
//! ([`Output::finish_place`]), so the record of what the run produced
//! holds one place at a time; a place left as the last run made it
//! ([`Output::keep_place`]) is not even listed.

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use super::claim::{claim, OWNED_DIRS};
use super::disk::{Disk, Entry};
use super::error::PublishError;
use crate::urls::{place_dirs, place_files};

/// A site's output directory during one run. Shared by the threads that
/// write pictures and pages.
pub struct Output<'a> {
    pub(super) disk: &'a dyn Disk,
    root: PathBuf,
    /// Site-relative paths (`/`-separated) this run produced.
    expected: Mutex<HashSet<String>>,
    /// Site-relative folders already swept, or kept whole: the final
    /// sweep leaves them alone.
    settled: Mutex<HashSet<String>>,
    /// Files [`Output::put`] wrote because their bytes changed.
    written: AtomicUsize,
}

impl<'a> Output<'a> {
    /// Takes `root` for a site (see [`MARKER`](super::MARKER)): creates it,
    /// or refuses a directory that holds files and is no site.
    pub fn claim(disk: &'a dyn Disk, root: &Path) -> Result<Output<'a>, PublishError> {
        claim(disk, root)?;
        Ok(Output {
            disk,
            root: root.to_path_buf(),
            expected: Mutex::new(HashSet::new()),
            settled: Mutex::new(HashSet::new()),
            written: AtomicUsize::new(0),
        })
    }

    /// The output directory.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// Records that this run produces `rel`, so the sweep keeps it.
    pub fn expect(&self, rel: String) {
        self.expected
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .insert(rel);
    }

    /// Writes `bytes` at `rel` unless the file already holds them.
    pub fn put(&self, rel: &str, bytes: &[u8]) -> Result<(), PublishError> {
        let p = self.root.join(rel);
        self.expect(rel.to_string());
        if self.disk.read(&p).is_ok_and(|old| old == bytes) {
            return Ok(());
        }
        self.create_dir(p.parent().expect("site paths have a directory"))?;
        self.write(&p, bytes)?;
        self.written.fetch_add(1, Ordering::Relaxed);
        Ok(())
    }

    /// How many files [`Output::put`] has written so far.
    pub fn written(&self) -> usize {
        self.written.load(Ordering::Relaxed)
    }

    /// Keeps `place`'s files as an earlier run left them: the sweep
    /// neither lists nor removes them.
    pub fn keep_place(&self, place: &str) {
        self.settled
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .extend(place_dirs(place));
        for f in place_files(place) {
            self.expect(f);
        }
    }

    /// Sweeps `place`'s folders of what this run did not produce, once all
    /// its files are written and its pictures expected, and leaves them
    /// out of the final sweep. Returns how many files went.
    pub fn finish_place(&self, place: &str) -> Result<usize, PublishError> {
        let dirs = place_dirs(place);
        let mut expected = self.expected.lock().unwrap_or_else(|e| e.into_inner());
        let mut removed = 0;
        for d in &dirs {
            let dir = self.root.join(d);
            if self.disk.is_dir(&dir) {
                removed += self.sweep(&dir, &expected, &HashSet::new())?;
                self.remove_if_empty(&dir)?;
            }
        }
        // What is swept need not be remembered: memory stays one place's.
        expected.retain(|r| {
            !dirs.iter().any(|d| {
                r.strip_prefix(d.as_str())
                    .is_some_and(|t| t.starts_with('/'))
            })
        });
        self.settled
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .extend(dirs);
        Ok(removed)
    }

    /// Removes the files under the [`OWNED_DIRS`] that this run did not
    /// produce, then the directories left empty; folders already swept
    /// or kept are left alone. Returns how many files went.
    pub fn remove_stale(&self) -> Result<usize, PublishError> {
        let expected = self.expected.lock().unwrap_or_else(|e| e.into_inner());
        let settled = self.settled.lock().unwrap_or_else(|e| e.into_inner());
        let mut removed = 0;
        for d in OWNED_DIRS {
            let dir = self.root.join(d);
            if self.disk.is_dir(&dir) {
                removed += self.sweep(&dir, &expected, &settled)?;
                // Gone entirely when nothing is left (an app no longer
                // copied), as a fresh run would not make it.
                self.remove_if_empty(&dir)?;
            }
        }
        drop((expected, settled));
        Ok(removed + self.remove_stale_headers()?)
    }

    /// Whether this run wrote or kept the file at `rel`.
    pub(super) fn is_expected(&self, rel: &str) -> bool {
        let expected = self.expected.lock().unwrap_or_else(|e| e.into_inner());
        expected.contains(rel)
    }

    pub(super) fn remove(&self, path: &Path) -> Result<(), PublishError> {
        self.disk
            .remove_file(path)
            .map_err(PublishError::io("removing", path))
    }

    /// `path`'s place in the site, `/`-separated.
    fn rel(&self, path: &Path) -> Option<String> {
        path.strip_prefix(&self.root)
            .ok()
            .and_then(|r| r.to_str())
            .map(|r| r.replace(std::path::MAIN_SEPARATOR, "/"))
    }

    fn sweep(
        &self,
        dir: &Path,
        expected: &HashSet<String>,
        settled: &HashSet<String>,
    ) -> Result<usize, PublishError> {
        let mut removed = 0;
        for e in self.list(dir)? {
            let p = e.path;
            let rel = self.rel(&p);
            if e.is_dir {
                if rel.as_ref().is_some_and(|r| settled.contains(r)) {
                    continue;
                }
                removed += self.sweep(&p, expected, settled)?;
                self.remove_if_empty(&p)?;
                continue;
            }
            if rel.is_some_and(|r| !expected.contains(&r)) {
                self.remove(&p)?;
                removed += 1;
            }
        }
        Ok(removed)
    }

    fn remove_if_empty(&self, dir: &Path) -> Result<(), PublishError> {
        if self.disk.list(dir).is_ok_and(|e| e.is_empty()) {
            self.disk
                .remove_dir(dir)
                .map_err(PublishError::io("removing", dir))?;
        }
        Ok(())
    }

    pub(super) fn read(&self, path: &Path) -> Result<Vec<u8>, PublishError> {
        self.disk
            .read(path)
            .map_err(PublishError::io("reading", path))
    }

    pub(super) fn write(&self, path: &Path, bytes: &[u8]) -> Result<(), PublishError> {
        self.disk
            .write_atomic(path, bytes)
            .map_err(PublishError::io("writing", path))
    }

    pub(super) fn create_dir(&self, path: &Path) -> Result<(), PublishError> {
        self.disk
            .create_dir_all(path)
            .map_err(PublishError::io("creating directory", path))
    }

    pub(super) fn list(&self, dir: &Path) -> Result<Vec<Entry>, PublishError> {
        self.disk
            .list(dir)
            .map_err(PublishError::io("listing", dir))
    }
}

#[cfg(test)]
mod tests {
    use super::super::mem_disk::MemDisk;
    use super::*;

    #[test]
    fn unchanged_files_are_left_alone() {
        let disk = MemDisk::default();
        let root = Path::new("/site");
        let page = root.join("gallery/a/1.html");
        let out = Output::claim(&disk, root).unwrap();
        out.put("gallery/a/1.html", b"one").unwrap();
        assert_eq!(out.written(), 1);
        let t = disk.modified(&page).unwrap();
        let again = Output::claim(&disk, root).unwrap();
        again.put("gallery/a/1.html", b"one").unwrap();
        assert_eq!((again.written(), disk.modified(&page)), (0, Some(t)));
        again.put("gallery/a/1.html", b"two").unwrap();
        assert_eq!(again.written(), 1);
        assert_eq!(disk.read(&page).unwrap(), b"two");
    }

    #[test]
    fn what_a_run_did_not_produce_is_swept_from_the_owned_folders_only() {
        let disk = MemDisk::default();
        let root = Path::new("/site");
        let first = Output::claim(&disk, root).unwrap();
        for rel in [
            "gallery/a/1.html",
            "gallery/a/2.html",
            "samples/a/x.html",
            "app/index.html",
        ] {
            first.put(rel, b"old").unwrap();
        }
        disk.add(&root.join("CNAME"), b"example.org");
        let second = Output::claim(&disk, root).unwrap();
        second.put("gallery/a/1.html", b"old").unwrap();
        second.expect("img/a/x.thumb.jpg".into());
        assert_eq!(second.remove_stale().unwrap(), 3);
        let left: Vec<PathBuf> = disk.files().into_keys().collect();
        assert_eq!(
            left,
            ["/site/.mapit-site", "/site/CNAME", "/site/gallery/a/1.html"].map(PathBuf::from)
        );
        // Folders left empty go too, as a fresh run would not make them.
        assert!(!disk.is_dir(&root.join("samples")) && !disk.is_dir(&root.join("app")));
        assert!(disk.dirs().contains(&root.join("gallery/a")));
    }
}
