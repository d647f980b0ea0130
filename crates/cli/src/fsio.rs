//! File I/O for the CLI: the atomic writes of `mapit-fsio` (shared with the engine:
//! temp file + rename, so a killed run never leaves a truncated file under
//! its final name), with `anyhow` errors that name the file.

use std::path::Path;

use anyhow::Result;

/// Writes `bytes` to `path` through a temporary file in the same directory
/// and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    Ok(mapit_fsio::write_atomic(path, bytes)?)
}

/// [`write_atomic`] of the concatenation of `parts`.
pub fn write_atomic_parts(path: &Path, parts: &[&[u8]]) -> Result<()> {
    Ok(mapit_fsio::write_atomic_parts(path, parts)?)
}

/// Reads a whole file, naming it in the error.
pub fn read(path: &Path) -> Result<Vec<u8>> {
    Ok(mapit_fsio::read(path)?)
}

/// Creates a directory and its parents, naming it in the error.
pub fn create_dir(path: &Path) -> Result<()> {
    Ok(mapit_fsio::create_dir(path)?)
}
