//! Numbers from `parquet.thrift`: enum values and struct field ids.
//!
//! The writer and the reader must agree with every other Parquet
//! implementation on these, and a wrong id fails silently (the field is just
//! "unknown" to the other side), so they live in one place, named after the
//! Thrift definitions, instead of as literals in the code.

/// `enum Type`: physical types.
pub(crate) mod physical {
    pub const BOOLEAN: i64 = 0;
    pub const INT32: i64 = 1;
    pub const INT64: i64 = 2;
    pub const DOUBLE: i64 = 5;
    pub const BYTE_ARRAY: i64 = 6;
}

/// `enum ConvertedType`: the legacy annotations, still written next to the
/// logical types because older readers only look at these.
pub(crate) mod converted {
    pub const UTF8: i64 = 0;
    pub const LIST: i64 = 3;
    pub const INT_64: i64 = 18;
}

/// `union LogicalType`: field ids of the variants we use.
pub(crate) mod logical {
    pub const STRING: i16 = 1;
    pub const LIST: i16 = 3;
    pub const INTEGER: i16 = 10;
}

/// `enum FieldRepetitionType`.
pub(crate) mod repetition {
    pub const REQUIRED: i64 = 0;
    pub const OPTIONAL: i64 = 1;
    pub const REPEATED: i64 = 2;
}

/// `enum Encoding`.
pub(crate) mod encoding {
    pub const PLAIN: i64 = 0;
    pub const RLE: i64 = 3;
}

/// `enum CompressionCodec`.
pub(crate) const UNCOMPRESSED: i64 = 0;

/// `enum PageType`.
pub(crate) mod page_type {
    pub const DATA_PAGE: i64 = 0;
    pub const DICTIONARY_PAGE: i64 = 2;
    pub const DATA_PAGE_V2: i64 = 3;
}

/// `struct FileMetaData`.
pub(crate) mod file_meta {
    pub const VERSION: i16 = 1;
    pub const SCHEMA: i16 = 2;
    pub const NUM_ROWS: i16 = 3;
    pub const ROW_GROUPS: i16 = 4;
    pub const KEY_VALUE_METADATA: i16 = 5;
    pub const CREATED_BY: i16 = 6;
}

/// `struct KeyValue`.
pub(crate) mod key_value {
    pub const KEY: i16 = 1;
    pub const VALUE: i16 = 2;
}

/// `struct SchemaElement`.
pub(crate) mod schema {
    pub const TYPE: i16 = 1;
    pub const REPETITION_TYPE: i16 = 3;
    pub const NAME: i16 = 4;
    pub const NUM_CHILDREN: i16 = 5;
    pub const CONVERTED_TYPE: i16 = 6;
    pub const LOGICAL_TYPE: i16 = 10;
}

/// `struct IntType` (inside `LogicalType::INTEGER`).
pub(crate) mod int_type {
    pub const BIT_WIDTH: i16 = 1;
    pub const IS_SIGNED: i16 = 2;
}

/// `struct RowGroup`.
pub(crate) mod row_group {
    pub const COLUMNS: i16 = 1;
    pub const TOTAL_BYTE_SIZE: i16 = 2;
    pub const NUM_ROWS: i16 = 3;
    pub const FILE_OFFSET: i16 = 5;
    pub const TOTAL_COMPRESSED_SIZE: i16 = 6;
}

/// `struct ColumnChunk`.
pub(crate) mod column_chunk {
    pub const FILE_PATH: i16 = 1;
    pub const FILE_OFFSET: i16 = 2;
    pub const META_DATA: i16 = 3;
}

/// `struct ColumnMetaData`.
pub(crate) mod column_meta {
    pub const TYPE: i16 = 1;
    pub const ENCODINGS: i16 = 2;
    pub const PATH_IN_SCHEMA: i16 = 3;
    pub const CODEC: i16 = 4;
    pub const NUM_VALUES: i16 = 5;
    pub const TOTAL_UNCOMPRESSED_SIZE: i16 = 6;
    pub const TOTAL_COMPRESSED_SIZE: i16 = 7;
    pub const DATA_PAGE_OFFSET: i16 = 9;
    pub const DICTIONARY_PAGE_OFFSET: i16 = 11;
}

/// `struct PageHeader`.
pub(crate) mod page_header {
    pub const TYPE: i16 = 1;
    pub const UNCOMPRESSED_PAGE_SIZE: i16 = 2;
    pub const COMPRESSED_PAGE_SIZE: i16 = 3;
    pub const DATA_PAGE_HEADER: i16 = 5;
    pub const DATA_PAGE_HEADER_V2: i16 = 8;
}

/// `struct DataPageHeader`.
pub(crate) mod data_page {
    pub const NUM_VALUES: i16 = 1;
    pub const ENCODING: i16 = 2;
    pub const DEFINITION_LEVEL_ENCODING: i16 = 3;
    pub const REPETITION_LEVEL_ENCODING: i16 = 4;
}

/// `struct DataPageHeaderV2`.
pub(crate) mod data_page_v2 {
    pub const NUM_VALUES: i16 = 1;
    pub const ENCODING: i16 = 4;
    pub const DEFINITION_LEVELS_BYTE_LENGTH: i16 = 5;
    pub const REPETITION_LEVELS_BYTE_LENGTH: i16 = 6;
    pub const IS_COMPRESSED: i16 = 7;
}

/// The 4-byte magic at both ends of a file.
pub(crate) const MAGIC: &[u8; 4] = b"PAR1";
