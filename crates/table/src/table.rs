//! The in-memory data model: a [`Table`] of named, typed, nullable columns.
//!
//! The model is deliberately the column-of-`Option`s shape rather than an
//! Arrow-style buffer + validity bitmap: the engine builds these tables a
//! row at a time from JSON responses and tile features, tables are at most a
//! few hundred thousand rows, and `Vec<Option<T>>` is what such code wants to
//! push into and match on. The Parquet writer turns `None` into definition
//! levels; nothing else in the crate needs to know about bitmaps.
//!
//! A `Table` is validated once, in [`Table::new`] (equal lengths, unique
//! names, rows small enough for a page), so writing it cannot fail.

use crate::data_type::DataType;
use crate::error::TableError;

/// The values of one column, one `Option` per row (`None` = null).
#[derive(Debug, Clone, PartialEq)]
pub enum ColumnData {
    /// See [`DataType::Utf8`].
    Utf8(Vec<Option<String>>),
    /// See [`DataType::Int64`].
    Int64(Vec<Option<i64>>),
    /// See [`DataType::Float64`]. `Some(NaN)` is a value, distinct from null
    /// (pandas shows both as `NaN`).
    Float64(Vec<Option<f64>>),
    /// See [`DataType::Bool`].
    Bool(Vec<Option<bool>>),
    /// See [`DataType::ListFloat64`].
    ListFloat64(Vec<Option<Vec<Option<f64>>>>),
}

impl ColumnData {
    /// The number of rows.
    pub fn len(&self) -> usize {
        match self {
            ColumnData::Utf8(v) => v.len(),
            ColumnData::Int64(v) => v.len(),
            ColumnData::Float64(v) => v.len(),
            ColumnData::Bool(v) => v.len(),
            ColumnData::ListFloat64(v) => v.len(),
        }
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The type of the values.
    pub fn data_type(&self) -> DataType {
        match self {
            ColumnData::Utf8(_) => DataType::Utf8,
            ColumnData::Int64(_) => DataType::Int64,
            ColumnData::Float64(_) => DataType::Float64,
            ColumnData::Bool(_) => DataType::Bool,
            ColumnData::ListFloat64(_) => DataType::ListFloat64,
        }
    }
}

/// A named column.
#[derive(Debug, Clone, PartialEq)]
pub struct Column {
    name: String,
    data: ColumnData,
}

impl Column {
    /// A column from already-built data.
    pub fn new(name: impl Into<String>, data: ColumnData) -> Column {
        Column {
            name: name.into(),
            data,
        }
    }

    /// A string column.
    pub fn utf8(name: impl Into<String>, values: Vec<Option<String>>) -> Column {
        Column::new(name, ColumnData::Utf8(values))
    }

    /// An int64 column.
    pub fn int64(name: impl Into<String>, values: Vec<Option<i64>>) -> Column {
        Column::new(name, ColumnData::Int64(values))
    }

    /// A double column.
    pub fn float64(name: impl Into<String>, values: Vec<Option<f64>>) -> Column {
        Column::new(name, ColumnData::Float64(values))
    }

    /// A boolean column.
    pub fn bool(name: impl Into<String>, values: Vec<Option<bool>>) -> Column {
        Column::new(name, ColumnData::Bool(values))
    }

    /// A list-of-doubles column.
    pub fn list_f64(name: impl Into<String>, values: Vec<Option<Vec<Option<f64>>>>) -> Column {
        Column::new(name, ColumnData::ListFloat64(values))
    }

    /// The column's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The column's values.
    pub fn data(&self) -> &ColumnData {
        &self.data
    }

    /// Takes the values out.
    pub fn into_data(self) -> ColumnData {
        self.data
    }

    /// The type of the values.
    pub fn data_type(&self) -> DataType {
        self.data.data_type()
    }

    /// The number of rows.
    pub fn len(&self) -> usize {
        self.data.len()
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// The values if this is a string column.
    pub fn as_utf8(&self) -> Option<&[Option<String>]> {
        match &self.data {
            ColumnData::Utf8(v) => Some(v),
            _ => None,
        }
    }

    /// The values if this is an int64 column.
    pub fn as_int64(&self) -> Option<&[Option<i64>]> {
        match &self.data {
            ColumnData::Int64(v) => Some(v),
            _ => None,
        }
    }

    /// The values if this is a double column.
    pub fn as_float64(&self) -> Option<&[Option<f64>]> {
        match &self.data {
            ColumnData::Float64(v) => Some(v),
            _ => None,
        }
    }

    /// The values if this is a boolean column.
    pub fn as_bool(&self) -> Option<&[Option<bool>]> {
        match &self.data {
            ColumnData::Bool(v) => Some(v),
            _ => None,
        }
    }

    /// The values if this is a list-of-doubles column.
    pub fn as_list_f64(&self) -> Option<&[Option<Vec<Option<f64>>>]> {
        match &self.data {
            ColumnData::ListFloat64(v) => Some(v),
            _ => None,
        }
    }
}

/// Longest string one row may hold; keeps every page well under the
/// `i32` sizes of page headers.
pub(crate) const MAX_VALUE_BYTES: usize = 1 << 30;

/// Most elements one list row may hold, for the same reason.
pub(crate) const MAX_LIST_LEN: usize = MAX_VALUE_BYTES / 8;

/// A set of equally long, uniquely named columns, plus file-level key/value
/// metadata.
///
/// `PartialEq` compares values with `f64`'s `==`, so tables holding NaN are
/// never equal to anything, themselves included.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Table {
    columns: Vec<Column>,
    num_rows: usize,
    metadata: Vec<(String, String)>,
}

impl Table {
    /// Checks and assembles columns into a table.
    ///
    /// Fails if lengths differ, names repeat, or one row is too large for a
    /// Parquet page (a string over 1 GiB, a list over 128 Mi elements). A
    /// table without columns has zero rows.
    pub fn new(columns: Vec<Column>) -> Result<Table, TableError> {
        let num_rows = columns.first().map_or(0, Column::len);
        for (i, c) in columns.iter().enumerate() {
            if c.len() != num_rows {
                return Err(TableError::LengthMismatch {
                    name: c.name.clone(),
                    len: c.len(),
                    expected: num_rows,
                });
            }
            if columns[..i].iter().any(|o| o.name == c.name) {
                return Err(TableError::DuplicateColumn(c.name.clone()));
            }
            let too_large = match &c.data {
                ColumnData::Utf8(v) => v
                    .iter()
                    .position(|s| s.as_ref().is_some_and(|s| s.len() > MAX_VALUE_BYTES)),
                ColumnData::ListFloat64(v) => v
                    .iter()
                    .position(|l| l.as_ref().is_some_and(|l| l.len() > MAX_LIST_LEN)),
                _ => None,
            };
            if let Some(row) = too_large {
                return Err(TableError::ValueTooLarge {
                    name: c.name.clone(),
                    row,
                });
            }
        }
        Ok(Table {
            columns,
            num_rows,
            metadata: Vec::new(),
        })
    }

    /// Adds a file-level key/value pair (Parquet `key_value_metadata`),
    /// for instance `pandas` metadata. Keys may repeat; order is kept.
    pub fn with_metadata(mut self, key: impl Into<String>, value: impl Into<String>) -> Table {
        self.metadata.push((key.into(), value.into()));
        self
    }

    /// The file-level key/value pairs, in order.
    ///
    /// A table read from pyarrow's files carries its `ARROW:schema` and
    /// `pandas` entries here; drop them before writing a table whose columns
    /// changed, or pyarrow may apply a stale schema.
    pub fn metadata(&self) -> &[(String, String)] {
        &self.metadata
    }

    /// The value of the first pair with this key.
    pub fn metadata_value(&self, key: &str) -> Option<&str> {
        self.metadata
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }

    /// Replaces all key/value pairs.
    pub fn set_metadata(&mut self, metadata: Vec<(String, String)>) {
        self.metadata = metadata;
    }

    /// The number of rows.
    pub fn num_rows(&self) -> usize {
        self.num_rows
    }

    /// The number of columns.
    pub fn num_columns(&self) -> usize {
        self.columns.len()
    }

    /// The columns, in order.
    pub fn columns(&self) -> &[Column] {
        &self.columns
    }

    /// Takes the columns out.
    pub fn into_columns(self) -> Vec<Column> {
        self.columns
    }

    /// The column names, in order.
    pub fn column_names(&self) -> impl Iterator<Item = &str> + '_ {
        self.columns.iter().map(Column::name)
    }

    /// The column with this name.
    pub fn column(&self, name: &str) -> Option<&Column> {
        self.columns.iter().find(|c| c.name == name)
    }

    fn typed<'a, T: ?Sized>(
        &'a self,
        name: &str,
        requested: DataType,
        get: impl FnOnce(&'a Column) -> Option<&'a T>,
    ) -> Result<&'a T, TableError> {
        let c = self
            .column(name)
            .ok_or_else(|| TableError::NoSuchColumn(name.to_owned()))?;
        get(c).ok_or_else(|| TableError::WrongType {
            name: name.to_owned(),
            actual: c.data_type(),
            requested,
        })
    }

    /// The values of a string column.
    pub fn utf8(&self, name: &str) -> Result<&[Option<String>], TableError> {
        self.typed(name, DataType::Utf8, Column::as_utf8)
    }

    /// The values of an int64 column.
    pub fn int64(&self, name: &str) -> Result<&[Option<i64>], TableError> {
        self.typed(name, DataType::Int64, Column::as_int64)
    }

    /// The values of a double column.
    pub fn float64(&self, name: &str) -> Result<&[Option<f64>], TableError> {
        self.typed(name, DataType::Float64, Column::as_float64)
    }

    /// The values of a boolean column.
    pub fn bool(&self, name: &str) -> Result<&[Option<bool>], TableError> {
        self.typed(name, DataType::Bool, Column::as_bool)
    }

    /// The values of a list-of-doubles column.
    pub fn list_f64(&self, name: &str) -> Result<&[Option<Vec<Option<f64>>>], TableError> {
        self.typed(name, DataType::ListFloat64, Column::as_list_f64)
    }
}
