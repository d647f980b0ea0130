//! Parquet bytes → Table, through the `parquet` crate's column readers.
//!
//! The files come from mapit itself (a run resuming from its checkpoints)
//! and from MIA's pandas code, polars or pyarrow: any codec built in
//! (snappy, zstd, gzip, none), dictionary or PLAIN pages, v1 or v2 data
//! pages, any number of row groups and pages. `parquet` decodes pages and
//! levels; this module maps each top-level field onto a [`DataType`]
//! (`schema::read_field`) and turns its definition and repetition levels
//! back into `Option`s and lists.
//!
//! A caller that needs a few columns names them
//! ([`Table::from_parquet_columns`]): the others are neither decoded nor
//! checked, so a file with extra columns of types outside [`DataType`]
//! still yields the ones asked for.
//!
//! Nothing here panics on damaged bytes: they become
//! [`TableError::Truncated`] or [`TableError::Corrupt`]. Memory use is
//! bounded by the counts the file declares.

use bytes::Bytes;
use parquet::basic::Compression;
use parquet::column::reader::{ColumnReader, ColumnReaderImpl};
use parquet::data_type::{ByteArray, DataType as ParquetType};
use parquet::errors::ParquetError;
use parquet::file::reader::{FileReader, SerializedFileReader};

use crate::data_type::DataType;
use crate::error::TableError;
use crate::schema::{self, Field, Stored};
use crate::table::{Column, ColumnData, Table};

/// Records decoded per call: bounds the level and value buffers a single
/// step allocates, whatever a page header claims.
const BATCH: usize = 1 << 16;

impl Table {
    /// Decodes a Parquet file, every column.
    ///
    /// Fails with [`TableError::Unsupported`] if any column's type does not
    /// map onto [`DataType`]; use [`Table::from_parquet_columns`] to read
    /// the others anyway. Never panics on malformed input.
    pub fn from_parquet(bytes: &[u8]) -> Result<Table, TableError> {
        guarded(|| read(bytes, None))
    }

    /// Decodes only the named columns, in the order named; names the file
    /// lacks are skipped (the table's accessors then say
    /// [`TableError::NoSuchColumn`]), repeated names read once. Columns not
    /// named are not decoded, so their types do not matter.
    ///
    /// A table of no columns has no rows: for the row count alone use
    /// [`Table::parquet_num_rows`].
    pub fn from_parquet_columns(bytes: &[u8], names: &[&str]) -> Result<Table, TableError> {
        guarded(|| read(bytes, Some(names)))
    }

    /// The number of rows a Parquet file declares, from its footer alone.
    pub fn parquet_num_rows(bytes: &[u8]) -> Result<usize, TableError> {
        guarded(|| {
            let reader = open(bytes)?;
            let n = reader.metadata().file_metadata().num_rows();
            usize::try_from(n).map_err(|_| corrupt(format!("the footer says {n} rows")))
        })
    }
}

/// Runs a read, turning a panic inside the `parquet` crate into
/// [`TableError::Corrupt`].
///
/// `parquet` checks most of what it decodes, but still asserts on some
/// inconsistent footers and pages (negative offsets, dictionary-encoded
/// pages without a dictionary); `check_chunk` catches the first kind
/// before `parquet` sees it, and this is the net for the rest, so a
/// damaged file is an error for the caller and never a crash.
fn guarded<T>(read: impl FnOnce() -> Result<T, TableError>) -> Result<T, TableError> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(read)).unwrap_or_else(|panic| {
        let why = panic
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| panic.downcast_ref::<&str>().copied())
            .unwrap_or("no message");
        Err(corrupt(format!("the Parquet decoder gave up: {why}")))
    })
}

fn corrupt(msg: impl Into<String>) -> TableError {
    TableError::Corrupt(msg.into())
}

/// Checks the magic at both ends (for errors clearer than the footer
/// parser's), then parses the footer.
fn open(bytes: &[u8]) -> Result<SerializedFileReader<Bytes>, TableError> {
    const MAGIC: &[u8] = b"PAR1";
    if bytes.len() < MAGIC.len() {
        return Err(if MAGIC.starts_with(bytes) {
            TableError::Truncated("file shorter than its magic".into())
        } else {
            TableError::BadMagic
        });
    }
    if &bytes[..4] != MAGIC {
        return Err(TableError::BadMagic);
    }
    if bytes.len() < 12 {
        return Err(TableError::Truncated("no room for a footer".into()));
    }
    match &bytes[bytes.len() - 4..] {
        b"PAR1" => {}
        b"PARE" => return Err(TableError::Unsupported("encrypted footer".into())),
        _ => {
            return Err(TableError::Truncated(
                "no PAR1 at the end (file cut short?)".into(),
            ))
        }
    }
    SerializedFileReader::new(Bytes::copy_from_slice(bytes)).map_err(TableError::from_parquet)
}

fn read(bytes: &[u8], names: Option<&[&str]>) -> Result<Table, TableError> {
    let reader = open(bytes)?;
    let meta = reader.metadata();
    let file_meta = meta.file_metadata();
    let descr = file_meta.schema_descr();
    let roots = descr.root_schema().get_fields();

    // The leaf (column chunk index) of each top-level field, and how many
    // leaves it has (more than one: a struct).
    let mut leaves: Vec<(Option<usize>, usize)> = vec![(None, 0); roots.len()];
    for leaf in 0..descr.num_columns() {
        let (first, count) = &mut leaves[descr.get_column_root_idx(leaf)];
        first.get_or_insert(leaf);
        *count += 1;
    }

    let selected: Vec<usize> = match names {
        None => (0..roots.len()).collect(),
        Some(names) => {
            let mut picked: Vec<usize> = Vec::with_capacity(names.len());
            for name in names {
                if let Some(i) = roots.iter().position(|r| r.name() == *name) {
                    if !picked.contains(&i) {
                        picked.push(i);
                    }
                }
            }
            picked
        }
    };

    let mut fields = Vec::with_capacity(selected.len());
    for &i in &selected {
        let field = schema::read_field(&roots[i])?;
        let (Some(leaf), 1) = leaves[i] else {
            return Err(TableError::Unsupported(format!(
                "column {:?}: not a single leaf",
                field.name
            )));
        };
        let d = descr.column(leaf);
        let max_rep = i16::from(field.data_type == DataType::ListFloat64);
        if d.max_def_level() != field.max_def || d.max_rep_level() != max_rep {
            return Err(corrupt(format!(
                "column {:?}: levels do not match its schema",
                field.name
            )));
        }
        let data = empty(field.data_type);
        fields.push((field, leaf, data));
    }

    let mut rows_seen = 0usize;
    for g in 0..reader.num_row_groups() {
        let group = reader.get_row_group(g).map_err(TableError::from_parquet)?;
        let n = group.metadata().num_rows();
        let group_rows =
            usize::try_from(n).map_err(|_| corrupt(format!("row group {g} has {n} rows")))?;
        if group.metadata().num_columns() != descr.num_columns() {
            return Err(corrupt(format!(
                "row group {g} has {} column chunks, the schema {} columns",
                group.metadata().num_columns(),
                descr.num_columns()
            )));
        }
        for (field, leaf, data) in &mut fields {
            check_chunk(group.metadata().column(*leaf), bytes.len(), &field.name)?;
            let column = group
                .get_column_reader(*leaf)
                .map_err(TableError::from_parquet)?;
            let added = decode(field, column, group_rows, data)?;
            if added != group_rows {
                return Err(corrupt(format!(
                    "column {:?} has {added} rows in row group {g} of {group_rows}",
                    field.name
                )));
            }
        }
        rows_seen = rows_seen
            .checked_add(group_rows)
            .ok_or_else(|| corrupt("row count overflows"))?;
    }
    let declared = file_meta.num_rows();
    if i64::try_from(rows_seen).ok() != Some(declared) {
        return Err(corrupt(format!(
            "row groups hold {rows_seen} rows, the footer says {declared}"
        )));
    }

    let columns = fields
        .into_iter()
        .map(|(field, _, data)| Column::new(field.name, data))
        .collect();
    let mut table = Table::new(columns)?;
    if let Some(kvs) = file_meta.key_value_metadata() {
        table.set_metadata(
            kvs.iter()
                .map(|kv| (kv.key.clone(), kv.value.clone().unwrap_or_default()))
                .collect(),
        );
    }
    Ok(table)
}

fn empty(data_type: DataType) -> ColumnData {
    match data_type {
        DataType::Utf8 => ColumnData::Utf8(Vec::new()),
        DataType::Int64 => ColumnData::Int64(Vec::new()),
        DataType::Float64 => ColumnData::Float64(Vec::new()),
        DataType::Bool => ColumnData::Bool(Vec::new()),
        DataType::ListFloat64 => ColumnData::ListFloat64(Vec::new()),
    }
}

/// Checks that a column chunk lies inside the file, which `parquet`
/// asserts instead of checking, and that its codec is one built in.
fn check_chunk(
    chunk: &parquet::file::metadata::ColumnChunkMetaData,
    file_len: usize,
    name: &str,
) -> Result<(), TableError> {
    let start = chunk
        .dictionary_page_offset()
        .unwrap_or(chunk.data_page_offset());
    let len = chunk.compressed_size();
    let inside = u64::try_from(start)
        .ok()
        .zip(u64::try_from(len).ok())
        .and_then(|(s, l)| s.checked_add(l))
        .is_some_and(|end| end <= file_len as u64);
    if !inside {
        return Err(corrupt(format!(
            "column {name:?}: chunk at {start} of {len} bytes lies outside the file"
        )));
    }
    match chunk.compression() {
        Compression::UNCOMPRESSED | Compression::SNAPPY | Compression::GZIP(_) => Ok(()),
        Compression::ZSTD(_) => Ok(()),
        other => {
            // `BROTLI(BrotliLevel(1))` → `BROTLI`: the level is the writer's.
            let codec = other.to_string();
            let codec = codec.split('(').next().unwrap_or_default();
            Err(TableError::Unsupported(format!(
                "column {name:?}: {codec} compression (mapit reads snappy, zstd, gzip or none)"
            )))
        }
    }
}

/// The levels and present values of one column chunk of `rows` rows (or
/// fewer, if the chunk is short; the caller checks).
struct Leaf<V> {
    values: Vec<V>,
    def: Vec<i16>,
    rep: Vec<i16>,
}

fn read_leaf<T: ParquetType>(
    mut reader: ColumnReaderImpl<T>,
    rows: usize,
) -> Result<Leaf<T::T>, ParquetError> {
    let mut leaf = Leaf {
        values: Vec::new(),
        def: Vec::new(),
        rep: Vec::new(),
    };
    let mut done = 0;
    while done < rows {
        let (records, _, _) = reader.read_records(
            (rows - done).min(BATCH),
            Some(&mut leaf.def),
            Some(&mut leaf.rep),
            &mut leaf.values,
        )?;
        if records == 0 {
            break;
        }
        done += records;
    }
    // A chunk holding more rows than its row group is as broken as one
    // holding fewer.
    if done == rows {
        let mut scratch = Leaf {
            values: Vec::new(),
            def: Vec::new(),
            rep: Vec::new(),
        };
        let (extra, _, _) = reader.read_records(
            1,
            Some(&mut scratch.def),
            Some(&mut scratch.rep),
            &mut scratch.values,
        )?;
        if extra > 0 {
            return Err(ParquetError::General(format!(
                "column chunk holds more than the row group's {rows} rows"
            )));
        }
    }
    Ok(leaf)
}

/// Decodes one column chunk and appends its rows to `out`; returns how
/// many it appended.
fn decode(
    field: &Field,
    column: ColumnReader,
    rows: usize,
    out: &mut ColumnData,
) -> Result<usize, TableError> {
    let name = &field.name;
    let pq = TableError::from_parquet;
    let before = out.len();
    let utf8 = |b: ByteArray| -> Result<String, TableError> {
        String::from_utf8(b.data().to_vec()).map_err(|_| TableError::InvalidUtf8(name.clone()))
    };
    match (field.stored, column, &mut *out) {
        (Stored::Bytes, ColumnReader::ByteArrayColumnReader(r), ColumnData::Utf8(out)) => {
            scalars(field, read_leaf(r, rows).map_err(pq)?, out, utf8)?
        }
        (Stored::I32, ColumnReader::Int32ColumnReader(r), ColumnData::Int64(out)) => {
            scalars(field, read_leaf(r, rows).map_err(pq)?, out, |x| {
                Ok(i64::from(x))
            })?
        }
        (Stored::U32, ColumnReader::Int32ColumnReader(r), ColumnData::Int64(out)) => {
            // Unsigned values are stored in the INT32's bits.
            scalars(field, read_leaf(r, rows).map_err(pq)?, out, |x| {
                Ok(i64::from(x as u32))
            })?
        }
        (Stored::Int64, ColumnReader::Int64ColumnReader(r), ColumnData::Int64(out)) => {
            scalars(field, read_leaf(r, rows).map_err(pq)?, out, Ok)?
        }
        (Stored::Double, ColumnReader::DoubleColumnReader(r), ColumnData::Float64(out)) => {
            scalars(field, read_leaf(r, rows).map_err(pq)?, out, Ok)?
        }
        (Stored::Float, ColumnReader::FloatColumnReader(r), ColumnData::Float64(out)) => {
            scalars(field, read_leaf(r, rows).map_err(pq)?, out, |x| {
                Ok(f64::from(x))
            })?
        }
        (Stored::Bool, ColumnReader::BoolColumnReader(r), ColumnData::Bool(out)) => {
            scalars(field, read_leaf(r, rows).map_err(pq)?, out, Ok)?
        }
        (Stored::Double, ColumnReader::DoubleColumnReader(r), ColumnData::ListFloat64(out)) => {
            lists(field, read_leaf(r, rows).map_err(pq)?, out, |x| x)?
        }
        (Stored::Float, ColumnReader::FloatColumnReader(r), ColumnData::ListFloat64(out)) => {
            lists(field, read_leaf(r, rows).map_err(pq)?, out, f64::from)?
        }
        _ => {
            return Err(corrupt(format!(
                "column {name:?}: its chunk's type differs from its schema"
            )))
        }
    }
    Ok(out.len() - before)
}

/// Appends the rows of a top-level column: a definition level below
/// `max_def` is a null, and a required column has no levels at all.
fn scalars<V, U>(
    field: &Field,
    leaf: Leaf<V>,
    out: &mut Vec<Option<U>>,
    mut convert: impl FnMut(V) -> Result<U, TableError>,
) -> Result<(), TableError> {
    let mut values = leaf.values.into_iter();
    if field.max_def == 0 {
        out.reserve(values.len());
        for v in values {
            out.push(Some(convert(v)?));
        }
        return Ok(());
    }
    out.reserve(leaf.def.len());
    for d in leaf.def {
        out.push(if d == field.max_def {
            let v = values.next().ok_or_else(|| short(field))?;
            Some(convert(v)?)
        } else {
            None
        });
    }
    Ok(())
}

/// Appends the rows of a list column: a repetition level of 0 starts a
/// row, and the definition level says how far down the row is defined
/// (null row, empty list, null element, value; see `schema`).
fn lists<V>(
    field: &Field,
    leaf: Leaf<V>,
    out: &mut Vec<Option<Vec<Option<f64>>>>,
    convert: impl Fn(V) -> f64,
) -> Result<(), TableError> {
    if leaf.rep.len() != leaf.def.len() {
        return Err(corrupt(format!(
            "column {:?}: {} repetition levels for {} definition levels",
            field.name,
            leaf.rep.len(),
            leaf.def.len()
        )));
    }
    let start = out.len();
    let mut values = leaf.values.into_iter();
    for (d, r) in leaf.def.into_iter().zip(leaf.rep) {
        if r == 0 {
            if d < field.list_def {
                out.push(None);
                continue;
            }
            out.push(Some(Vec::new()));
            if d < field.elem_def {
                continue;
            }
        } else if d < field.elem_def {
            return Err(corrupt(format!(
                "column {:?}: a continued list with no element",
                field.name
            )));
        }
        let Some(Some(list)) = out[start..].last_mut() else {
            return Err(corrupt(format!(
                "column {:?}: a list continues a null row or none",
                field.name
            )));
        };
        list.push(if d >= field.max_def {
            Some(convert(values.next().ok_or_else(|| short(field))?))
        } else {
            None
        });
    }
    Ok(())
}

fn short(field: &Field) -> TableError {
    corrupt(format!(
        "column {:?}: fewer values than its levels announce",
        field.name
    ))
}
