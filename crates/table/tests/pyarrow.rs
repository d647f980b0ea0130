//! Interop with the reference implementation: pyarrow and pandas must read
//! our files with the right types, values and nulls, and our reader must read
//! what pyarrow writes uncompressed without dictionaries.
//!
//! Skipped with a notice when python3/pyarrow/pandas are missing, failing
//! under `CI` (see `common::PIP`).

mod common;

use common::{have_pyarrow, python, s, sample, tmp_path};
use mapit_table::{Column, Table, TableError};

const PY_SAMPLE: &str = r#"
import sys, math
import pyarrow as pa, pyarrow.parquet as pq, pandas as pd
SAMPLE = {
    "id": ["1", None, "", "Zürich — 東京 🚲", "x"],
    "captured_at": [-2**63, -1, None, 0, 2**63 - 1],
    "compass_angle": [0.5, None, -0.0, math.inf, 1e-300],
    "is_pano": [True, False, None, True, None],
    "geometry.coordinates": [[2.35, 48.85], None, [], [None, 1.0, None], [-1.5]],
}
SCHEMA = pa.schema([
    ("id", pa.string()),
    ("captured_at", pa.int64()),
    ("compass_angle", pa.float64()),
    ("is_pano", pa.bool_()),
    ("geometry.coordinates", pa.list_(pa.field("element", pa.float64()))),
])
"#;

/// The `n`-row table `PY_BIG` builds in Python: every null pattern, lists of
/// 0..=5 elements, non-ASCII strings.
fn big(n: usize) -> Table {
    Table::new(vec![
        Column::utf8(
            "s",
            (0..n)
                .map(|i| (i % 7 != 0).then(|| format!("r{i}é")))
                .collect(),
        ),
        Column::int64(
            "i",
            (0..n)
                .map(|i| (i % 13 != 0).then_some(i as i64 * 1000 - 7))
                .collect(),
        ),
        Column::float64(
            "f",
            (0..n)
                .map(|i| (i % 17 != 0).then_some(i as f64 / 3.0))
                .collect(),
        ),
        Column::bool(
            "b",
            (0..n)
                .map(|i| (i % 11 != 0).then_some(i % 2 == 0))
                .collect(),
        ),
        Column::list_f64(
            "l",
            (0..n)
                .map(|i| {
                    (i % 5 != 0).then(|| {
                        (0..i % 6)
                            .map(|j| ((i + j) % 3 != 0).then_some(i as f64 * 0.25 + j as f64))
                            .collect()
                    })
                })
                .collect(),
        ),
    ])
    .unwrap()
}

const PY_BIG: &str = r#"
def big(n):
    return pa.table({
        "s": [None if i % 7 == 0 else f"r{i}é" for i in range(n)],
        "i": [None if i % 13 == 0 else i * 1000 - 7 for i in range(n)],
        "f": [None if i % 17 == 0 else i / 3 for i in range(n)],
        "b": [None if i % 11 == 0 else i % 2 == 0 for i in range(n)],
        "l": pa.array([None if i % 5 == 0 else
                       [None if (i + j) % 3 == 0 else i * 0.25 + j for j in range(i % 6)]
                       for i in range(n)], pa.list_(pa.float64())),
    })
"#;

#[test]
fn pyarrow_and_pandas_read_every_type_and_null() {
    if !have_pyarrow() {
        return;
    }
    let path = tmp_path("sample.parquet");
    let t = sample().with_metadata("mapit", "ünïcode ✓");
    std::fs::write(&path, t.to_parquet()).unwrap();
    let script = format!(
        "{PY_SAMPLE}{}",
        r#"
f = pq.ParquetFile(sys.argv[1])
t = f.read()
t.validate(full=True)
print(t.schema)
for name, want in zip(SCHEMA.names, SCHEMA.types):
    got = t.schema.field(name).type
    assert got == want, (name, got, want)
    assert t.schema.field(name).nullable
assert t.column_names == SCHEMA.names
d = t.to_pydict()
for k, v in SAMPLE.items():
    assert d[k] == v, (k, d[k], v)
assert math.copysign(1, d["compass_angle"][2]) == -1
assert f.metadata.num_rows == 5 and f.metadata.num_row_groups == 1
assert f.metadata.metadata[b"mapit"].decode() == "ünïcode ✓"
rg = f.metadata.row_group(0)
assert rg.column(4).path_in_schema == "geometry.coordinates.list.element"
assert rg.column(4).num_values == 8, rg.column(4).num_values
assert rg.column(4).compression == "UNCOMPRESSED"
print(f.metadata.created_by, f.metadata.format_version)

df = pd.read_parquet(sys.argv[1])
print(df.dtypes)
assert list(df.columns) == SCHEMA.names
assert pd.api.types.is_string_dtype(df["id"])
assert df["id"].isna().tolist() == [False, True, False, False, False]
assert df["id"][3] == "Zürich — 東京 🚲"
# Ints with nulls and floats become float64 with NaN, bools with nulls object.
assert df["compass_angle"].dtype == "float64"
assert df["compass_angle"].isna().tolist() == [False, True, False, False, False]
assert df["is_pano"].isna().tolist() == [False, False, True, False, True]
coords = df["geometry.coordinates"]
assert coords[1] is None
assert len(coords[2]) == 0
assert list(coords[0]) == [2.35, 48.85]
third = list(coords[3])
assert math.isnan(third[0]) and third[1] == 1.0 and math.isnan(third[2])
print("OK")
"#
    );
    let out = python(&script, &[&path]);
    assert!(out.trim_end().ends_with("OK"), "{out}");
}

#[test]
fn pandas_reads_the_image_points_layout() {
    if !have_pyarrow() {
        return;
    }
    let coords = [
        (2.349_014_091_491_699, 48.864_716_311_296_46),
        (2.349_100_112_915_039, 48.864_802_339_012_46),
        (-73.985_65, 40.748_44),
    ];
    let t = Table::new(vec![
        Column::list_f64(
            "geometry.coordinates",
            coords
                .iter()
                .map(|&(x, y)| Some(vec![Some(x), Some(y)]))
                .collect(),
        ),
        Column::int64(
            "captured_at",
            vec![
                Some(1_600_000_000_123),
                Some(1_600_000_001_456),
                Some(1_700_000_000_000),
            ],
        ),
        Column::float64("compass_angle", vec![Some(12.5), Some(359.99), Some(0.0)]),
        Column::utf8(
            "id",
            vec![
                s("498763468214164"),
                s("498763468214165"),
                s("1573320226205115"),
            ],
        ),
        Column::bool("is_pano", vec![Some(false), Some(true), Some(false)]),
        Column::utf8(
            "sequence_id",
            vec![
                s("zcyumxorbza3dq3twjybam"),
                s("zcyumxorbza3dq3twjybam"),
                s("qwe-rty_ü"),
            ],
        ),
        Column::float64("geometry.long", coords.iter().map(|c| Some(c.0)).collect()),
        Column::float64("geometry.lat", coords.iter().map(|c| Some(c.1)).collect()),
    ])
    .unwrap();
    let path = tmp_path("image_points.parquet");
    std::fs::write(&path, t.to_parquet()).unwrap();
    let script = format!(
        r#"
import sys
import pandas as pd
coords = {coords:?}
df = pd.read_parquet(sys.argv[1])
print(df.dtypes)
assert list(df.columns) == ["geometry.coordinates", "captured_at", "compass_angle", "id",
                            "is_pano", "sequence_id", "geometry.long", "geometry.lat"]
assert isinstance(df.index, pd.RangeIndex) and len(df) == 3
assert df["captured_at"].dtype == "int64"
assert df["captured_at"].tolist() == [1600000000123, 1600000001456, 1700000000000]
assert df["compass_angle"].dtype == "float64"
assert df["compass_angle"].tolist() == [12.5, 359.99, 0.0]
assert pd.api.types.is_string_dtype(df["id"]) and pd.api.types.is_string_dtype(df["sequence_id"])
assert df["id"].tolist() == ["498763468214164", "498763468214165", "1573320226205115"]
assert df["sequence_id"].tolist() == ["zcyumxorbza3dq3twjybam"] * 2 + ["qwe-rty_ü"]
assert df["is_pano"].dtype == bool and df["is_pano"].tolist() == [False, True, False]
assert [tuple(c) for c in df["geometry.coordinates"]] == [tuple(c) for c in coords]
assert df["geometry.long"].dtype == "float64" and df["geometry.lat"].dtype == "float64"
assert df["geometry.long"].tolist() == [c[0] for c in coords]
assert df["geometry.lat"].tolist() == [c[1] for c in coords]
# What the pipeline does next: index by id, look rows up.
assert df.set_index("id").loc["1573320226205115", "sequence_id"] == "qwe-rty_ü"
print("OK")
"#,
        coords = coords.map(|(x, y)| [x, y]),
    );
    let out = python(&script, &[&path]);
    assert!(out.trim_end().ends_with("OK"), "{out}");
}

#[test]
fn pyarrow_reads_ten_thousand_rows_and_sizes_compare() {
    if !have_pyarrow() {
        return;
    }
    let n = 10_000;
    let ours = tmp_path("big_ours.parquet");
    let bytes = big(n).to_parquet();
    std::fs::write(&ours, &bytes).unwrap();
    let (pa_plain, pa_snappy) = (
        tmp_path("big_pa_plain.parquet"),
        tmp_path("big_pa_snappy.parquet"),
    );
    let script = format!(
        "{}{PY_BIG}{}",
        "import sys, os\nimport pyarrow as pa, pyarrow.parquet as pq\n",
        r#"
t = pq.read_table(sys.argv[1])
t.validate(full=True)
want = big(10000)
assert t.schema.types == want.schema.types, (t.schema, want.schema)
assert t.to_pydict() == want.to_pydict()
pq.write_table(want, sys.argv[2], compression="NONE", use_dictionary=False)
pq.write_table(want, sys.argv[3])
print("sizes", *(os.path.getsize(p) for p in sys.argv[1:4]))
"#
    );
    let out = python(&script, &[&ours, &pa_plain, &pa_snappy]);
    let sizes: Vec<usize> = out
        .lines()
        .find_map(|l| l.strip_prefix("sizes "))
        .expect("sizes line")
        .split(' ')
        .map(|v| v.parse().unwrap())
        .collect();
    eprintln!(
        "10k rows: ours {} B, pyarrow uncompressed/no-dict {} B, pyarrow default {} B",
        sizes[0], sizes[1], sizes[2]
    );
    // Same encodings as pyarrow's uncompressed output, minus its statistics
    // and embedded Arrow schema: never much bigger.
    assert!(sizes[0] <= sizes[1] + sizes[1] / 10, "{sizes:?}");
}

#[test]
fn our_reader_reads_what_pyarrow_writes() {
    if !have_pyarrow() {
        return;
    }
    let names = [
        "pa_v1.parquet",
        "pa_v2.parquet",
        "pa_pages.parquet",
        "pa_required.parquet",
        "pa_default.parquet",
        "pa_pandas.parquet",
        "pa_int32.parquet",
        "pa_struct.parquet",
        "pa_timestamp.parquet",
    ];
    let paths: Vec<_> = names.iter().map(|n| tmp_path(n)).collect();
    let script = format!(
        "{PY_SAMPLE}{PY_BIG}{}",
        r#"
p = sys.argv[1:]
t = pa.table(SAMPLE, schema=SCHEMA)
plain = dict(compression="NONE", use_dictionary=False)
pq.write_table(t, p[0], data_page_version="1.0", **plain)
pq.write_table(t, p[1], data_page_version="2.0", **plain)
# Tiny pages and row groups: many of each, lists split across pages.
pq.write_table(big(3000), p[2], data_page_size=200, row_group_size=700,
               write_batch_size=50, data_page_version="1.0", **plain)
req = pa.schema([
    pa.field("n", pa.int64(), nullable=False),
    pa.field("l", pa.list_(pa.field("element", pa.float64(), nullable=False)), nullable=False),
])
pq.write_table(pa.table({"n": [1, 2, 3], "l": [[1.0, 2.0], [], [3.0]]}, schema=req), p[3], **plain)
pq.write_table(t, p[4])
df = pd.DataFrame({"id": ["a", "b"], "x": [1.5, 2.5]}, index=[10, 20])
df.to_parquet(p[5], compression=None, use_dictionary=False)
pq.write_table(pa.table({"x": pa.array([1], pa.int32())}), p[6], **plain)
pq.write_table(pa.table({"x": [{"a": 1.0}]}), p[7], **plain)
pq.write_table(pa.table({"x": pa.array([1], pa.timestamp("ms"))}), p[8], **plain)
"#
    );
    let refs: Vec<&std::path::Path> = paths.iter().map(|p| p.as_path()).collect();
    python(&script, &refs);
    let read = |i: usize| Table::from_parquet(&std::fs::read(&paths[i]).unwrap());

    for i in [0, 1] {
        let t = read(i).unwrap_or_else(|e| panic!("{}: {e}", names[i]));
        assert!(t.metadata_value("ARROW:schema").is_some());
        let mut t = t;
        t.set_metadata(vec![]);
        assert_eq!(t, sample(), "{}", names[i]);
    }

    let mut pages = read(2).unwrap();
    pages.set_metadata(vec![]);
    assert_eq!(pages, big(3000));

    let req = read(3).unwrap();
    assert_eq!(req.int64("n").unwrap(), [Some(1), Some(2), Some(3)]);
    assert_eq!(
        req.list_f64("l").unwrap(),
        [
            Some(vec![Some(1.0), Some(2.0)]),
            Some(vec![]),
            Some(vec![Some(3.0)])
        ]
    );

    // Snappy and dictionaries are outside the subset: a clean refusal.
    assert!(
        matches!(read(4), Err(TableError::Unsupported(_))),
        "{:?}",
        read(4)
    );

    let df = read(5).unwrap();
    assert_eq!(
        df.column_names().collect::<Vec<_>>(),
        ["id", "x", "__index_level_0__"]
    );
    assert_eq!(df.int64("__index_level_0__").unwrap(), [Some(10), Some(20)]);
    assert_eq!(df.utf8("id").unwrap(), [s("a"), s("b")]);
    assert!(df.metadata_value("pandas").is_some());

    // Types outside the subset are refused by name, not misread.
    for (i, name) in names.iter().enumerate().skip(6) {
        let got = read(i);
        assert!(
            matches!(got, Err(TableError::Unsupported(_))),
            "{name}: {got:?}"
        );
    }
}

#[test]
fn empty_table_reads_in_pyarrow() {
    if !have_pyarrow() {
        return;
    }
    let t = Table::new(vec![
        Column::utf8("id", vec![]),
        Column::list_f64("l", vec![]),
    ])
    .unwrap();
    let path = tmp_path("empty.parquet");
    std::fs::write(&path, t.to_parquet()).unwrap();
    let out = python(
        r#"
import sys, pyarrow.parquet as pq, pandas as pd
t = pq.read_table(sys.argv[1])
assert t.num_rows == 0 and t.column_names == ["id", "l"], t
assert len(pd.read_parquet(sys.argv[1])) == 0
print("OK")
"#,
        &[&path],
    );
    assert!(out.trim_end().ends_with("OK"), "{out}");
}
