//! Parquet bytes → Table, for the subset the writer produces and a little
//! more.
//!
//! The engine reads its own files back to resume an interrupted run, so the
//! reader must accept everything [`Table::to_parquet`] writes and must turn
//! anything else (a half-written checkpoint, a file from another tool, random
//! bytes) into a [`TableError`] instead of a panic. It also reads what
//! pyarrow writes with `compression='NONE', use_dictionary=False`: several
//! row groups, several pages per chunk, v2 data pages, `REQUIRED` columns and
//! list elements, RLE-encoded booleans, and the statistics and extra
//! metadata it adds (ignored).
//!
//! What it refuses, as [`TableError::Unsupported`]: compression, dictionary
//! and delta encodings, physical types other than the four of
//! [`DataType`](crate::DataType), logical types that would change the meaning
//! of the values (timestamps, decimals…), and nestings other than a list of
//! doubles.
//!
//! The reader materialises the whole table; memory use is bounded by the
//! counts the file declares.

use crate::error::TableError;
use crate::format::{
    self, column_chunk, column_meta, converted, data_page, data_page_v2, file_meta, logical,
    page_header, page_type, physical, repetition, row_group, schema,
};
use crate::levels;
use crate::table::{Column, ColumnData, DataType, Table};
use crate::thrift::{decode_struct, Struct, Value};

impl Table {
    /// Decodes a Parquet file.
    ///
    /// Accepts everything [`Table::to_parquet`] writes and uncompressed,
    /// non-dictionary files from other writers whose columns map onto
    /// [`DataType`]. Never panics on malformed input.
    pub fn from_parquet(bytes: &[u8]) -> Result<Table, TableError> {
        read(bytes)
    }
}

fn corrupt(msg: impl Into<String>) -> TableError {
    TableError::Corrupt(msg.into())
}

fn unsupported(msg: impl Into<String>) -> TableError {
    TableError::Unsupported(msg.into())
}

fn to_usize(v: i64, what: &str) -> Result<usize, TableError> {
    usize::try_from(v).map_err(|_| corrupt(format!("{what} is {v}")))
}

fn read(bytes: &[u8]) -> Result<Table, TableError> {
    let magic = format::MAGIC.as_slice();
    if bytes.len() < 4 {
        return Err(if magic.starts_with(bytes) {
            TableError::Truncated("file shorter than its magic".into())
        } else {
            TableError::BadMagic
        });
    }
    if &bytes[..4] != magic {
        return Err(TableError::BadMagic);
    }
    if bytes.len() < 12 {
        return Err(TableError::Truncated("no room for a footer".into()));
    }
    let tail = &bytes[bytes.len() - 4..];
    if tail == b"PARE" {
        return Err(unsupported("encrypted footer"));
    }
    if tail != magic {
        return Err(TableError::Truncated(
            "no PAR1 at the end (file cut short?)".into(),
        ));
    }
    let len_at = bytes.len() - 8;
    let footer_len = u32::from_le_bytes(bytes[len_at..len_at + 4].try_into().expect("4 bytes"));
    let footer_start = (len_at as u64)
        .checked_sub(footer_len as u64)
        .filter(|&s| s >= 4)
        .ok_or_else(|| corrupt("footer length larger than the file"))?
        as usize;
    let (meta, _) = decode_struct(&bytes[footer_start..len_at])?;
    let data = &bytes[..footer_start];

    let elements = meta.list(file_meta::SCHEMA, "FileMetaData.schema")?;
    let leaves = parse_schema(elements)?;
    let num_rows = to_usize(
        meta.int(file_meta::NUM_ROWS, "FileMetaData.num_rows")?,
        "num_rows",
    )?;

    let mut builders: Vec<Builder> = leaves.iter().map(Builder::new).collect();
    let mut rows_seen = 0usize;
    for rg in meta.list(file_meta::ROW_GROUPS, "FileMetaData.row_groups")? {
        let Value::Struct(rg) = rg else {
            return Err(corrupt("row group is not a struct"));
        };
        let rg_rows = to_usize(
            rg.int(row_group::NUM_ROWS, "RowGroup.num_rows")?,
            "row group num_rows",
        )?;
        let chunks = rg.list(row_group::COLUMNS, "RowGroup.columns")?;
        if chunks.len() != leaves.len() {
            return Err(corrupt(format!(
                "row group has {} column chunks, schema has {} columns",
                chunks.len(),
                leaves.len()
            )));
        }
        for ((chunk, leaf), builder) in chunks.iter().zip(&leaves).zip(&mut builders) {
            let Value::Struct(chunk) = chunk else {
                return Err(corrupt("column chunk is not a struct"));
            };
            let rows = read_chunk(data, chunk, leaf, builder)?;
            if rows != rg_rows {
                return Err(corrupt(format!(
                    "column {:?} has {rows} rows in a row group of {rg_rows}",
                    leaf.name
                )));
            }
        }
        rows_seen = rows_seen
            .checked_add(rg_rows)
            .ok_or_else(|| corrupt("row count overflows"))?;
    }
    if rows_seen != num_rows {
        return Err(corrupt(format!(
            "row groups hold {rows_seen} rows, the footer says {num_rows}"
        )));
    }

    let columns = leaves
        .into_iter()
        .zip(builders)
        .map(|(leaf, b)| Column::new(leaf.name, b.data))
        .collect();
    let mut table = Table::new(columns)?;
    if let Some(kvs) = meta.opt_list(file_meta::KEY_VALUE_METADATA, "key_value_metadata")? {
        let mut pairs = Vec::with_capacity(kvs.len());
        for kv in kvs {
            let Value::Struct(kv) = kv else {
                return Err(corrupt("key/value pair is not a struct"));
            };
            // Metadata is informational; a non-UTF-8 byte should not make the
            // data unreadable.
            let key = String::from_utf8_lossy(kv.binary(format::key_value::KEY, "KeyValue.key")?);
            let value = kv
                .opt_binary(format::key_value::VALUE, "KeyValue.value")?
                .map(String::from_utf8_lossy)
                .unwrap_or_default();
            pairs.push((key.into_owned(), value.into_owned()));
        }
        table.set_metadata(pairs);
    }
    Ok(table)
}

/// One column as the schema describes it, with the levels that encode its
/// nulls and lists.
struct Leaf {
    name: String,
    data_type: DataType,
    physical: i64,
    path: Vec<Vec<u8>>,
    /// Definition level of a present value (0 for a required column).
    max_def: u8,
    /// Lists only: levels below this mean a null list…
    list_def: u8,
    /// …below this an empty list, and from here up to `max_def - 1` a null
    /// element.
    elem_def: u8,
    has_rep: bool,
}

/// The fields of a `SchemaElement` we look at.
struct Element<'a> {
    name: String,
    physical: Option<i64>,
    repetition: Option<i64>,
    num_children: usize,
    converted: Option<i64>,
    logical: Option<&'a Struct>,
}

impl<'a> Element<'a> {
    fn parse(v: &'a Value) -> Result<Element<'a>, TableError> {
        let Value::Struct(s) = v else {
            return Err(corrupt("schema element is not a struct"));
        };
        let name = String::from_utf8(s.binary(schema::NAME, "SchemaElement.name")?.to_vec())
            .map_err(|_| corrupt("column name is not UTF-8"))?;
        let num_children = s.opt_int(schema::NUM_CHILDREN, "SchemaElement.num_children")?;
        Ok(Element {
            name,
            physical: s.opt_int(schema::TYPE, "SchemaElement.type")?,
            repetition: s.opt_int(schema::REPETITION_TYPE, "SchemaElement.repetition_type")?,
            num_children: to_usize(num_children.unwrap_or(0), "num_children")?,
            converted: s.opt_int(schema::CONVERTED_TYPE, "SchemaElement.converted_type")?,
            logical: s.opt_struct(schema::LOGICAL_TYPE, "SchemaElement.logicalType")?,
        })
    }

    /// The `LogicalType` union's variant, if any.
    fn logical_id(&self) -> Option<i16> {
        self.logical.and_then(|l| l.ids().next())
    }

    fn is_group(&self) -> bool {
        self.physical.is_none()
    }

    /// Whether this node adds a definition level (REQUIRED does not).
    fn optional(&self) -> Result<bool, TableError> {
        match self.repetition {
            Some(repetition::REQUIRED) => Ok(false),
            Some(repetition::OPTIONAL) => Ok(true),
            Some(repetition::REPEATED) => Err(unsupported(format!(
                "repeated field {:?} outside a LIST",
                self.name
            ))),
            _ => Err(corrupt(format!(
                "field {:?} has no valid repetition",
                self.name
            ))),
        }
    }
}

fn parse_schema(values: &[Value]) -> Result<Vec<Leaf>, TableError> {
    let elements = values
        .iter()
        .map(Element::parse)
        .collect::<Result<Vec<_>, _>>()?;
    let root = elements.first().ok_or_else(|| corrupt("empty schema"))?;
    let mut leaves = Vec::with_capacity(root.num_children.min(elements.len()));
    let mut i = 1;
    for _ in 0..root.num_children {
        let el = elements
            .get(i)
            .ok_or_else(|| corrupt("schema shorter than announced"))?;
        i += 1;
        if el.is_group() {
            let (leaf, used) = parse_list(el, &elements[i..])?;
            leaves.push(leaf);
            i += used;
        } else {
            leaves.push(parse_scalar(el)?);
        }
    }
    if i != elements.len() {
        return Err(corrupt("schema has elements outside the root"));
    }
    Ok(leaves)
}

fn parse_scalar(el: &Element) -> Result<Leaf, TableError> {
    let optional = el.optional()?;
    let physical = el.physical.expect("a leaf");
    let name = &el.name;
    let bad = || unsupported(format!("column {name:?}: its type or annotation"));
    let data_type = match physical {
        physical::BYTE_ARRAY => {
            if !matches!(el.converted, None | Some(converted::UTF8))
                || !matches!(el.logical_id(), None | Some(logical::STRING))
            {
                return Err(bad());
            }
            DataType::Utf8
        }
        physical::INT64 => {
            let plain_int = match el.logical_id() {
                None => true,
                Some(logical::INTEGER) => {
                    let int = el
                        .logical
                        .and_then(|l| l.opt_struct(logical::INTEGER, "IntType").ok().flatten());
                    int.is_some_and(|t| {
                        t.opt_int(format::int_type::BIT_WIDTH, "bitWidth").ok() == Some(Some(64))
                            && t.opt_bool(format::int_type::IS_SIGNED, "isSigned").ok()
                                == Some(Some(true))
                    })
                }
                Some(_) => false,
            };
            if !plain_int || !matches!(el.converted, None | Some(converted::INT_64)) {
                return Err(bad());
            }
            DataType::Int64
        }
        physical::DOUBLE | physical::BOOLEAN => {
            if el.converted.is_some() || el.logical.is_some() {
                return Err(bad());
            }
            if physical == physical::DOUBLE {
                DataType::Float64
            } else {
                DataType::Bool
            }
        }
        physical::INT32 => {
            return Err(unsupported(format!("column {name:?}: INT32 (write int64)")))
        }
        other => {
            return Err(unsupported(format!(
                "column {name:?}: physical type {other}"
            )))
        }
    };
    let max_def = u8::from(optional);
    Ok(Leaf {
        name: name.clone(),
        data_type,
        physical,
        path: vec![name.as_bytes().to_vec()],
        max_def,
        list_def: 0,
        elem_def: 0,
        has_rep: false,
    })
}

/// `<list> (LIST) { repeated group <x> { <element> double } }`; returns the
/// leaf and how many elements after `outer` it used.
fn parse_list(outer: &Element, rest: &[Element]) -> Result<(Leaf, usize), TableError> {
    let name = &outer.name;
    let not_ours = || {
        unsupported(format!(
            "column {name:?}: nested type other than list<double>"
        ))
    };
    let is_list =
        outer.converted == Some(converted::LIST) || outer.logical_id() == Some(logical::LIST);
    if !is_list || outer.num_children != 1 {
        return Err(not_ours());
    }
    let (Some(mid), Some(elem)) = (rest.first(), rest.get(1)) else {
        return Err(corrupt(format!(
            "column {name:?}: schema ends inside the list"
        )));
    };
    // The legacy two-level forms name the repeated group "array" or
    // "<name>_tuple" and make it the element itself; that is a struct to us.
    let legacy = mid.name == "array" || mid.name == format!("{name}_tuple");
    if mid.repetition != Some(repetition::REPEATED)
        || !mid.is_group()
        || mid.num_children != 1
        || legacy
        || elem.is_group()
        || elem.physical != Some(physical::DOUBLE)
        || elem.converted.is_some()
        || elem.logical.is_some()
    {
        return Err(not_ours());
    }
    let list_def = u8::from(outer.optional()?);
    let elem_def = list_def + 1;
    let max_def = elem_def + u8::from(elem.optional()?);
    Ok((
        Leaf {
            name: name.clone(),
            data_type: DataType::ListFloat64,
            physical: physical::DOUBLE,
            path: vec![
                name.as_bytes().to_vec(),
                mid.name.as_bytes().to_vec(),
                elem.name.as_bytes().to_vec(),
            ],
            max_def,
            list_def,
            elem_def,
            has_rep: true,
        },
        2,
    ))
}

/// The column being decoded, plus list state that spans pages (v1 pages may
/// split a row).
struct Builder {
    data: ColumnData,
    /// Whether the last list row can take more elements.
    row_open: bool,
}

impl Builder {
    fn new(leaf: &Leaf) -> Builder {
        let data = match leaf.data_type {
            DataType::Utf8 => ColumnData::Utf8(Vec::new()),
            DataType::Int64 => ColumnData::Int64(Vec::new()),
            DataType::Float64 => ColumnData::Float64(Vec::new()),
            DataType::Bool => ColumnData::Bool(Vec::new()),
            DataType::ListFloat64 => ColumnData::ListFloat64(Vec::new()),
        };
        Builder {
            data,
            row_open: false,
        }
    }
}

/// Decodes one column chunk into `builder`; returns the rows it added.
fn read_chunk(
    data: &[u8],
    chunk: &Struct,
    leaf: &Leaf,
    builder: &mut Builder,
) -> Result<usize, TableError> {
    let name = &leaf.name;
    if chunk.get(column_chunk::FILE_PATH).is_some() {
        return Err(unsupported("column chunks in another file"));
    }
    let meta = chunk
        .opt_struct(column_chunk::META_DATA, "ColumnChunk.meta_data")?
        .ok_or_else(|| unsupported(format!("column {name:?}: no plaintext metadata")))?;
    if meta.int(column_meta::TYPE, "ColumnMetaData.type")? != leaf.physical {
        return Err(corrupt(format!(
            "column {name:?}: chunk type differs from schema"
        )));
    }
    let path = meta.list(column_meta::PATH_IN_SCHEMA, "ColumnMetaData.path_in_schema")?;
    if path.len() != leaf.path.len()
        || path
            .iter()
            .zip(&leaf.path)
            .any(|(p, want)| !matches!(p, Value::Binary(b) if b == want))
    {
        return Err(corrupt(format!(
            "column {name:?}: chunk path differs from schema"
        )));
    }
    let codec = meta.int(column_meta::CODEC, "ColumnMetaData.codec")?;
    if codec != format::UNCOMPRESSED {
        return Err(unsupported(format!(
            "column {name:?}: compression codec {codec} (write with compression='NONE')"
        )));
    }
    if meta.get(column_meta::DICTIONARY_PAGE_OFFSET).is_some() {
        return Err(unsupported(format!(
            "column {name:?}: dictionary encoding (write with use_dictionary=False)"
        )));
    }
    let num_values = to_usize(
        meta.int(column_meta::NUM_VALUES, "num_values")?,
        "num_values",
    )?;
    let start = to_usize(
        meta.int(column_meta::DATA_PAGE_OFFSET, "data_page_offset")?,
        "data_page_offset",
    )?;
    let size = to_usize(
        meta.int(column_meta::TOTAL_COMPRESSED_SIZE, "total_compressed_size")?,
        "total_compressed_size",
    )?;
    let end = start
        .checked_add(size)
        .filter(|&e| start >= 4 && e <= data.len())
        .ok_or_else(|| corrupt(format!("column {name:?}: chunk lies outside the file")))?;

    let rows_before = builder.data.len();
    let mut seen = 0usize;
    let mut pos = start;
    while seen < num_values {
        if pos >= end {
            return Err(corrupt(format!(
                "column {name:?}: chunk ends after {seen} of {num_values} values"
            )));
        }
        let (header, used) = decode_struct(&data[pos..end])?;
        pos += used;
        let body_len = to_usize(
            header.int(page_header::COMPRESSED_PAGE_SIZE, "compressed_page_size")?,
            "compressed_page_size",
        )?;
        let body = data
            .get(pos..pos.saturating_add(body_len))
            .filter(|_| pos + body_len <= end)
            .ok_or_else(|| corrupt(format!("column {name:?}: page runs past its chunk")))?;
        pos += body_len;
        let n = match header.int(page_header::TYPE, "PageHeader.type")? {
            page_type::DATA_PAGE => {
                let h = header
                    .opt_struct(page_header::DATA_PAGE_HEADER, "data_page_header")?
                    .ok_or_else(|| corrupt("data page without its header"))?;
                read_page_v1(body, h, leaf, builder)?
            }
            page_type::DATA_PAGE_V2 => {
                let h = header
                    .opt_struct(page_header::DATA_PAGE_HEADER_V2, "data_page_header_v2")?
                    .ok_or_else(|| corrupt("v2 data page without its header"))?;
                read_page_v2(body, h, leaf, builder)?
            }
            page_type::DICTIONARY_PAGE => {
                return Err(unsupported(format!("column {name:?}: dictionary page")))
            }
            // Index pages carry nothing we need.
            _ => 0,
        };
        seen += n;
    }
    if seen != num_values {
        return Err(corrupt(format!(
            "column {name:?}: pages hold {seen} values, metadata says {num_values}"
        )));
    }
    if leaf.has_rep {
        // The next row group starts a new row.
        builder.row_open = false;
    }
    Ok(builder.data.len() - rows_before)
}

fn page_count(h: &Struct, id: i16) -> Result<usize, TableError> {
    to_usize(h.int(id, "page num_values")?, "page num_values")
}

fn read_page_v1(
    body: &[u8],
    h: &Struct,
    leaf: &Leaf,
    b: &mut Builder,
) -> Result<usize, TableError> {
    let n = page_count(h, data_page::NUM_VALUES)?;
    let mut pos = 0;
    let mut levels_of = |max: u8, encoding_field: i16| -> Result<Option<Vec<u8>>, TableError> {
        if max == 0 {
            return Ok(None);
        }
        let enc = h.int(encoding_field, "level encoding")?;
        if enc != format::encoding::RLE {
            return Err(unsupported(format!("level encoding {enc}")));
        }
        let len = body
            .get(pos..pos + 4)
            .map(|b| u32::from_le_bytes(b.try_into().expect("4 bytes")) as usize)
            .ok_or_else(|| corrupt("page too short for its levels"))?;
        let bytes = body
            .get(pos + 4..(pos + 4).saturating_add(len))
            .ok_or_else(|| corrupt("level data runs past the page"))?;
        pos += 4 + len;
        Ok(Some(levels::decode(bytes, levels::bit_width(max), n)?))
    };
    let rep = levels_of(u8::from(leaf.has_rep), data_page::REPETITION_LEVEL_ENCODING)?;
    let def = levels_of(leaf.max_def, data_page::DEFINITION_LEVEL_ENCODING)?;
    let encoding = h.int(data_page::ENCODING, "DataPageHeader.encoding")?;
    decode_page(&body[pos..], n, rep, def, encoding, leaf, b)?;
    Ok(n)
}

fn read_page_v2(
    body: &[u8],
    h: &Struct,
    leaf: &Leaf,
    b: &mut Builder,
) -> Result<usize, TableError> {
    let n = page_count(h, data_page_v2::NUM_VALUES)?;
    let def_len = page_count(h, data_page_v2::DEFINITION_LEVELS_BYTE_LENGTH)?;
    let rep_len = page_count(h, data_page_v2::REPETITION_LEVELS_BYTE_LENGTH)?;
    // With codec UNCOMPRESSED the flag is moot, but a page that claims
    // compression under another codec never reaches here.
    let _ = h.opt_bool(data_page_v2::IS_COMPRESSED, "is_compressed")?;
    if rep_len.saturating_add(def_len) > body.len() {
        return Err(corrupt("v2 page levels run past the page"));
    }
    let (rep_bytes, rest) = body.split_at(rep_len);
    let (def_bytes, values) = rest.split_at(def_len);
    let rep = if leaf.has_rep {
        Some(levels::decode(rep_bytes, 1, n)?)
    } else {
        None
    };
    let def = if leaf.max_def > 0 {
        Some(levels::decode(
            def_bytes,
            levels::bit_width(leaf.max_def),
            n,
        )?)
    } else {
        None
    };
    let encoding = h.int(data_page_v2::ENCODING, "DataPageHeaderV2.encoding")?;
    decode_page(values, n, rep, def, encoding, leaf, b)?;
    Ok(n)
}

/// Cursor over PLAIN-encoded values.
struct Plain<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Plain<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], TableError> {
        let s = self
            .bytes
            .get(self.pos..self.pos.saturating_add(n))
            .ok_or_else(|| corrupt("page has fewer values than its levels say"))?;
        self.pos += n;
        Ok(s)
    }

    fn f64(&mut self) -> Result<f64, TableError> {
        Ok(f64::from_le_bytes(
            self.take(8)?.try_into().expect("8 bytes"),
        ))
    }

    fn i64(&mut self) -> Result<i64, TableError> {
        Ok(i64::from_le_bytes(
            self.take(8)?.try_into().expect("8 bytes"),
        ))
    }

    fn string(&mut self, column: &str) -> Result<String, TableError> {
        let len = u32::from_le_bytes(self.take(4)?.try_into().expect("4 bytes")) as usize;
        String::from_utf8(self.take(len)?.to_vec())
            .map_err(|_| TableError::InvalidUtf8(column.to_owned()))
    }
}

fn decode_page(
    values: &[u8],
    n: usize,
    rep: Option<Vec<u8>>,
    def: Option<Vec<u8>>,
    encoding: i64,
    leaf: &Leaf,
    b: &mut Builder,
) -> Result<(), TableError> {
    let name = leaf.name.as_str();
    let def = def.as_deref();
    if def.is_some_and(|d| d.iter().any(|&l| l > leaf.max_def)) {
        return Err(corrupt(format!(
            "column {name:?}: definition level too high"
        )));
    }
    let present = |i: usize| def.is_none_or(|d| d[i] == leaf.max_def);
    let n_present = def.map_or(n, |d| d.iter().filter(|&&l| l == leaf.max_def).count());
    // Required columns have no levels to vouch for `n`; make sure the values
    // could be there before looping over a count taken from the header.
    if def.is_none() && n > values.len().saturating_mul(8) {
        return Err(corrupt(format!(
            "column {name:?}: page has fewer values than it claims"
        )));
    }

    let is_bool = leaf.data_type == DataType::Bool;
    let boolean_rle = is_bool && encoding == format::encoding::RLE;
    if encoding != format::encoding::PLAIN && !boolean_rle {
        return Err(unsupported(format!(
            "column {name:?}: value encoding {encoding} (only PLAIN)"
        )));
    }
    let mut plain = Plain {
        bytes: values,
        pos: 0,
    };

    match &mut b.data {
        ColumnData::Utf8(out) => {
            for i in 0..n {
                out.push(if present(i) {
                    Some(plain.string(name)?)
                } else {
                    None
                });
            }
        }
        ColumnData::Int64(out) => {
            for i in 0..n {
                out.push(if present(i) { Some(plain.i64()?) } else { None });
            }
        }
        ColumnData::Float64(out) => {
            for i in 0..n {
                out.push(if present(i) { Some(plain.f64()?) } else { None });
            }
        }
        ColumnData::Bool(out) => {
            let bits: Vec<u8> = if boolean_rle {
                let len = plain.take(4)?;
                let len = u32::from_le_bytes(len.try_into().expect("4 bytes")) as usize;
                levels::decode(plain.take(len)?, 1, n_present)?
            } else {
                let packed = plain.take(n_present.div_ceil(8))?;
                (0..n_present)
                    .map(|i| (packed[i / 8] >> (i % 8)) & 1)
                    .collect()
            };
            let mut bits = bits.into_iter();
            for i in 0..n {
                out.push(if present(i) {
                    Some(bits.next().expect("n_present bits") == 1)
                } else {
                    None
                });
            }
        }
        ColumnData::ListFloat64(out) => {
            // A list's repeated node always adds a level of each kind.
            let (Some(rep), Some(def)) = (rep.as_deref(), def) else {
                return Err(corrupt(format!(
                    "column {name:?}: list page without levels"
                )));
            };
            for i in 0..n {
                let (r, d) = (rep[i], def[i]);
                let value = if d == leaf.max_def {
                    Some(plain.f64()?)
                } else {
                    None
                };
                if r == 0 {
                    if d < leaf.list_def {
                        out.push(None);
                        b.row_open = false;
                    } else if d < leaf.elem_def {
                        out.push(Some(Vec::new()));
                        b.row_open = false;
                    } else {
                        out.push(Some(vec![value]));
                        b.row_open = true;
                    }
                } else {
                    if !b.row_open || d < leaf.elem_def {
                        return Err(corrupt(format!(
                            "column {name:?}: repetition level continues no list"
                        )));
                    }
                    out.last_mut()
                        .and_then(Option::as_mut)
                        .expect("an open row")
                        .push(value);
                }
            }
        }
    }
    Ok(())
}
