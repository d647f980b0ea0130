//! How each [`DataType`] looks in a Parquet schema, in both directions.
//!
//! Writing, every column is `OPTIONAL` (as pyarrow writes pandas data, so
//! nulls need no special case) and lists take the three-level shape of the
//! Parquet `LIST` spec, which is also pyarrow's:
//!
//! ```text
//! optional group <name> (LIST) {
//!   repeated group list {
//!     optional double element;
//!   }
//! }
//! ```
//!
//! giving each leaf entry a definition level of 0 (null list), 1 (empty
//! list), 2 (null element) or 3 (value) and a repetition level of 0 (first
//! entry of a row) or 1 (further element of the same list).
//!
//! Reading is wider, because other writers choose differently: `REQUIRED`
//! columns and list elements, the two-level legacy list forms, any names
//! for the list's inner nodes (polars and older pyarrow say `item`), and
//! narrower numbers widened losslessly (INT32 and UINT8..UINT32 to int64,
//! FLOAT to double; pandas `int32`/`float32` columns). Annotations that
//! would change a value's meaning (timestamps, dates, decimals, UINT64) are
//! refused by name rather than read as plain numbers.

use std::sync::Arc;

use parquet::basic::{ConvertedType, LogicalType, Repetition, Type as Physical};
use parquet::schema::types::{ColumnPath, Type, TypePtr};

use crate::data_type::DataType;
use crate::error::TableError;
use crate::table::{Column, Table};

/// The Parquet schema [`Table::to_parquet`] writes for `table`.
pub(crate) fn write_schema(table: &Table) -> TypePtr {
    let fields = table.columns().iter().map(write_field).collect();
    let root = Type::group_type_builder("schema")
        .with_fields(fields)
        .build()
        .expect("a group of valid fields");
    Arc::new(root)
}

fn write_field(column: &Column) -> TypePtr {
    let leaf = |name: &str, physical: Physical, logical: Option<LogicalType>| {
        Type::primitive_type_builder(name, physical)
            .with_repetition(Repetition::OPTIONAL)
            .with_logical_type(logical)
            .build()
            .expect("a primitive type without length or precision")
    };
    let name = column.name();
    let field = match column.data_type() {
        DataType::Utf8 => leaf(name, Physical::BYTE_ARRAY, Some(LogicalType::String)),
        DataType::Int64 => leaf(name, Physical::INT64, None),
        DataType::Float64 => leaf(name, Physical::DOUBLE, None),
        DataType::Bool => leaf(name, Physical::BOOLEAN, None),
        DataType::ListFloat64 => {
            let element = leaf("element", Physical::DOUBLE, None);
            let list = Type::group_type_builder("list")
                .with_repetition(Repetition::REPEATED)
                .with_fields(vec![Arc::new(element)])
                .build()
                .expect("a repeated group");
            Type::group_type_builder(name)
                .with_repetition(Repetition::OPTIONAL)
                .with_logical_type(Some(LogicalType::List))
                .with_fields(vec![Arc::new(list)])
                .build()
                .expect("a LIST group")
        }
    };
    Arc::new(field)
}

/// The path of the one leaf column that holds `column`'s values.
pub(crate) fn leaf_path(column: &Column) -> ColumnPath {
    let mut parts = vec![column.name().to_owned()];
    if column.data_type() == DataType::ListFloat64 {
        parts.extend(["list".to_owned(), "element".to_owned()]);
    }
    ColumnPath::new(parts)
}

/// The physical values a leaf holds, and so which reader decodes it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Stored {
    /// BYTE_ARRAY read as UTF-8.
    Bytes,
    /// INT32, signed.
    I32,
    /// INT32 annotated unsigned (UINT8/16/32).
    U32,
    Int64,
    Float,
    Double,
    Bool,
}

/// A top-level column of a file, as this crate reads it.
#[derive(Debug, Clone)]
pub(crate) struct Field {
    pub name: String,
    pub data_type: DataType,
    pub stored: Stored,
    /// Definition level of a present value (0 when nothing is optional).
    pub max_def: i16,
    /// Lists only: a level below this is a null row…
    pub list_def: i16,
    /// …below this an empty list; from here to `max_def - 1` a null element.
    pub elem_def: i16,
}

fn unsupported(name: &str, what: impl std::fmt::Display) -> TableError {
    TableError::Unsupported(format!("column {name:?}: {what}"))
}

/// Whether a node adds a definition level.
fn optional(t: &Type) -> bool {
    t.get_basic_info().has_repetition() && t.get_basic_info().repetition() == Repetition::OPTIONAL
}

fn repeated(t: &Type) -> bool {
    t.get_basic_info().has_repetition() && t.get_basic_info().repetition() == Repetition::REPEATED
}

/// Maps one top-level field of a file's schema onto a [`DataType`], or says
/// why it cannot.
pub(crate) fn read_field(root: &Type) -> Result<Field, TableError> {
    let name = root.name();
    if root.is_primitive() {
        if repeated(root) {
            // A bare `repeated double x`: a list that is never null and
            // whose elements never are.
            return list_field(name, root, 0, 1, 1);
        }
        let (data_type, stored) = scalar(name, root)?;
        return Ok(Field {
            name: name.to_owned(),
            data_type,
            stored,
            max_def: i16::from(optional(root)),
            list_def: 0,
            elem_def: 0,
        });
    }
    let info = root.get_basic_info();
    let is_list = matches!(info.logical_type_ref(), Some(LogicalType::List))
        || info.converted_type() == ConvertedType::LIST;
    let nested = || unsupported(name, "a nested type other than a list of doubles");
    let [child] = root.get_fields() else {
        return Err(nested());
    };
    if !is_list || repeated(root) || !repeated(child) {
        return Err(nested());
    }
    let list_def = i16::from(optional(root));
    let elem_def = list_def + 1;
    if child.is_primitive() {
        // Two-level legacy form: the repeated node is the element.
        return list_field(name, child, list_def, elem_def, elem_def);
    }
    // Three-level form, unless the repeated group is itself the element (a
    // one-field struct), which the spec's compatibility rules mark by these
    // names.
    let [element] = child.get_fields() else {
        return Err(nested());
    };
    if child.name() == "array" || child.name() == format!("{name}_tuple") || !element.is_primitive()
    {
        return Err(nested());
    }
    if repeated(element) {
        return Err(nested());
    }
    let max_def = elem_def + i16::from(optional(element));
    list_field(name, element, list_def, elem_def, max_def)
}

/// A list column whose elements are `element`, with the levels that mark
/// a null row, an empty list and a present element.
fn list_field(
    name: &str,
    element: &Type,
    list_def: i16,
    elem_def: i16,
    max_def: i16,
) -> Result<Field, TableError> {
    let stored = match scalar(name, element)? {
        (DataType::Float64, stored) => stored,
        (other, _) => {
            return Err(unsupported(
                name,
                format_args!("a list of {other} (only lists of doubles are read)"),
            ))
        }
    };
    Ok(Field {
        name: name.to_owned(),
        data_type: DataType::ListFloat64,
        stored,
        max_def,
        list_def,
        elem_def,
    })
}

/// The [`DataType`] of a primitive node, from its physical type and
/// annotations.
fn scalar(name: &str, t: &Type) -> Result<(DataType, Stored), TableError> {
    let info = t.get_basic_info();
    let logical = info.logical_type_ref();
    let converted = info.converted_type();
    let bad = || {
        let annotation = match logical {
            Some(l) => format!("{l:?}"),
            None => format!("{converted}"),
        };
        unsupported(
            name,
            format_args!("{} annotated {annotation}", t.get_physical_type()),
        )
    };
    let plain = logical.is_none() && converted == ConvertedType::NONE;
    Ok(match t.get_physical_type() {
        Physical::BYTE_ARRAY => {
            let text = matches!(
                logical,
                None | Some(LogicalType::String | LogicalType::Enum | LogicalType::Json)
            ) && matches!(
                converted,
                ConvertedType::NONE
                    | ConvertedType::UTF8
                    | ConvertedType::ENUM
                    | ConvertedType::JSON
            );
            if !text {
                return Err(bad());
            }
            (DataType::Utf8, Stored::Bytes)
        }
        Physical::INT64 => {
            let signed = match logical {
                None => matches!(converted, ConvertedType::NONE | ConvertedType::INT_64),
                Some(LogicalType::Integer(i)) => i.is_signed,
                Some(_) => false,
            };
            if !signed {
                return Err(bad());
            }
            (DataType::Int64, Stored::Int64)
        }
        Physical::INT32 => {
            let stored = match (logical, converted) {
                (None, ConvertedType::NONE | ConvertedType::INT_8)
                | (None, ConvertedType::INT_16 | ConvertedType::INT_32) => Stored::I32,
                (None, ConvertedType::UINT_8 | ConvertedType::UINT_16)
                | (None, ConvertedType::UINT_32) => Stored::U32,
                (Some(LogicalType::Integer(i)), _) if i.is_signed => Stored::I32,
                (Some(LogicalType::Integer(_)), _) => Stored::U32,
                _ => return Err(bad()),
            };
            (DataType::Int64, stored)
        }
        Physical::DOUBLE if plain => (DataType::Float64, Stored::Double),
        Physical::FLOAT if plain => (DataType::Float64, Stored::Float),
        Physical::BOOLEAN if plain => (DataType::Bool, Stored::Bool),
        Physical::DOUBLE | Physical::FLOAT | Physical::BOOLEAN => return Err(bad()),
        other => return Err(unsupported(name, format_args!("physical type {other}"))),
    })
}
