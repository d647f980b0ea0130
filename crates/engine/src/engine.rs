//! [`Engine`]: a checked config, an output folder and a token, ready to
//! run ([`crate::run`] has the run itself).

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use mapit_mapillary::request::Token;

use crate::config::Config;
use crate::error::EngineError;
use crate::mirror::Mirror;

/// A configured engine, ready to run.
pub struct Engine {
    pub(crate) config: Config,
    pub(crate) out: PathBuf,
    pub(crate) token: Option<Token>,
    pub(crate) stop: Arc<AtomicBool>,
    pub(crate) mirror: Option<Arc<dyn Mirror>>,
}

impl Engine {
    /// An engine writing under `out`. The token (already validated: a
    /// malformed one never gets this far) is needed by the Mapillary stages.
    pub fn new(config: Config, out: PathBuf, token: Option<Token>) -> Result<Engine, EngineError> {
        config.validate()?;
        // Load the pipeline now, so a broken filter file fails before any request.
        config.pipeline()?;
        Ok(Engine {
            config,
            out,
            token,
            stop: Arc::new(AtomicBool::new(false)),
            mirror: None,
        })
    }

    /// Keeps `mirror` in step with the output folder (see [`Mirror`]).
    pub fn with_mirror(mut self, mirror: Arc<dyn Mirror>) -> Engine {
        self.mirror = Some(mirror);
        self
    }

    /// A flag that stops the run when set (a Ctrl-C handler can set it).
    pub fn stop_flag(&self) -> Arc<AtomicBool> {
        self.stop.clone()
    }

    /// The output folder.
    pub fn out(&self) -> &Path {
        &self.out
    }
}
