//! The one error type of the crate.
//!
//! Building a [`Table`](crate::Table) and decoding a Parquet file fail in
//! different ways, but callers (the engine resuming a run from its own
//! checkpoints) mostly want to know "is this file usable, and if not, is it
//! damaged or merely written by something we do not speak". Hence one enum
//! whose variants separate *your table is inconsistent*, *these bytes are
//! broken* and *this is valid Parquet outside our subset*.

use crate::data_type::DataType;

/// Everything that can go wrong when building, accessing or decoding a table.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum TableError {
    /// A column's length differs from the first column's.
    #[error("column {name:?} has {len} rows but the table has {expected}")]
    LengthMismatch {
        /// The offending column.
        name: String,
        /// Its length.
        len: usize,
        /// The length of the first column.
        expected: usize,
    },

    /// Two columns share a name.
    #[error("duplicate column name {0:?}")]
    DuplicateColumn(String),

    /// One row of a column would not fit in a Parquet page (strings over
    /// 1 GiB, or lists of more than 128 Mi elements).
    #[error("row {row} of column {name:?} is too large for a Parquet page")]
    ValueTooLarge {
        /// The offending column.
        name: String,
        /// The offending row.
        row: usize,
    },

    /// No column has the requested name.
    #[error("no column named {0:?}")]
    NoSuchColumn(String),

    /// The column exists but holds another type than the one asked for.
    #[error("column {name:?} is {actual}, not {requested}")]
    WrongType {
        /// The column.
        name: String,
        /// What it holds.
        actual: DataType,
        /// What the caller asked for.
        requested: DataType,
    },

    /// The bytes do not start and end with the `PAR1` magic.
    #[error("not a Parquet file (missing PAR1 magic)")]
    BadMagic,

    /// The file ends before a structure it announces.
    #[error("truncated Parquet file: {0}")]
    Truncated(String),

    /// The bytes are Parquet-shaped but inconsistent: a bad footer, offsets
    /// out of range, pages that do not decompress or decode, level or value
    /// counts that do not add up.
    #[error("corrupt Parquet file: {0}")]
    Corrupt(String),

    /// A string column holds bytes that are not UTF-8.
    #[error("column {0:?} holds a value that is not valid UTF-8")]
    InvalidUtf8(String),

    /// Valid Parquet outside what this crate reads: column types that do
    /// not map onto [`DataType`] (timestamps, decimals, structs, lists of
    /// anything but doubles…), codecs not built in (brotli, LZ4, LZO),
    /// encryption.
    #[error("unsupported Parquet feature: {0}")]
    Unsupported(String),
}

impl TableError {
    /// Sorts the `parquet` crate's errors into the variants above. Kept out
    /// of the public API (no `From` impl) so that the `parquet` version is
    /// not part of this crate's interface.
    pub(crate) fn from_parquet(e: parquet::errors::ParquetError) -> TableError {
        use parquet::errors::ParquetError as P;
        match e {
            P::NYI(m) => TableError::Unsupported(m),
            P::EOF(m) => TableError::Truncated(m),
            P::NeedMoreData(_) | P::NeedMoreDataRange(_) => TableError::Truncated(e.to_string()),
            other => TableError::Corrupt(other.to_string()),
        }
    }
}
