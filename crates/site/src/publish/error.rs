//! What can stop publishing: every error names the file or directory at
//! fault, since publishing is where the paths are known.

use std::io;
use std::path::{Path, PathBuf};

use mapit_dataset::mask::MaskError;

use crate::SiteError;

/// Why a site, or one sample's pictures, could not be published. The
/// reason is the [`source`](std::error::Error::source), as in every error
/// chain, so a report that prints the chain says it once.
#[derive(Debug, thiserror::Error)]
pub enum PublishError {
    /// The output directory holds files and no ownership marker: it is
    /// someone else's, and nothing in it is touched.
    #[error("{} exists and is not a mapit site (no {marker} file): choose an empty or new directory", .dir.display())]
    NotASite {
        /// The directory.
        dir: PathBuf,
        /// The name of the marker it lacks.
        marker: &'static str,
    },
    /// A file operation failed.
    #[error("{action} {}", .path.display())]
    Io {
        /// What was being done (`reading`, `writing`, `listing`, …).
        action: &'static str,
        /// The path involved.
        path: PathBuf,
        /// The operating system's reason.
        #[source]
        source: io::Error,
    },
    /// A photo that does not make pictures.
    #[error("{}", .path.display())]
    Photo {
        /// The photo.
        path: PathBuf,
        /// Why.
        #[source]
        source: SiteError,
    },
    /// A mask file that does not decode.
    #[error("{}", .path.display())]
    Mask {
        /// The mask file.
        path: PathBuf,
        /// Why.
        #[source]
        source: MaskError,
    },
    /// A picture of a mask that could not be encoded.
    #[error("{}", .path.display())]
    Picture {
        /// The picture that was being made.
        path: PathBuf,
        /// Why.
        #[source]
        source: SiteError,
    },
    /// A file of the app whose name is not UTF-8, which no link can name.
    #[error("{}: the app's file names must be UTF-8", .path.display())]
    AppFileName {
        /// The file.
        path: PathBuf,
    },
}

impl PublishError {
    /// The [`PublishError::Io`] of `action` on `path`, for `map_err`.
    pub(super) fn io(action: &'static str, path: &Path) -> impl FnOnce(io::Error) -> PublishError {
        let path = path.to_path_buf();
        move |source| PublishError::Io {
            action,
            path,
            source,
        }
    }
}
