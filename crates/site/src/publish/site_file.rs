//! One file of the site as the plans render it, before it is written.

/// One file of the site: its path from the site root and its bytes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SiteFile {
    /// Path from the site root, `/`-separated.
    pub path: String,
    /// Contents.
    pub bytes: Vec<u8>,
}
