//! Table → Parquet bytes.
//!
//! The output is the simplest file every Parquet reader must accept: `PAR1`,
//! one row group, per column one column chunk of v1 data pages (PLAIN
//! values, RLE/bit-packed levels, no compression, no dictionary, no
//! statistics), then the Thrift compact `FileMetaData`, its length and
//! `PAR1` again. Skipping compression and dictionaries costs file size
//! (MIA's datasets are small) but keeps the writer a few hundred lines with
//! no dependencies.
//!
//! Columns are cut into pages of about 1 MiB at row boundaries. One page per
//! chunk would do for the engine's tables, but a page's sizes are `i32`, and
//! bounded pages also let readers stream.
//!
//! Every column is written `OPTIONAL`, as pyarrow does for pandas data, so
//! nulls need no special case. Lists use the three-level structure of the
//! Parquet `LIST` spec, which is also what pyarrow writes:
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
//! list), 2 (null element) or 3 (value), and a repetition level of 0 (first
//! entry of a row) or 1 (further element of the same list).

use crate::format::{self, column_chunk, column_meta, file_meta, page_header, row_group, schema};
use crate::levels;
use crate::table::{Column, ColumnData, DataType, Table};
use crate::thrift::{ty, Encoder};

/// Pages are closed once their values reach this size…
const PAGE_TARGET_BYTES: usize = 1 << 20;

/// …or once they hold this many level entries (all-null columns have no
/// value bytes at all).
const PAGE_MAX_ENTRIES: usize = 1 << 20;

/// What the writer puts in `created_by`, in the
/// `<application> version <version>` form readers parse.
const CREATED_BY: &str = concat!("mapit-table version ", env!("CARGO_PKG_VERSION"));

impl Table {
    /// Encodes the table as a Parquet file.
    ///
    /// Never fails: [`Table::new`] already rejected everything that would
    /// not fit the format.
    pub fn to_parquet(&self) -> Vec<u8> {
        write(self)
    }
}

/// Where one column chunk landed and how big it is; the footer needs it.
struct ChunkInfo {
    offset: usize,
    size: usize,
    num_values: usize,
}

fn write(table: &Table) -> Vec<u8> {
    let mut out = Vec::new();
    out.extend_from_slice(format::MAGIC);
    let chunks: Vec<ChunkInfo> = table
        .columns()
        .iter()
        .map(|c| write_chunk(c, &mut out))
        .collect();
    let footer = file_metadata(table, &chunks);
    out.extend_from_slice(&footer);
    let footer_len = u32::try_from(footer.len()).expect("footer under 4 GiB");
    out.extend_from_slice(&footer_len.to_le_bytes());
    out.extend_from_slice(format::MAGIC);
    out
}

/// Accumulates one data page of one column.
struct Page {
    has_rep: bool,
    def_bits: u8,
    rep: Vec<u8>,
    def: Vec<u8>,
    values: Vec<u8>,
    /// Booleans are bit-packed, so they are collected first and packed when
    /// the page is flushed.
    bools: Vec<bool>,
}

impl Page {
    fn new(has_rep: bool, max_def: u8) -> Page {
        Page {
            has_rep,
            def_bits: levels::bit_width(max_def),
            rep: Vec::new(),
            def: Vec::new(),
            values: Vec::new(),
            bools: Vec::new(),
        }
    }

    fn entries(&self) -> usize {
        self.def.len()
    }

    fn is_full(&self) -> bool {
        self.values.len() + self.bools.len() / 8 >= PAGE_TARGET_BYTES
            || self.entries() >= PAGE_MAX_ENTRIES
    }

    /// Writes the page (header and body) and resets it; returns the number of
    /// level entries it held.
    fn flush(&mut self, out: &mut Vec<u8>) -> usize {
        let mut body = Vec::with_capacity(self.values.len() + self.def.len() / 2 + 16);
        // v1 pages: repetition levels, then definition levels, each with a
        // 4-byte length prefix; absent entirely when their max level is 0.
        if self.has_rep {
            push_levels(&self.rep, 1, &mut body);
        }
        push_levels(&self.def, self.def_bits, &mut body);
        if !self.bools.is_empty() {
            let start = body.len();
            body.resize(start + self.bools.len().div_ceil(8), 0);
            for (i, &b) in self.bools.iter().enumerate() {
                body[start + i / 8] |= (b as u8) << (i % 8);
            }
        }
        body.extend_from_slice(&self.values);

        let entries = self.entries();
        let size = page_i32(body.len());
        let mut h = Encoder::new();
        h.i32_field(page_header::TYPE, format::page_type::DATA_PAGE as i32);
        h.i32_field(page_header::UNCOMPRESSED_PAGE_SIZE, size);
        h.i32_field(page_header::COMPRESSED_PAGE_SIZE, size);
        h.struct_begin(page_header::DATA_PAGE_HEADER);
        {
            use format::data_page::*;
            h.i32_field(NUM_VALUES, page_i32(entries));
            h.i32_field(ENCODING, format::encoding::PLAIN as i32);
            h.i32_field(DEFINITION_LEVEL_ENCODING, format::encoding::RLE as i32);
            h.i32_field(REPETITION_LEVEL_ENCODING, format::encoding::RLE as i32);
        }
        h.struct_end();
        out.extend_from_slice(&h.finish());
        out.extend_from_slice(&body);

        self.rep.clear();
        self.def.clear();
        self.values.clear();
        self.bools.clear();
        entries
    }
}

/// Page sizes and counts are `i32` in the format; the page limits and
/// [`Table::new`]'s row limits keep them far below that.
fn page_i32(n: usize) -> i32 {
    i32::try_from(n).expect("page size bounded by the writer's limits")
}

fn push_levels(levels: &[u8], bit_width: u8, body: &mut Vec<u8>) {
    let len_at = body.len();
    body.extend_from_slice(&[0; 4]);
    levels::encode(levels, bit_width, body);
    let len = (body.len() - len_at - 4) as u32;
    body[len_at..len_at + 4].copy_from_slice(&len.to_le_bytes());
}

/// Writes one column chunk, cutting pages at row boundaries.
struct ChunkWriter<'a> {
    out: &'a mut Vec<u8>,
    page: Page,
    num_values: usize,
    pages: usize,
}

impl ChunkWriter<'_> {
    fn end_row(&mut self) {
        if self.page.is_full() {
            self.flush();
        }
    }

    fn flush(&mut self) {
        self.num_values += self.page.flush(self.out);
        self.pages += 1;
    }

    /// A top-level optional column: definition level 1 = present.
    fn scalars<T>(&mut self, values: &[Option<T>], mut put: impl FnMut(&mut Page, &T)) {
        for value in values {
            match value {
                None => self.page.def.push(0),
                Some(x) => {
                    self.page.def.push(1);
                    put(&mut self.page, x);
                }
            }
            self.end_row();
        }
    }

    fn lists(&mut self, rows: &[Option<Vec<Option<f64>>>]) {
        for row in rows {
            let page = &mut self.page;
            match row {
                None => {
                    page.rep.push(0);
                    page.def.push(0);
                }
                Some(list) if list.is_empty() => {
                    page.rep.push(0);
                    page.def.push(1);
                }
                Some(list) => {
                    for (i, elem) in list.iter().enumerate() {
                        page.rep.push(u8::from(i > 0));
                        match elem {
                            None => page.def.push(2),
                            Some(x) => {
                                page.def.push(3);
                                page.values.extend_from_slice(&x.to_le_bytes());
                            }
                        }
                    }
                }
            }
            self.end_row();
        }
    }
}

fn write_chunk(column: &Column, out: &mut Vec<u8>) -> ChunkInfo {
    let offset = out.len();
    let is_list = column.data_type() == DataType::ListFloat64;
    let mut w = ChunkWriter {
        out,
        page: Page::new(is_list, if is_list { 3 } else { 1 }),
        num_values: 0,
        pages: 0,
    };
    match column.data() {
        ColumnData::Utf8(v) => w.scalars(v, |p, s| {
            p.values.extend_from_slice(&(s.len() as u32).to_le_bytes());
            p.values.extend_from_slice(s.as_bytes());
        }),
        ColumnData::Int64(v) => w.scalars(v, |p, x| p.values.extend_from_slice(&x.to_le_bytes())),
        ColumnData::Float64(v) => w.scalars(v, |p, x| p.values.extend_from_slice(&x.to_le_bytes())),
        ColumnData::Bool(v) => w.scalars(v, |p, b| p.bools.push(*b)),
        ColumnData::ListFloat64(rows) => w.lists(rows),
    }
    // A chunk needs at least one page, even for an empty table.
    if w.page.entries() > 0 || w.pages == 0 {
        w.flush();
    }
    let num_values = w.num_values;
    ChunkInfo {
        offset,
        size: out.len() - offset,
        num_values,
    }
}

fn file_metadata(table: &Table, chunks: &[ChunkInfo]) -> Vec<u8> {
    let mut e = Encoder::new();
    // The format's own advice is to write 1 here for the widest reader
    // compatibility; the layout is the same either way.
    e.i32_field(file_meta::VERSION, 1);

    let n_elements: usize = 1 + table
        .columns()
        .iter()
        .map(|c| {
            if c.data_type() == DataType::ListFloat64 {
                3
            } else {
                1
            }
        })
        .sum::<usize>();
    e.list_begin(file_meta::SCHEMA, ty::STRUCT, n_elements);
    e.elem_struct_begin();
    e.binary_field(schema::NAME, b"schema");
    e.i32_field(schema::NUM_CHILDREN, table.num_columns() as i32);
    e.struct_end();
    for c in table.columns() {
        write_schema(&mut e, c);
    }

    e.i64_field(file_meta::NUM_ROWS, table.num_rows() as i64);

    e.list_begin(file_meta::ROW_GROUPS, ty::STRUCT, 1);
    e.elem_struct_begin();
    e.list_begin(row_group::COLUMNS, ty::STRUCT, chunks.len());
    for (c, info) in table.columns().iter().zip(chunks) {
        write_column_chunk(&mut e, c, info);
    }
    let total: usize = chunks.iter().map(|c| c.size).sum();
    e.i64_field(row_group::TOTAL_BYTE_SIZE, total as i64);
    e.i64_field(row_group::NUM_ROWS, table.num_rows() as i64);
    e.i64_field(
        row_group::FILE_OFFSET,
        chunks.first().map_or(format::MAGIC.len(), |c| c.offset) as i64,
    );
    e.i64_field(row_group::TOTAL_COMPRESSED_SIZE, total as i64);
    e.struct_end();

    if !table.metadata().is_empty() {
        e.list_begin(
            file_meta::KEY_VALUE_METADATA,
            ty::STRUCT,
            table.metadata().len(),
        );
        for (k, v) in table.metadata() {
            e.elem_struct_begin();
            e.binary_field(format::key_value::KEY, k.as_bytes());
            e.binary_field(format::key_value::VALUE, v.as_bytes());
            e.struct_end();
        }
    }
    e.binary_field(file_meta::CREATED_BY, CREATED_BY.as_bytes());
    e.finish()
}

fn write_schema(e: &mut Encoder, c: &Column) {
    use format::{converted, logical, physical, repetition};
    let leaf = |e: &mut Encoder, physical: i64, name: &[u8], annotation: Option<(i64, i16)>| {
        e.elem_struct_begin();
        e.i32_field(schema::TYPE, physical as i32);
        e.i32_field(schema::REPETITION_TYPE, repetition::OPTIONAL as i32);
        e.binary_field(schema::NAME, name);
        if let Some((conv, logical)) = annotation {
            e.i32_field(schema::CONVERTED_TYPE, conv as i32);
            e.struct_begin(schema::LOGICAL_TYPE);
            e.struct_begin(logical);
            e.struct_end();
            e.struct_end();
        }
        e.struct_end();
    };
    let name = c.name().as_bytes();
    match c.data() {
        ColumnData::Utf8(_) => leaf(
            e,
            physical::BYTE_ARRAY,
            name,
            Some((converted::UTF8, logical::STRING)),
        ),
        ColumnData::Int64(_) => leaf(e, physical::INT64, name, None),
        ColumnData::Float64(_) => leaf(e, physical::DOUBLE, name, None),
        ColumnData::Bool(_) => leaf(e, physical::BOOLEAN, name, None),
        ColumnData::ListFloat64(_) => {
            e.elem_struct_begin();
            e.i32_field(schema::REPETITION_TYPE, repetition::OPTIONAL as i32);
            e.binary_field(schema::NAME, name);
            e.i32_field(schema::NUM_CHILDREN, 1);
            e.i32_field(schema::CONVERTED_TYPE, converted::LIST as i32);
            e.struct_begin(schema::LOGICAL_TYPE);
            e.struct_begin(logical::LIST);
            e.struct_end();
            e.struct_end();
            e.struct_end();

            e.elem_struct_begin();
            e.i32_field(schema::REPETITION_TYPE, repetition::REPEATED as i32);
            e.binary_field(schema::NAME, b"list");
            e.i32_field(schema::NUM_CHILDREN, 1);
            e.struct_end();

            leaf(e, physical::DOUBLE, b"element", None);
        }
    }
}

fn write_column_chunk(e: &mut Encoder, c: &Column, info: &ChunkInfo) {
    use format::physical;
    let (physical, path): (i64, Vec<&[u8]>) = match c.data() {
        ColumnData::Utf8(_) => (physical::BYTE_ARRAY, vec![c.name().as_bytes()]),
        ColumnData::Int64(_) => (physical::INT64, vec![c.name().as_bytes()]),
        ColumnData::Float64(_) => (physical::DOUBLE, vec![c.name().as_bytes()]),
        ColumnData::Bool(_) => (physical::BOOLEAN, vec![c.name().as_bytes()]),
        ColumnData::ListFloat64(_) => (
            physical::DOUBLE,
            vec![c.name().as_bytes(), b"list", b"element"],
        ),
    };
    e.elem_struct_begin();
    // Deprecated; the format asks writers to put 0 here when the metadata
    // lives only in the footer.
    e.i64_field(column_chunk::FILE_OFFSET, 0);
    e.struct_begin(column_chunk::META_DATA);
    e.i32_field(column_meta::TYPE, physical as i32);
    e.list_begin(column_meta::ENCODINGS, ty::I32, 2);
    e.elem_i32(format::encoding::PLAIN as i32);
    e.elem_i32(format::encoding::RLE as i32);
    e.list_begin(column_meta::PATH_IN_SCHEMA, ty::BINARY, path.len());
    for p in path {
        e.binary(p);
    }
    e.i32_field(column_meta::CODEC, format::UNCOMPRESSED as i32);
    e.i64_field(column_meta::NUM_VALUES, info.num_values as i64);
    e.i64_field(column_meta::TOTAL_UNCOMPRESSED_SIZE, info.size as i64);
    e.i64_field(column_meta::TOTAL_COMPRESSED_SIZE, info.size as i64);
    e.i64_field(column_meta::DATA_PAGE_OFFSET, info.offset as i64);
    e.struct_end();
    e.struct_end();
}
