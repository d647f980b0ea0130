//! Typed, nullable tables for mapit's MIA-compatible datasets
//! (`image_points.parquet`, `image_metadata*.parquet`), read from and
//! written to Parquet the way pandas does.
//!
//! The data engine builds a [`Table`] of named [`Column`]s, each a
//! `Vec<Option<T>>` of one [`DataType`]: UTF-8 strings, int64, double, bool
//! or list of doubles, all nullable. [`Table::to_parquet`] turns it into
//! the bytes of a Parquet file such as `DataFrame.to_parquet` writes by
//! default (snappy, dictionary pages, the schema shapes pyarrow gives such
//! a DataFrame), so pandas and MIA's trainer read it with the dtypes they
//! would give their own files. [`Table::from_parquet`] reads what pandas,
//! pyarrow and polars write (and our own files back, so a run can resume
//! from its checkpoints); [`Table::from_parquet_columns`] reads only the
//! columns a command needs, and [`Table::parquet_num_rows`] only the
//! footer. Errors are [`TableError`]s; no input makes the reader panic.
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
//! let ids = Table::from_parquet_columns(&bytes, &["id"])?;
//! assert_eq!(ids.utf8("id")?, [Some("1".to_owned()), None]);
//! # Ok::<(), mapit_table::TableError>(())
//! ```
//!
//! # Design
//!
//! The Parquet format itself (Thrift footer, pages, codecs, RLE and
//! dictionary encodings, statistics) is the `parquet` crate's, from Apache
//! arrow-rs, used through its column-level API without the Arrow feature
//! (the Arrow crates would double the build for no gain here: the model is
//! `Vec<Option<T>>`, not Arrow arrays). This crate holds what is mapit's:
//!
//! - `data_type`: [`DataType`]; `error`: [`TableError`], which names
//!   `DataType` (each module depends only on those above it);
//! - `table`: the data model and its validation ([`Table::new`]);
//! - `schema`: how each `DataType` looks in a Parquet schema, written the
//!   one way pyarrow writes it and read in every form other writers use
//!   (required columns, legacy lists, narrower numbers widened);
//! - `write`: table → definition/repetition levels and values per column,
//!   pandas' writer settings, and the choice of dictionary encoding per
//!   column (only where it makes the column smaller);
//! - `read`: levels and values per column → table, for all or some
//!   columns, checking every count against the footer.
//!
//! The `parquet` crate is native code only (zstd is C); nothing built for
//! the browser reads Parquet, and this crate is not built for wasm32.
#![warn(missing_docs)]

mod data_type;
mod error;
mod read;
mod schema;
mod table;
mod write;

pub use data_type::DataType;
pub use error::TableError;
pub use table::{Column, ColumnData, Table};
