//! MIA's image filter pipeline (`mia/fpv/filters.py`): an ordered list of
//! [`Filter`]s, each a [`FilterFn`] with MIA's exact maths, run over any
//! records that expose MIA's column names ([`Columns`]), reporting the yield
//! of every stage ([`FilterReport`]). [`Filter::from_call`] turns a function
//! name and its keyword arguments, as a pipeline file gives them, into a
//! filter; reading the file itself (MIA's YAML) is `mapit-config`'s job, so
//! the browser app and the engine make the same filter decisions from the
//! same typed calls.
//!
//! The record types of this crate implement [`Columns`]:
//! [`ImageEntity`](crate::graph::ImageEntity) (the Graph metadata of Stage
//! 2/3) and [`ImagePoint`](crate::mvt::ImagePoint) (tile points, for
//! filtering on `captured_at`/`is_pano` *before* any metadata request, which
//! MIA never did). Column names are MIA's flattened DataFrame names
//! ([`Column`]): `computed_geometry.coordinates`, `sfm_cluster.id`, …; `make`
//! and `model` read normalised ([`normalize_make_model`]), as in MIA's
//! `image_metadata.parquet`.
//!
//! Semantics follow pandas: a missing value (NaN) fails every comparison,
//! so the row is dropped, except under `value_in_list_filter` with
//! `exclude: true`, where `~isin` keeps it.
//!
//! Deviations from MIA, each documented where it applies:
//! [`FilterFn::Date`] thresholds are in UTC; a key that is not a
//! known column, an unknown keyword or a stub filter is rejected when the
//! pipeline is loaded, not mid-run; [`FilterFn::ProcessingFields`] (a mapit
//! addition) drops the records that would make MIA's Stage 5 lose a whole
//! sequence; a non-sequential pipeline over zero records reports
//! instead of dividing by zero.
//!
//! One module per job, each using only those listed after it: `mia` (MIA's
//! default pipeline, built in code), `args` (a pipeline file's calls →
//! [`Filter`]s), `pipeline` (running the stages and reporting their
//! yield), `functions` (what each filter keeps), `records` (how this
//! crate's records expose their columns), `columns` (MIA's column names
//! and the cells filters read).

mod args;
mod columns;
mod functions;
mod mia;
mod pipeline;
mod records;

pub use args::{Arg, ArgError};
pub use columns::{normalize_make_model, Cell, Column, Columns};
pub use functions::{angle_dist, haversine, FilterFn, Scalar, HAVERSINE_RADIUS_M};
pub use mia::mia_pipeline;
pub use pipeline::{Filter, FilterReport, Pipeline, StageYield};
