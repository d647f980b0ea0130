//! What a caller asks of one run: the stages, and which part of a sharded
//! job it is ([`Mode`], whose phases [`crate::shard`] describes).

use crate::shard::ShardSpec;
use mapit_config::stage::Stage;

/// Which part of a job a run does ([`shard`](crate::shard) says how the
/// parts fit).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Mode {
    /// Everything in one process: set-up, every unit, finalize.
    #[default]
    Whole,
    /// Only the set-up (stages 1–5 of every place), at the job's full
    /// rates: the job a cluster runs before the shards.
    Setup,
    /// The set-up (reusing whatever is there) and one shard's units, at
    /// 1/N of the job's rates.
    Shard(ShardSpec),
    /// The finalize step: refuses unless every shard's report is there and
    /// complete.
    Finalize,
}

impl Mode {
    /// How many parts share the job's rates: each of N shards takes 1/N.
    pub(crate) fn rate_divisor(self) -> f64 {
        match self {
            Mode::Shard(s) => f64::from(s.count),
            _ => 1.0,
        }
    }

    /// The name a part of a sharded job logs its requests under
    /// (`shards/runs/<part>/`); a whole run and the finalize step log none.
    pub(crate) fn log_part(self) -> Option<String> {
        match self {
            Mode::Setup => Some("setup".to_owned()),
            Mode::Shard(s) => Some(s.name()),
            Mode::Whole | Mode::Finalize => None,
        }
    }

    /// Whether this part runs the set-up (stages 1–5).
    pub(crate) fn runs_setup(self) -> bool {
        self != Mode::Finalize
    }

    /// Whether this part downloads and renders units (stages 6–7).
    pub(crate) fn runs_units(self) -> bool {
        matches!(self, Mode::Whole | Mode::Shard(_))
    }
}

/// Options of one run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Stages to run (in stage order, whatever the order given).
    pub stages: Vec<Stage>,
    /// Stop (as if killed) once this many files have been written: how
    /// tests check that a resumed run equals an uninterrupted one.
    pub abort_after_writes: Option<u64>,
    /// The part of the job.
    pub mode: Mode,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            stages: Stage::ALL.to_vec(),
            abort_after_writes: None,
            mode: Mode::Whole,
        }
    }
}
