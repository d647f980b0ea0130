//! Where a run's progress and messages go: the caller's to show (the CLI
//! draws indicatif bars from it), so the engine never prints.

use mapit_config::stage::Stage;

/// Where progress and messages go.
pub trait Progress: Send + Sync {
    /// A stage of a place starts with `total` items (0 when unknown).
    fn begin(&self, place: &str, stage: Stage, total: u64);
    /// `n` more items of the current stage are done.
    fn advance(&self, n: u64);
    /// The current stage ended; `summary` is one line.
    fn end(&self, summary: &str);
    /// A message (a warning, the yield table); already redacted.
    fn note(&self, message: &str);
}

/// A [`Progress`] that shows nothing.
pub struct Silent;

impl Progress for Silent {
    fn begin(&self, _: &str, _: Stage, _: u64) {}
    fn advance(&self, _: u64) {}
    fn end(&self, _: &str) {}
    fn note(&self, _: &str) {}
}
