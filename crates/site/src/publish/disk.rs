//! The file operations publishing needs, supplied by the caller: this crate
//! decides what is written, kept and removed, but does no file I/O of its
//! own. The CLI gives it the real file system (every write atomic); the
//! tests an in-memory one.

use std::io;
use std::path::{Path, PathBuf};
use std::time::SystemTime;

/// One entry of a directory listing.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Entry {
    /// The entry's path (the listed directory joined with its name).
    pub path: PathBuf,
    /// Whether the entry itself is a directory; a symbolic link to one is
    /// not, so a walk that follows only these never loops.
    pub is_dir: bool,
}

/// A file's or folder's size and modification time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Stamp {
    /// Size in bytes.
    pub len: u64,
    /// Modification time.
    pub modified: SystemTime,
}

/// A file system to publish into (and to read the dataset's pictures
/// from). Shared by the threads that write pictures and pages.
pub trait Disk: Sync {
    /// The whole file.
    fn read(&self, path: &Path) -> io::Result<Vec<u8>>;
    /// Replaces `path` with `bytes` so that no reader, and no later run
    /// after a kill, ever sees a partial file. The directory exists.
    fn write_atomic(&self, path: &Path, bytes: &[u8]) -> io::Result<()>;
    /// Creates a directory and its missing parents.
    fn create_dir_all(&self, path: &Path) -> io::Result<()>;
    /// The entries of a directory, in any order.
    fn list(&self, dir: &Path) -> io::Result<Vec<Entry>>;
    /// Removes a file.
    fn remove_file(&self, path: &Path) -> io::Result<()>;
    /// Removes an empty directory.
    fn remove_dir(&self, path: &Path) -> io::Result<()>;
    /// The size and modification time of a file or folder, following
    /// symbolic links; `None` when it is missing or cannot be read.
    fn stamp(&self, path: &Path) -> Option<Stamp>;
    /// The modification time of [`Disk::stamp`].
    fn modified(&self, path: &Path) -> Option<SystemTime> {
        self.stamp(path).map(|s| s.modified)
    }
    /// Whether `path` is a directory, following symbolic links.
    fn is_dir(&self, path: &Path) -> bool;
    /// Whether `path` is a file, following symbolic links.
    fn is_file(&self, path: &Path) -> bool;
}
