//! A small, sans-I/O Parquet writer and reader for mapit's MIA-compatible
//! datasets (`image_points.parquet`, `image_metadata*.parquet`).
//!
//! The data engine builds a [`Table`] of named [`Column`]s, each a
//! `Vec<Option<T>>` of one [`DataType`]: UTF-8 strings, int64, double, bool
//! or list of doubles, all nullable. [`Table::to_parquet`] turns it into the
//! bytes of a Parquet file that pandas and pyarrow read unchanged (the same
//! schema shapes pyarrow writes for such a DataFrame), and
//! [`Table::from_parquet`] turns such bytes back into a `Table`, so a run
//! can resume from its own checkpoints. Errors are [`TableError`]s; no input
//! makes the reader panic.
//!
//! ```
//! use mapit_table::{Column, Table};
//!
//! let table = Table::new(vec![
//!     Column::utf8("id", vec![Some("1".into()), None]),
//!     Column::list_f64("geometry.coordinates", vec![Some(vec![Some(2.35), Some(48.85)]), None]),
//! ])?;
//! let bytes = table.to_parquet();
//! assert_eq!(Table::from_parquet(&bytes)?, table);
//! # Ok::<(), mapit_table::TableError>(())
//! ```
//!
//! Data flows through these (private) modules:
//!
//! - `table`: the data model and its validation ([`Table::new`]);
//! - `write`: each column → data pages of RLE/bit-packed levels (`levels`)
//!   and PLAIN values → one column chunk; then the `FileMetaData` footer,
//!   encoded with the Thrift compact protocol (`thrift`);
//! - `read`: the same in reverse, tolerant of what pyarrow adds and strict
//!   about everything else;
//! - `format`: the enum values and field ids of `parquet.thrift` that both
//!   sides share; `error`: [`TableError`].
//!
//! Scope: one row group, uncompressed, no dictionary, no statistics. Files
//! are larger than pyarrow's snappy-compressed ones (about the raw size of
//! the values), which is fine at MIA's scale and keeps the crate free of
//! dependencies and buildable for `wasm32-unknown-unknown`.
#![warn(missing_docs)]

mod error;
mod format;
mod levels;
mod read;
mod table;
mod thrift;
mod write;

pub use error::TableError;
pub use table::{Column, ColumnData, DataType, Table};
