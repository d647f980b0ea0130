//! [`DataType`], on its own so that both the data model (`table`) and the
//! errors (`error`) can name it without depending on each other.

use std::fmt;

/// The logical type of a column. Every type is nullable.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DataType {
    /// UTF-8 strings (Parquet `BYTE_ARRAY` annotated `STRING`; Arrow `string`).
    Utf8,
    /// Signed 64-bit integers (Parquet `INT64`; Arrow `int64`).
    Int64,
    /// IEEE 754 doubles (Parquet `DOUBLE`; Arrow `double`).
    Float64,
    /// Booleans (Parquet `BOOLEAN`; Arrow `bool`).
    Bool,
    /// Lists of nullable doubles (Parquet 3-level `LIST` of `DOUBLE`; Arrow
    /// `list<element: double>`). A row may be null, empty, or hold null
    /// elements.
    ListFloat64,
}

impl fmt::Display for DataType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            DataType::Utf8 => "utf8",
            DataType::Int64 => "int64",
            DataType::Float64 => "float64",
            DataType::Bool => "bool",
            DataType::ListFloat64 => "list<float64>",
        })
    }
}
