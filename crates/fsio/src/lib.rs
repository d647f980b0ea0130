//! File writes that are atomic: a killed run never leaves a truncated file
//! under its final name, so "the file exists" means "the file is complete".
//!
//! Every file the engine and the CLI write goes through [`write_atomic`]
//! (temporary file in the same directory, then a rename). There is no
//! fsync: the rename is atomic for any process that is killed, which is what
//! resuming needs; surviving a power cut would cost a disk flush per file.
//!
//! A process killed between creating and renaming its temporary file leaves
//! `.<name>.<pid>.tmp` behind; [`sweep_temporaries`] removes those at the
//! start of a run so a resumed dataset holds exactly what an uninterrupted
//! one does.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

/// A file-system operation that failed, naming the path.
#[derive(Debug, thiserror::Error)]
#[error("{action} {}: {source}", path.display())]
pub struct FsError {
    /// What was being done (`creating`, `reading`, `renaming … to`).
    pub action: String,
    /// The path involved.
    pub path: PathBuf,
    /// The OS error.
    #[source]
    pub source: std::io::Error,
}

fn fs_err(action: impl Into<String>, path: &Path, source: std::io::Error) -> FsError {
    FsError {
        action: action.into(),
        path: path.to_path_buf(),
        source,
    }
}

/// The temporary name [`write_atomic_parts`] uses for `path`.
fn temp_path(path: &Path) -> PathBuf {
    let dir = path.parent().unwrap_or_else(|| Path::new("."));
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("out");
    dir.join(format!(".{name}.{}.tmp", std::process::id()))
}

/// Writes `bytes` to `path` through a temporary file in the same directory
/// and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), FsError> {
    write_atomic_parts(path, &[bytes])
}

/// [`write_atomic`] of the concatenation of `parts` (a `.npy` header and its
/// data, without copying them together first).
pub fn write_atomic_parts(path: &Path, parts: &[&[u8]]) -> Result<(), FsError> {
    let tmp = temp_path(path);
    let mut f = fs::File::create(&tmp).map_err(|e| fs_err("creating", &tmp, e))?;
    for bytes in parts {
        f.write_all(bytes).map_err(|e| fs_err("writing", &tmp, e))?;
    }
    drop(f);
    fs::rename(&tmp, path).map_err(|e| {
        let _ = fs::remove_file(&tmp);
        fs_err(format!("renaming {} to", tmp.display()), path, e)
    })
}

/// Reads a whole file, naming it in the error.
pub fn read(path: &Path) -> Result<Vec<u8>, FsError> {
    fs::read(path).map_err(|e| fs_err("reading", path, e))
}

/// Reads a file that may not exist yet: `Ok(None)` when it does not.
pub fn read_optional(path: &Path) -> Result<Option<Vec<u8>>, FsError> {
    match fs::read(path) {
        Ok(b) => Ok(Some(b)),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(fs_err("reading", path, e)),
    }
}

/// Creates a directory and its parents, naming it in the error.
pub fn create_dir(path: &Path) -> Result<(), FsError> {
    fs::create_dir_all(path).map_err(|e| fs_err("creating directory", path, e))
}

/// Removes a file if it exists.
pub fn remove_file(path: &Path) -> Result<(), FsError> {
    match fs::remove_file(path) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(fs_err("removing", path, e)),
    }
}

/// Whether a file name is one of [`write_atomic`]'s temporaries.
pub fn is_temporary(name: &str) -> bool {
    name.starts_with('.') && name.ends_with(".tmp")
}

/// Removes every temporary file of [`write_atomic`] under `dir`
/// (recursively), left by a process that was killed mid-write. Returns how
/// many were removed. A missing `dir` is fine.
pub fn sweep_temporaries(dir: &Path) -> Result<usize, FsError> {
    sweep(dir, true)
}

/// [`sweep_temporaries`] of the files directly in `dir`, its sub-folders
/// left alone: for a folder whose sub-folders are too many to walk on
/// every run (a site's pages, whose folders the site sweeps itself).
pub fn sweep_temporaries_in(dir: &Path) -> Result<usize, FsError> {
    sweep(dir, false)
}

fn sweep(dir: &Path, recursive: bool) -> Result<usize, FsError> {
    let entries = match fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(0),
        Err(e) => return Err(fs_err("listing", dir, e)),
    };
    let mut n = 0;
    for entry in entries {
        let entry = entry.map_err(|e| fs_err("listing", dir, e))?;
        let path = entry.path();
        let kind = entry
            .file_type()
            .map_err(|e| fs_err("inspecting", &path, e))?;
        if kind.is_dir() {
            if recursive {
                n += sweep(&path, true)?;
            }
        } else if entry.file_name().to_str().is_some_and(is_temporary) {
            remove_file(&path)?;
            n += 1;
        }
    }
    Ok(n)
}

/// The names of the regular files directly in `dir`, sorted (empty when
/// `dir` does not exist); temporaries are left out.
pub fn list_files(dir: &Path) -> Result<Vec<String>, FsError> {
    let entries = match fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(fs_err("listing", dir, e)),
    };
    let mut out = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|e| fs_err("listing", dir, e))?;
        if let Some(name) = entry.file_name().to_str() {
            if !is_temporary(name) && entry.file_type().is_ok_and(|t| t.is_file()) {
                out.push(name.to_owned());
            }
        }
    }
    out.sort();
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_write_and_sweep() {
        let dir = std::env::temp_dir().join(format!("mapit-fsio-{}", std::process::id()));
        create_dir(&dir.join("sub")).unwrap();
        let p = dir.join("sub/a.bin");
        write_atomic_parts(&p, &[b"ab", b"cd"]).unwrap();
        assert_eq!(read(&p).unwrap(), b"abcd");
        // A temporary left by a killed writer is swept; real files stay.
        fs::write(dir.join("sub/.b.bin.123.tmp"), b"half").unwrap();
        fs::write(dir.join(".c.json.45.tmp"), b"half").unwrap();
        assert_eq!(list_files(&dir.join("sub")).unwrap(), ["a.bin"]);
        assert_eq!(sweep_temporaries_in(&dir).unwrap(), 1);
        assert!(dir.join("sub/.b.bin.123.tmp").exists());
        assert_eq!(sweep_temporaries(&dir).unwrap(), 1);
        assert!(p.exists());
        assert_eq!(read_optional(&dir.join("nope")).unwrap(), None);
        let e = read(&dir.join("nope")).unwrap_err().to_string();
        assert!(e.contains("nope"), "{e}");
        fs::remove_dir_all(&dir).unwrap();
    }
}
