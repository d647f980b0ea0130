//! [`DataType`], on its own so that both the data model (`table`) and the
//! errors (`error`) can name it without depending on each other.

use std::fmt;

/// The logical type of a column. Every type is nullable.
///
/// Each is written as the Parquet type named below; reading also accepts
/// what converts without loss (see each variant).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DataType {
    /// UTF-8 strings (Parquet `BYTE_ARRAY` annotated `STRING`; Arrow
    /// `string`). Read also from `large_string`, `ENUM`, `JSON` and
    /// unannotated byte arrays that hold UTF-8.
    Utf8,
    /// Signed 64-bit integers (Parquet `INT64`; Arrow `int64`). Read also
    /// from `INT32` and the 8- to 32-bit signed and unsigned integers.
    Int64,
    /// IEEE 754 doubles (Parquet `DOUBLE`; Arrow `double`). Read also from
    /// `FLOAT`.
    Float64,
    /// Booleans (Parquet `BOOLEAN`; Arrow `bool`).
    Bool,
    /// Lists of nullable doubles (Parquet 3-level `LIST` of `DOUBLE`; Arrow
    /// `list<element: double>`). A row may be null, empty, or hold null
    /// elements. Read also from `large_list`, lists of `FLOAT`, the legacy
    /// two-level list forms and bare repeated doubles.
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
