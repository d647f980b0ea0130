//! A copy of the output folder kept elsewhere (an object store), which the
//! engine writes through and asks about; the store's client lives with the
//! caller (`mapit-store`), so the engine links none.

/// A copy of the output folder somewhere else, kept in step with every
/// write and removal: how a dataset goes to an object store (the CLI's
/// `--out s3://…`, `mapit-store`). Keys are paths relative to the output
/// folder with `/` between names. The engine works in a local folder and
/// keeps there the small files it reads back (checkpoints, records); the
/// large outputs (photos, masks, OSM) may exist only in the mirror, which
/// is why existence is asked of it too.
pub trait Mirror: Send + Sync {
    /// Stores a complete file under `key` (one write: a reader never sees
    /// part of it).
    fn put(&self, key: &str, bytes: &[u8]) -> Result<(), String>;
    /// Removes `key` (absent is fine).
    fn delete(&self, key: &str) -> Result<(), String>;
    /// Whether `key` is there.
    fn has(&self, key: &str) -> bool;
    /// The file names directly under the folder `key` (no trailing `/`).
    fn list(&self, key: &str) -> Vec<String>;
    /// The bytes of `key`, if it is there.
    fn get(&self, key: &str) -> Result<Option<Vec<u8>>, String>;
}
