//! Table → Parquet bytes, the way `DataFrame.to_parquet` writes them.
//!
//! pandas' defaults (through pyarrow) are what MIA's files and MIA's
//! readers are used to, so the writer copies them where they show: snappy
//! compression, v1 data pages, dictionary pages, row groups of up to 1 Mi
//! rows, statistics. The schema is the one pyarrow writes for such a
//! DataFrame (see `schema`), so pandas reads every column with the dtype
//! it would give its own file.
//!
//! One difference: pyarrow dictionary-encodes every column and falls back
//! to PLAIN only when the dictionary outgrows 1 MiB. Here each column is
//! dictionary-encoded only when its distinct values make that smaller
//! than PLAIN ([`dictionary_pays`]): ids, URLs and coordinates are nearly
//! all distinct, and a dictionary of them only adds the indices.
//! Readers see no difference either way.

use std::sync::Arc;

use bytes::Bytes;
use parquet::basic::Compression;
use parquet::data_type::{BoolType, ByteArray, ByteArrayType, DoubleType, Int64Type};
use parquet::errors::ParquetError;
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use parquet::file::writer::{SerializedColumnWriter, SerializedFileWriter};

use crate::schema;
use crate::table::{Column, ColumnData, Table};

/// What the writer puts in `created_by`, in the
/// `<application> version <version>` form readers parse.
const CREATED_BY: &str = concat!("mapit-table version ", env!("CARGO_PKG_VERSION"));

/// Rows per row group: pyarrow's default.
const ROW_GROUP_ROWS: usize = 1 << 20;

impl Table {
    /// Encodes the table as a Parquet file: snappy-compressed, dictionary
    /// pages where they pay, pandas' schema shapes.
    ///
    /// Never fails: [`Table::new`] already rejected everything that would
    /// not fit the format.
    pub fn to_parquet(&self) -> Vec<u8> {
        write(self, ROW_GROUP_ROWS).expect("a validated table always encodes")
    }

    /// [`Table::to_parquet`] with row groups of at most `rows` rows (at
    /// least 1), for tests and for readers that want smaller groups.
    pub fn to_parquet_with_row_groups(&self, rows: usize) -> Vec<u8> {
        write(self, rows.max(1)).expect("a validated table always encodes")
    }
}

fn properties(table: &Table) -> WriterProperties {
    let metadata = (!table.metadata().is_empty()).then(|| {
        table
            .metadata()
            .iter()
            .map(|(k, v)| KeyValue::new(k.clone(), v.clone()))
            .collect()
    });
    let mut props = WriterProperties::builder()
        .set_compression(Compression::SNAPPY)
        .set_created_by(CREATED_BY.to_owned())
        .set_key_value_metadata(metadata)
        .set_max_row_group_row_count(Some(ROW_GROUP_ROWS));
    for column in table.columns() {
        props = props.set_column_dictionary_enabled(
            schema::leaf_path(column),
            dictionary_pays(column.data()),
        );
    }
    props.build()
}

fn write(table: &Table, group_rows: usize) -> Result<Vec<u8>, ParquetError> {
    // Room for the uncompressed values up front: growing a buffer of
    // megabytes step by step costs more than the encoding.
    let mut file = SerializedFileWriter::new(
        Vec::with_capacity(plain_size(table) + 4096),
        schema::write_schema(table),
        Arc::new(properties(table)),
    )?;
    // An empty table still gets one (empty) row group, as pyarrow writes it.
    let mut start = 0;
    loop {
        let end = (start + group_rows).min(table.num_rows());
        let mut group = file.next_row_group()?;
        for column in table.columns() {
            let mut writer = group
                .next_column()?
                .ok_or_else(|| ParquetError::General("fewer leaves than columns".into()))?;
            write_column(&mut writer, column, start..end)?;
            writer.close()?;
        }
        group.close()?;
        start = end;
        if start >= table.num_rows() {
            break;
        }
    }
    file.into_inner()
}

/// About the size of the table's values encoded PLAIN.
fn plain_size(table: &Table) -> usize {
    let column = |c: &Column| match c.data() {
        ColumnData::Utf8(v) => v.iter().flatten().map(|s| 4 + s.len()).sum(),
        ColumnData::Int64(v) => 8 * v.len(),
        ColumnData::Float64(v) => 8 * v.len(),
        ColumnData::Bool(v) => v.len() / 8,
        ColumnData::ListFloat64(v) => v.iter().flatten().map(|l| 8 * l.len()).sum(),
    };
    table.columns().iter().map(column).sum()
}

/// Definition levels of a top-level optional column, and its present
/// values.
fn levels<T, U>(values: &[Option<T>], mut map: impl FnMut(&T) -> U) -> (Vec<i16>, Vec<U>) {
    let mut def = Vec::with_capacity(values.len());
    let mut present = Vec::with_capacity(values.len());
    for v in values {
        def.push(i16::from(v.is_some()));
        if let Some(v) = v {
            present.push(map(v));
        }
    }
    (def, present)
}

fn write_column(
    writer: &mut SerializedColumnWriter<'_>,
    column: &Column,
    rows: std::ops::Range<usize>,
) -> Result<(), ParquetError> {
    match column.data() {
        ColumnData::Utf8(v) => {
            let v = &v[rows];
            // One buffer for all strings of the group, shared by the values,
            // instead of one allocation per string.
            let mut buf = Vec::with_capacity(v.iter().flatten().map(String::len).sum());
            let (def, ranges) = levels(v, |s| {
                let start = buf.len();
                buf.extend_from_slice(s.as_bytes());
                start..buf.len()
            });
            let buf = Bytes::from(buf);
            let values: Vec<ByteArray> = ranges
                .into_iter()
                .map(|r| ByteArray::from(buf.slice(r)))
                .collect();
            writer
                .typed::<ByteArrayType>()
                .write_batch(&values, Some(&def), None)?;
        }
        ColumnData::Int64(v) => {
            let (def, values) = levels(&v[rows], |&x| x);
            writer
                .typed::<Int64Type>()
                .write_batch(&values, Some(&def), None)?;
        }
        ColumnData::Float64(v) => {
            let (def, values) = levels(&v[rows], |&x| x);
            writer
                .typed::<DoubleType>()
                .write_batch(&values, Some(&def), None)?;
        }
        ColumnData::Bool(v) => {
            let (def, values) = levels(&v[rows], |&x| x);
            writer
                .typed::<BoolType>()
                .write_batch(&values, Some(&def), None)?;
        }
        ColumnData::ListFloat64(v) => {
            let v = &v[rows];
            let (mut def, mut rep, mut values) = (
                Vec::with_capacity(v.len()),
                Vec::with_capacity(v.len()),
                Vec::new(),
            );
            // The levels of the three-level list (see `schema`).
            for row in v {
                match row.as_deref() {
                    None => {
                        def.push(0);
                        rep.push(0);
                    }
                    Some([]) => {
                        def.push(1);
                        rep.push(0);
                    }
                    Some(list) => {
                        for (i, elem) in list.iter().enumerate() {
                            rep.push(i16::from(i > 0));
                            def.push(if elem.is_some() { 3 } else { 2 });
                            values.extend(elem);
                        }
                    }
                }
            }
            writer
                .typed::<DoubleType>()
                .write_batch(&values, Some(&def), Some(&rep))?;
        }
    }
    Ok(())
}

/// Whether dictionary encoding makes this column smaller than PLAIN
/// values: the dictionary holds every distinct value once, then each value
/// costs an index of `log2(distinct)` bits instead of its own bytes.
/// Compression comes after either and does not change the comparison much.
///
/// Judged on the first [`DICTIONARY_SAMPLE`] values, which bounds the cost
/// of hashing long unique strings (URLs); a prefix can only see fewer
/// repeats than the whole column, so a column it calls repetitive is.
fn dictionary_pays(data: &ColumnData) -> bool {
    // (values, distinct values, PLAIN bytes of all, PLAIN bytes of distinct)
    let (n, distinct, plain, dict) = match data {
        ColumnData::Utf8(v) => {
            let mut sample: Vec<&str> = v
                .iter()
                .flatten()
                .take(DICTIONARY_SAMPLE)
                .map(String::as_str)
                .collect();
            let n = sample.len();
            let plain = sample.iter().map(|s| 4 + s.len()).sum();
            // Sorting a few thousand values is cheaper than hashing them.
            sample.sort_unstable();
            sample.dedup();
            let dict = sample.iter().map(|s| 4 + s.len()).sum();
            (n, sample.len(), plain, dict)
        }
        ColumnData::Int64(v) => fixed(v.iter().flatten().map(|&x| x as u64)),
        ColumnData::Float64(v) => fixed(v.iter().flatten().map(|x| x.to_bits())),
        ColumnData::ListFloat64(v) => {
            fixed(v.iter().flatten().flatten().flatten().map(|x| x.to_bits()))
        }
        // Bit-packed already: one bit a value.
        ColumnData::Bool(_) => return false,
    };
    let index_bits = usize::BITS - distinct.saturating_sub(1).leading_zeros();
    n > 0 && dict + (n * index_bits as usize).div_ceil(8) < plain
}

/// How many values [`dictionary_pays`] looks at.
const DICTIONARY_SAMPLE: usize = 1024;

/// [`dictionary_pays`]' counts for 8-byte values.
fn fixed(values: impl Iterator<Item = u64>) -> (usize, usize, usize, usize) {
    let mut sample: Vec<u64> = values.take(DICTIONARY_SAMPLE).collect();
    let n = sample.len();
    sample.sort_unstable();
    sample.dedup();
    (n, sample.len(), 8 * n, 8 * sample.len())
}
