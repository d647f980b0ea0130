//! What every stage of a run shares ([`Ctx`]), and the stages' only way to
//! the output folder: atomic writes that count towards an abort and copy
//! to the mirror, and reads, listings and removals that see the mirror too.

use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use mapit_mapillary::request::Token;

use crate::budget::TileBudget;
use crate::config::Config;
use crate::error::EngineError;
use crate::fsio;
use crate::http::{Client, Redactor};
use crate::mirror::Mirror;
use crate::progress::Progress;

/// Shared by every stage of a run: settings, the client, the write
/// counter that implements `abort_after_writes`, and the redactor.
pub(crate) struct Ctx<'a> {
    pub(crate) config: &'a Config,
    pub(crate) token: Option<&'a Token>,
    pub(crate) client: &'a Client,
    pub(crate) progress: &'a dyn Progress,
    pub(crate) redactor: &'a Redactor,
    pub(crate) stop: &'a AtomicBool,
    /// Set once the coverage tiles refused the header and took the token
    /// in `?access_token=`: every later tile request of the run uses that.
    pub(crate) tile_query: &'a AtomicBool,
    /// Today's coverage tiles left to this run.
    pub(crate) tiles: &'a TileBudget,
    pub(crate) output: Output<'a>,
}

/// Where a run's files go: the output folder, its mirror, and the count of
/// writes behind `abort_after_writes`. Only [`Ctx`]'s methods look inside,
/// so no stage can write past them.
pub(crate) struct Output<'a> {
    out: &'a Path,
    mirror: Option<&'a dyn Mirror>,
    writes: &'a AtomicU64,
    abort_after: Option<u64>,
}

impl<'a> Output<'a> {
    /// Files under `out` (kept in step with `mirror`), the run stopping
    /// once `abort_after` of them were written.
    pub(crate) fn new(
        out: &'a Path,
        mirror: Option<&'a dyn Mirror>,
        writes: &'a AtomicU64,
        abort_after: Option<u64>,
    ) -> Output<'a> {
        Output {
            out,
            mirror,
            writes,
            abort_after,
        }
    }
}

impl Ctx<'_> {
    /// Writes a file atomically, counting it; once the abort threshold is
    /// reached every further write fails with [`EngineError::Aborted`].
    /// A file that already holds exactly these bytes is left alone (and not
    /// counted): stages that rebuild a summary file on every run then cost
    /// no writes, so each resumed run makes progress.
    pub(crate) fn write(&self, path: &Path, bytes: &[u8]) -> Result<(), EngineError> {
        self.write_parts(path, &[bytes])
    }

    /// [`Ctx::write`] of several parts.
    pub(crate) fn write_parts(&self, path: &Path, parts: &[&[u8]]) -> Result<(), EngineError> {
        if self.stop.load(Ordering::Relaxed) {
            return Err(EngineError::Aborted);
        }
        let len: usize = parts.iter().map(|p| p.len()).sum();
        if std::fs::metadata(path).is_ok_and(|m| m.len() == len as u64) {
            if let Ok(existing) = std::fs::read(path) {
                let mut off = 0;
                let same = parts.iter().all(|p| {
                    let ok = existing.get(off..off + p.len()) == Some(*p);
                    off += p.len();
                    ok
                });
                if same {
                    return Ok(());
                }
            }
        }
        let n = self.output.writes.fetch_add(1, Ordering::SeqCst);
        if self.output.abort_after.is_some_and(|max| n >= max) {
            self.stop.store(true, Ordering::SeqCst);
            return Err(EngineError::Aborted);
        }
        fsio::write_atomic_parts(path, parts)?;
        if let (Some(m), Some(key)) = (self.output.mirror, self.key(path)) {
            m.put(&key, &parts.concat())
                .map_err(|e| self.mirror_error(path, e))?;
        }
        Ok(())
    }

    /// The mirror's key of a path under the output folder.
    fn key(&self, path: &Path) -> Option<String> {
        let rel = path.strip_prefix(self.output.out).ok()?;
        let names: Vec<&str> = rel.iter().map(|c| c.to_str()).collect::<Option<_>>()?;
        Some(names.join("/"))
    }

    fn mirror_error(&self, path: &Path, message: String) -> EngineError {
        EngineError::Data {
            path: path.to_path_buf(),
            message: format!("copying to the store: {}", self.redactor.apply(&message)),
        }
    }

    /// Whether a file is there, here or in the mirror.
    pub(crate) fn exists(&self, path: &Path) -> bool {
        path.exists()
            || self
                .output
                .mirror
                .zip(self.key(path))
                .is_some_and(|(m, k)| m.has(&k))
    }

    /// Removes a file here and from the mirror.
    pub(crate) fn remove(&self, path: &Path) -> Result<(), EngineError> {
        fsio::remove_file(path)?;
        if let (Some(m), Some(key)) = (self.output.mirror, self.key(path)) {
            m.delete(&key).map_err(|e| self.mirror_error(path, e))?;
        }
        Ok(())
    }

    /// The files of a folder, here and in the mirror, sorted.
    pub(crate) fn list_files(&self, dir: &Path) -> Result<Vec<String>, EngineError> {
        let mut names = fsio::list_files(dir)?;
        if let (Some(m), Some(key)) = (self.output.mirror, self.key(dir)) {
            names.extend(m.list(&key));
        }
        names.sort();
        names.dedup();
        Ok(names)
    }

    /// A file's bytes, from here or else from the mirror (`None`: in
    /// neither).
    pub(crate) fn read_optional(&self, path: &Path) -> Result<Option<Vec<u8>>, EngineError> {
        if let Some(b) = fsio::read_optional(path)? {
            return Ok(Some(b));
        }
        match (self.output.mirror, self.key(path)) {
            (Some(m), Some(key)) => m.get(&key).map_err(|e| self.mirror_error(path, e)),
            _ => Ok(None),
        }
    }

    /// The token, or an error naming the stage that needs it.
    pub(crate) fn token(&self, stage: &'static str) -> Result<&Token, EngineError> {
        self.token.ok_or(EngineError::NoToken(stage))
    }

    /// Whether the run is stopping.
    pub(crate) fn stopped(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }

    /// A redacted note.
    pub(crate) fn note(&self, message: &str) {
        self.progress.note(&self.redactor.apply(message));
    }

    /// The Mapillary endpoints of the config.
    pub(crate) fn endpoints(&self) -> mapit_mapillary::request::Endpoints {
        mapit_mapillary::request::Endpoints {
            graph: self.config.services.graph.clone(),
            tiles: self.config.services.tiles.clone(),
        }
    }
}
