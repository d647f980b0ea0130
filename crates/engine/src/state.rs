//! One place's folder: where each output and checkpoint lives, and the
//! failure records behind `failed.jsonl`.
//!
//! Checkpoints are raw answers (tile bytes, search bodies, Overpass XML) or
//! small per-item records, each in its own file, so "the file exists" is
//! the whole resume logic and a killed run loses at most the items that were
//! in flight. Failures are one small file per item and stage under
//! `cache/failed/`; `failed.jsonl` is rebuilt from them, sorted, at the end
//! of every place, so it never holds a half-written line and is the same
//! whatever the order in which items failed.

use std::path::{Path, PathBuf};

use mapit_config::stage::Stage;
use mapit_dataset::layout::{self, MaskFormat, MaskKind, Place, TableFile};
use serde::{Deserialize, Serialize};

use crate::ctx::Ctx;
use crate::error::EngineError;
use crate::fsio;

/// The files of one place: MIA's layout ([`mapit_dataset::layout`]) plus
/// the engine's checkpoints under `cache/`.
#[derive(Debug, Clone)]
pub(crate) struct PlaceDir {
    pub(crate) root: PathBuf,
    place: Place,
}

impl PlaceDir {
    pub(crate) fn new(root: PathBuf) -> PlaceDir {
        PlaceDir {
            place: Place::new(root.clone()),
            root,
        }
    }
    pub(crate) fn path(&self, name: &str) -> PathBuf {
        self.root.join(name)
    }
    pub(crate) fn boundary(&self) -> PathBuf {
        self.place.boundary()
    }
    pub(crate) fn dump(&self) -> PathBuf {
        self.place.dump()
    }
    pub(crate) fn table(&self, table: TableFile) -> PathBuf {
        self.place.table(table)
    }
    pub(crate) fn split(&self) -> PathBuf {
        self.place.split()
    }
    /// A mask folder (the engine writes `.npy`).
    pub(crate) fn mask_dir(&self, kind: MaskKind) -> PathBuf {
        self.place.mask_dir(kind)
    }
    pub(crate) fn cache(&self, sub: &str) -> PathBuf {
        self.place.cache(sub)
    }
    pub(crate) fn osm_cache(&self) -> PathBuf {
        self.place.osm_cache_dir()
    }
    pub(crate) fn images(&self) -> PathBuf {
        self.place.images_dir()
    }
    pub(crate) fn image(&self, id: &str) -> PathBuf {
        self.place.image_of_id(id)
    }
    pub(crate) fn semantic(&self, id: &str) -> PathBuf {
        self.place.mask(MaskKind::Semantic, id, MaskFormat::Npy)
    }
    pub(crate) fn flood(&self, id: &str) -> PathBuf {
        self.place.mask(MaskKind::Visibility, id, MaskFormat::Npy)
    }
    pub(crate) fn view_records(&self) -> PathBuf {
        self.place.view_records_dir()
    }
    pub(crate) fn view(&self, id: &str) -> PathBuf {
        self.place.view_record(id)
    }
    fn failure_dir(&self, stage: Stage) -> PathBuf {
        self.cache("failed").join(stage.name())
    }
}

/// One item dropped by an error: a line of `failed.jsonl`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Failure {
    /// The stage that dropped it (`metadata`, `images`, `bev`, …).
    pub stage: String,
    /// The image id (or the tile/cell key for stages that work on those).
    pub id: String,
    /// Why, redacted.
    pub reason: String,
    /// Whether a later run retries it (it failed for a transient reason).
    pub transient: bool,
}

/// Item ids become file names; anything odd is replaced, so an id from the
/// network can never name a path outside the folder.
fn safe_name(id: &str) -> String {
    id.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

impl PlaceDir {
    /// Records that `id` failed at `stage`.
    pub(crate) fn record_failure(
        &self,
        ctx: &Ctx<'_>,
        stage: Stage,
        id: &str,
        reason: &str,
        transient: bool,
    ) -> Result<(), EngineError> {
        let dir = self.failure_dir(stage);
        fsio::create_dir(&dir)?;
        let f = Failure {
            stage: stage.name().to_owned(),
            id: id.to_owned(),
            reason: ctx.redactor.apply(reason),
            transient,
        };
        let json = serde_json::to_vec(&f).map_err(|e| EngineError::Data {
            path: dir.clone(),
            message: e.to_string(),
        })?;
        ctx.write(&dir.join(format!("{}.json", safe_name(id))), &json)
    }

    /// Forgets an earlier failure of `id` at `stage` (it succeeded now).
    pub(crate) fn clear_failure(
        &self,
        ctx: &Ctx<'_>,
        stage: Stage,
        id: &str,
    ) -> Result<(), EngineError> {
        let path = self
            .failure_dir(stage)
            .join(format!("{}.json", safe_name(id)));
        if path.exists() {
            ctx.remove(&path)?;
        }
        Ok(())
    }

    /// The failures recorded for `stage`, sorted by id.
    pub(crate) fn failures(&self, stage: Stage) -> Result<Vec<Failure>, EngineError> {
        let dir = self.failure_dir(stage);
        let mut out = Vec::new();
        for name in fsio::list_files(&dir)? {
            let p = dir.join(&name);
            let bytes = fsio::read(&p)?;
            let f: Failure = serde_json::from_slice(&bytes).map_err(|e| EngineError::Data {
                path: p.clone(),
                message: e.to_string(),
            })?;
            out.push(f);
        }
        out.sort_by(|a, b| a.id.cmp(&b.id));
        Ok(out)
    }

    /// Items of every stage that failed for a transient reason.
    pub(crate) fn transient_failures(&self) -> Result<usize, EngineError> {
        let mut n = 0;
        for stage in Stage::ALL {
            n += self.failures(stage)?.iter().filter(|f| f.transient).count();
        }
        Ok(n)
    }

    /// Ids that failed permanently at `stage`.
    pub(crate) fn permanent_failures(&self, stage: Stage) -> Result<Vec<String>, EngineError> {
        Ok(self
            .failures(stage)?
            .into_iter()
            .filter(|f| !f.transient)
            .map(|f| f.id)
            .collect())
    }

    /// Rebuilds `failed.jsonl` from the records (stage order, then id);
    /// returns the number of lines.
    pub(crate) fn write_failed_jsonl(&self, ctx: &Ctx<'_>) -> Result<usize, EngineError> {
        let mut text = String::new();
        let mut n = 0;
        for stage in Stage::ALL {
            for f in self.failures(stage)? {
                let line = serde_json::to_string(&f).map_err(|e| EngineError::Data {
                    path: self.path(layout::curate::FAILED_FILE),
                    message: e.to_string(),
                })?;
                text.push_str(&line);
                text.push('\n');
                n += 1;
            }
        }
        ctx.write(&self.path(layout::curate::FAILED_FILE), text.as_bytes())?;
        Ok(n)
    }
}

/// Reads a JSON checkpoint, naming the file when it does not parse.
pub(crate) fn read_json<T: for<'de> Deserialize<'de>>(path: &Path) -> Result<T, EngineError> {
    let bytes = fsio::read(path)?;
    serde_json::from_slice(&bytes).map_err(|e| EngineError::Data {
        path: path.to_path_buf(),
        message: format!("not the JSON this engine writes: {e}"),
    })
}

/// Reads a JSON checkpoint that may not exist.
pub(crate) fn read_json_optional<T: for<'de> Deserialize<'de>>(
    path: &Path,
) -> Result<Option<T>, EngineError> {
    if path.exists() {
        read_json(path).map(Some)
    } else {
        Ok(None)
    }
}

/// Serialises to pretty JSON with a final newline. `serde_json` writes a
/// non-finite float as `null`, so the output is always strict JSON.
pub(crate) fn to_json<T: Serialize>(value: &T) -> Vec<u8> {
    let mut v = serde_json::to_vec_pretty(value).unwrap_or_else(|_| b"null".to_vec());
    v.push(b'\n');
    v
}

/// Runs `f` over `items` on up to `workers` threads, in any order; results
/// come back in input order. Items not started because the run stopped are
/// `None`.
pub(crate) fn parallel_map<T: Sync, R: Send>(
    items: &[T],
    workers: usize,
    stop: &std::sync::atomic::AtomicBool,
    f: impl Fn(&T) -> R + Sync,
) -> Vec<Option<R>> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::Mutex;
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<R>>> = Mutex::new((0..items.len()).map(|_| None).collect());
    let workers = workers.clamp(1, items.len().max(1));
    std::thread::scope(|s| {
        for _ in 0..workers {
            s.spawn(|| loop {
                if stop.load(Ordering::Relaxed) {
                    break;
                }
                let i = next.fetch_add(1, Ordering::Relaxed);
                if i >= items.len() {
                    break;
                }
                let r = f(&items[i]);
                results.lock().unwrap_or_else(|p| p.into_inner())[i] = Some(r);
            });
        }
    });
    results.into_inner().unwrap_or_else(|p| p.into_inner())
}
