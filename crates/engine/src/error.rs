//! Why a run, or one of its places, could not go on: the one error type of
//! the engine, and which of its cases end the whole run.

use std::path::PathBuf;

use crate::config::ConfigError;
use crate::fsio::FsError;
use crate::http::{HttpError, Redactor};

/// Why a run (or a place) could not go on.
#[derive(Debug, thiserror::Error)]
pub enum EngineError {
    /// The configuration is unusable.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A file could not be read or written.
    #[error(transparent)]
    Fs(#[from] FsError),
    /// A request failed and the stage cannot do without it.
    #[error(transparent)]
    Http(#[from] HttpError),
    /// A place could not be curated (its name is in the message).
    #[error("place {place:?}: {message}")]
    Place {
        /// The place's name.
        place: String,
        /// What went wrong.
        message: String,
    },
    /// A checkpoint or output on disk is not what this engine wrote.
    #[error("{}: {message}", path.display())]
    Data {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// Mapillary needs a token and none was given.
    #[error("stage {0} needs a Mapillary token (--token-file or MAPILLARY_TOKEN)")]
    NoToken(&'static str),
    /// The run was stopped before it finished (an abort was requested).
    #[error("the run was stopped before it finished")]
    Aborted,
    /// A sharded job that cannot go on: a set-up that is incomplete, or a
    /// finalize step with shards missing or incomplete (all named).
    #[error("{0}")]
    Shards(String),
    /// A daily budget is spent: the run stopped cleanly and resumes on a
    /// later day (the message says when).
    #[error("{0}")]
    Budget(String),
}

impl EngineError {
    /// Whether a later run may succeed where this failed: a request whose
    /// failure was transient (its item is recorded for a retry).
    pub fn is_transient(&self) -> bool {
        matches!(self, EngineError::Http(h) if h.is_transient())
    }

    /// Whether the whole run must stop (not just the current place).
    pub fn is_fatal(&self) -> bool {
        matches!(
            self,
            EngineError::Aborted
                | EngineError::Shards(_)
                | EngineError::Budget(_)
                | EngineError::NoToken(_)
                | EngineError::Config(_)
                | EngineError::Http(HttpError::Fatal { .. } | HttpError::Stopped { .. })
        )
    }

    /// This error, or one whose text cannot hold the token: where the text
    /// did, it is rebuilt as a [`EngineError::Place`]-like message.
    pub(crate) fn redacted(self, r: &Redactor) -> EngineError {
        let text = self.to_string();
        let clean = r.apply(&text);
        if clean == text {
            self
        } else {
            EngineError::Place {
                place: String::new(),
                message: clean,
            }
        }
    }
}
