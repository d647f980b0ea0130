//! Interop with the reference implementation: pyarrow and pandas must read
//! our files with the right types, values and nulls, and our reader must read
//! what pyarrow and pandas write with every codec, encoding and page version
//! they offer (polars in `polars.rs`).
//!
//! Skipped with a notice when python3/pyarrow/pandas are missing, failing
//! under `CI` (see `common::PIP`).

mod common;

use common::{big, have_pyarrow, python, s, sample, tmp_path, PY_BIG};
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
# pandas' default codec, on every chunk.
assert all(rg.column(i).compression == "SNAPPY" for i in range(rg.num_columns))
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
    // Snappy and dictionaries, as pyarrow's default: about its size, far
    // below the raw values.
    assert!(sizes[0] <= sizes[2] + sizes[2] / 10, "{sizes:?}");
    assert!(sizes[0] < sizes[1] / 2, "{sizes:?}");
}

/// Writes `big(3000)` with every codec, dictionary on and off, v1 and v2
/// data pages, many small pages and five row groups; prints what pyarrow's
/// own metadata says each file holds, so the test knows its inputs are what
/// their names claim.
const PY_MATRIX: &str = r#"
out = sys.argv[1]
for codec in ["snappy", "zstd", "gzip", "none"]:
    for dictionary in [True, False]:
        for version in ["1.0", "2.0"]:
            path = f"{out}/big_{codec}_{dictionary}_{version}.parquet"
            pq.write_table(big(3000), path, compression=codec, use_dictionary=dictionary,
                           data_page_version=version, data_page_size=300, row_group_size=700,
                           write_batch_size=50)
            m = pq.ParquetFile(path).metadata
            codecs = {m.row_group(g).column(c).compression
                      for g in range(m.num_row_groups) for c in range(m.num_columns)}
            dict_pages = any(m.row_group(g).column(c).has_dictionary_page
                             for g in range(m.num_row_groups) for c in range(m.num_columns))
            print("file", path, m.num_row_groups, ",".join(sorted(codecs)), dict_pages)
"#;

#[test]
fn our_reader_reads_every_codec_encoding_and_page_version() {
    if !have_pyarrow() {
        return;
    }
    let dir = tmp_path("matrix");
    std::fs::create_dir_all(&dir).unwrap();
    let script =
        format!("import sys\nimport pyarrow as pa, pyarrow.parquet as pq\n{PY_BIG}{PY_MATRIX}");
    let out = python(&script, &[&dir]);
    let want = big(3000);
    let mut files = 0;
    for line in out.lines().filter_map(|l| l.strip_prefix("file ")) {
        let [path, groups, codecs, dict_pages] = line.split(' ').collect::<Vec<_>>()[..] else {
            panic!("{line}")
        };
        let name = path.rsplit('/').next().unwrap();
        let codec = name.split('_').nth(1).unwrap().to_uppercase();
        let codec = if codec == "NONE" {
            "UNCOMPRESSED".into()
        } else {
            codec
        };
        assert_eq!(codecs, codec, "{name}");
        assert_eq!(
            dict_pages,
            if name.contains("True") {
                "True"
            } else {
                "False"
            }
        );
        assert_eq!(groups, "5", "{name}");

        let mut t = Table::from_parquet(&std::fs::read(path).unwrap())
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(t.metadata_value("ARROW:schema").is_some(), "{name}");
        t.set_metadata(vec![]);
        assert_eq!(t, want, "{name}");
        files += 1;
    }
    assert_eq!(files, 16);
}

#[test]
fn our_reader_reads_what_pyarrow_writes() {
    if !have_pyarrow() {
        return;
    }
    let names = [
        "pa_v1.parquet",
        "pa_v2.parquet",
        "pa_required.parquet",
        "pa_default.parquet",
        "pa_pandas.parquet",
        "pa_narrow.parquet",
        "pa_large.parquet",
        "pa_legacy_list.parquet",
    ];
    let paths: Vec<_> = names.iter().map(|n| tmp_path(n)).collect();
    let script = format!(
        "{PY_SAMPLE}{}",
        r#"
p = sys.argv[1:]
t = pa.table(SAMPLE, schema=SCHEMA)
plain = dict(compression="NONE", use_dictionary=False)
pq.write_table(t, p[0], data_page_version="1.0", **plain)
pq.write_table(t, p[1], data_page_version="2.0", compression="zstd")
req = pa.schema([
    pa.field("n", pa.int64(), nullable=False),
    pa.field("l", pa.list_(pa.field("element", pa.float64(), nullable=False)), nullable=False),
])
pq.write_table(pa.table({"n": [1, 2, 3], "l": [[1.0, 2.0], [], [3.0]]}, schema=req), p[2])
pq.write_table(t, p[3])
df = pd.DataFrame({"id": ["a", "b"], "x": [1.5, 2.5]}, index=[10, 20])
df.to_parquet(p[4])
narrow = pa.table({
    "i8": pa.array([-128, None, 127], pa.int8()),
    "i32": pa.array([-2**31, 0, 2**31 - 1], pa.int32()),
    "u32": pa.array([0, None, 2**32 - 1], pa.uint32()),
    "f32": pa.array([0.5, None, -1.25], pa.float32()),
    "lf32": pa.array([[0.5], None, []], pa.list_(pa.float32())),
})
pq.write_table(narrow, p[5])
large = pa.table({
    "s": pa.array(["a", None, "ü"], pa.large_string()),
    "l": pa.array([[1.0], None, [None]], pa.large_list(pa.float64())),
})
pq.write_table(large, p[6])
# The two-level list form older writers use (repeated double, no group).
pq.write_table(pa.table({"l": pa.array([[1.0, 2.0], [], None], pa.list_(pa.float64()))}), p[7],
               use_compliant_nested_type=False)
"#
    );
    let refs: Vec<&std::path::Path> = paths.iter().map(|p| p.as_path()).collect();
    python(&script, &refs);
    let read = |i: usize| {
        let mut t = Table::from_parquet(&std::fs::read(&paths[i]).unwrap())
            .unwrap_or_else(|e| panic!("{}: {e}", names[i]));
        t.set_metadata(vec![]);
        t
    };

    for i in [0, 1, 3] {
        assert_eq!(read(i), sample(), "{}", names[i]);
    }

    let req = read(2);
    assert_eq!(req.int64("n").unwrap(), [Some(1), Some(2), Some(3)]);
    assert_eq!(
        req.list_f64("l").unwrap(),
        [
            Some(vec![Some(1.0), Some(2.0)]),
            Some(vec![]),
            Some(vec![Some(3.0)])
        ]
    );

    let df = Table::from_parquet(&std::fs::read(&paths[4]).unwrap()).unwrap();
    assert_eq!(
        df.column_names().collect::<Vec<_>>(),
        ["id", "x", "__index_level_0__"]
    );
    assert_eq!(df.int64("__index_level_0__").unwrap(), [Some(10), Some(20)]);
    assert_eq!(df.utf8("id").unwrap(), [s("a"), s("b")]);
    assert!(df.metadata_value("pandas").is_some());

    // Narrower numbers come back widened, unsigned ones unsigned.
    let narrow = read(5);
    assert_eq!(narrow.int64("i8").unwrap(), [Some(-128), None, Some(127)]);
    assert_eq!(
        narrow.int64("i32").unwrap(),
        [Some(-(1 << 31)), Some(0), Some((1 << 31) - 1)]
    );
    assert_eq!(
        narrow.int64("u32").unwrap(),
        [Some(0), None, Some((1 << 32) - 1)]
    );
    assert_eq!(
        narrow.float64("f32").unwrap(),
        [Some(0.5), None, Some(-1.25)]
    );
    assert_eq!(
        narrow.list_f64("lf32").unwrap(),
        [Some(vec![Some(0.5)]), None, Some(vec![])]
    );

    let large = read(6);
    assert_eq!(large.utf8("s").unwrap(), [s("a"), None, s("ü")]);
    assert_eq!(
        large.list_f64("l").unwrap(),
        [Some(vec![Some(1.0)]), None, Some(vec![None])]
    );

    assert_eq!(
        read(7).list_f64("l").unwrap(),
        [Some(vec![Some(1.0), Some(2.0)]), Some(vec![]), None]
    );
}

#[test]
fn types_and_codecs_outside_the_subset_are_refused_by_name() {
    if !have_pyarrow() {
        return;
    }
    let cases = [
        ("struct", "{'x': 1.0}"),
        ("timestamp", "pa.array([1], pa.timestamp('ms'))"),
        ("date", "pa.array([1], pa.date32())"),
        ("uint64", "pa.array([2**64 - 1], pa.uint64())"),
        ("list_int", "pa.array([[1]], pa.list_(pa.int64()))"),
        ("binary", "pa.array([b'\\xff'], pa.binary(1))"),
    ];
    let paths: Vec<_> = cases
        .iter()
        .map(|(n, _)| tmp_path(&format!("refused_{n}.parquet")))
        .collect();
    let mut script = String::from("import sys\nimport pyarrow as pa, pyarrow.parquet as pq\n");
    for (i, (_, column)) in cases.iter().enumerate() {
        let column = if column.starts_with('{') {
            format!("[{column}]")
        } else {
            column.to_string()
        };
        script += &format!(
            "pq.write_table(pa.table({{'id': ['a'], 'x': {column}}}), sys.argv[{}])\n",
            i + 1
        );
    }
    let brotli = tmp_path("refused_brotli.parquet");
    let lz4 = tmp_path("refused_lz4.parquet");
    script += "pq.write_table(pa.table({'x': [1.0]}), sys.argv[-2], compression='brotli')\n";
    script += "pq.write_table(pa.table({'x': [1.0]}), sys.argv[-1], compression='lz4')\n";
    let mut refs: Vec<&std::path::Path> = paths.iter().map(|p| p.as_path()).collect();
    refs.extend([brotli.as_path(), lz4.as_path()]);
    python(&script, &refs);

    for ((name, _), path) in cases.iter().zip(&paths) {
        let bytes = std::fs::read(path).unwrap();
        match Table::from_parquet(&bytes) {
            Err(TableError::Unsupported(msg)) => {
                assert!(msg.contains("\"x\""), "{name}: {msg}")
            }
            other => panic!("{name}: {other:?}"),
        }
        // The column a command needs is still there.
        let ids = Table::from_parquet_columns(&bytes, &["id"]).unwrap();
        assert_eq!(ids.utf8("id").unwrap(), [s("a")], "{name}");
    }
    for path in [&brotli, &lz4] {
        let got = Table::from_parquet(&std::fs::read(path).unwrap());
        assert!(
            matches!(got, Err(TableError::Unsupported(_))),
            "{}: {got:?}",
            path.display()
        );
    }
}

/// A table shaped like MIA's `image_metadata_filtered_processed.parquet`
/// as pandas writes it: defaults (snappy, dictionaries), the id as index,
/// ints that became doubles through NaN, object bools with None, lists,
/// two row groups.
const PY_MIA: &str = r#"
import sys, math
import pandas as pd, pyarrow.parquet as pq
n = 2500
cams = [("apple", "iphone 12", "perspective"), ("gopro", "hero8", "fisheye"), (None, None, "spherical")]
rows = []
for i in range(n):
    make, model, ctype = cams[(i // 40) % 3]
    rows.append({
        "id": str(100000000000000 + i * 7919),
        "height": 3000, "width": 4000,
        "camera_parameters": None if ctype == "spherical" else [0.8, -0.01, 0.002 * (i % 5)],
        "camera_type": ctype,
        "captured_at": 1600000000000 + i * 1000,
        "computed_compass_angle": None if i % 23 == 0 else (i * 7.3) % 360,
        "sequence": f"seq{i // 40:05d}",
        "make": make, "model": model,
        "is_pano": ctype == "spherical",
        "exif_orientation": None if i % 11 == 0 else 1 + i % 8,
        "computed_geometry.coordinates": None if i % 23 == 0 else [13.19 + i * 1e-6, 55.7 - i * 1e-6],
    })
df = pd.DataFrame(rows).set_index("id", drop=False)
df.index.name = None
assert df["exif_orientation"].dtype == "float64"
df.to_parquet(sys.argv[1], row_group_size=1000)
m = pq.ParquetFile(sys.argv[1]).metadata
print("groups", m.num_row_groups, m.row_group(0).column(0).compression)
"#;

#[test]
fn our_reader_reads_a_mia_metadata_table_from_pandas() {
    if !have_pyarrow() {
        return;
    }
    let path = tmp_path("mia_metadata.parquet");
    let out = python(PY_MIA, &[&path]);
    assert!(out.contains("groups 3 SNAPPY"), "{out}");
    let bytes = std::fs::read(&path).unwrap();
    let t = Table::from_parquet(&bytes).unwrap();
    assert_eq!(t.num_rows(), 2500);
    assert!(t.metadata_value("pandas").is_some());
    let ids = t.utf8("id").unwrap();
    let last = format!("{}", 100_000_000_000_000u64 + 2499 * 7919);
    assert_eq!(ids[2499].as_deref(), Some(last.as_str()));
    assert_eq!(t.utf8("__index_level_0__").unwrap(), ids);
    assert_eq!(t.int64("captured_at").unwrap()[1], Some(1_600_000_001_000));
    // Ints with missing rows are doubles; pyarrow stores pandas' NaN as null.
    let orient = t.float64("exif_orientation").unwrap();
    assert_eq!(orient[..2], [None, Some(2.0)]);
    let heading = t.float64("computed_compass_angle").unwrap();
    assert_eq!(heading[..2], [None, Some(7.3)]);
    assert_eq!(t.bool("is_pano").unwrap()[80], Some(true));
    let (make, ctype) = (t.utf8("make").unwrap(), t.utf8("camera_type").unwrap());
    assert_eq!(
        (make[0].as_deref(), ctype[40].as_deref()),
        (Some("apple"), Some("fisheye"))
    );
    assert_eq!(make[80], None);
    let params = t.list_f64("camera_parameters").unwrap();
    assert_eq!(params[1], Some(vec![Some(0.8), Some(-0.01), Some(0.002)]));
    assert_eq!(params[80], None);
    let coords = t.list_f64("computed_geometry.coordinates").unwrap();
    assert_eq!(coords[0], None);
    assert_eq!(coords[1], Some(vec![Some(13.19 + 1e-6), Some(55.7 - 1e-6)]));

    // What `mapit stats` and `mapit site` ask for.
    let some = Table::from_parquet_columns(&bytes, &["model", "make", "nope", "make"]).unwrap();
    assert_eq!(some.column_names().collect::<Vec<_>>(), ["model", "make"]);
    assert_eq!(some.utf8("make").unwrap(), make);
    assert_eq!(some.num_rows(), 2500);
    assert_eq!(Table::parquet_num_rows(&bytes), Ok(2500));
}

#[test]
fn our_files_use_dictionaries_where_they_pay_and_several_row_groups() {
    if !have_pyarrow() {
        return;
    }
    let n = 3000;
    let t = Table::new(vec![
        Column::utf8(
            "id",
            (0..n)
                .map(|i| Some(format!("{}", 500_000_000_000 + i * 7919)))
                .collect(),
        ),
        Column::utf8(
            "sequence_id",
            (0..n)
                .map(|i| Some(format!("sequence-{:04}", i / 40)))
                .collect(),
        ),
        Column::int64("height", (0..n).map(|i| Some(3000 + i % 2)).collect()),
        Column::float64(
            "lon",
            (0..n).map(|i| Some(13.0 + i as f64 * 1e-7)).collect(),
        ),
        Column::bool(
            "is_pano",
            (0..n).map(|i| (i % 9 != 0).then_some(i % 2 == 0)).collect(),
        ),
    ])
    .unwrap();
    let path = tmp_path("dictionaries.parquet");
    std::fs::write(&path, t.to_parquet_with_row_groups(1000)).unwrap();
    let out = python(
        r#"
import sys
import pyarrow.parquet as pq, pandas as pd
f = pq.ParquetFile(sys.argv[1])
m = f.metadata
assert m.num_row_groups == 3 and m.num_rows == 3000, m
for g in range(3):
    rg = m.row_group(g)
    assert rg.num_rows == 1000
    print("dict", g, *(int(rg.column(c).has_dictionary_page) for c in range(rg.num_columns)))
    assert all(rg.column(c).compression == "SNAPPY" for c in range(rg.num_columns))
df = pd.read_parquet(sys.argv[1])
print(df.dtypes)
assert pd.api.types.is_string_dtype(df["id"]) and pd.api.types.is_string_dtype(df["sequence_id"])
assert df["height"].dtype == "int64" and df["lon"].dtype == "float64"
# Booleans with nulls are objects, as for pandas' own files.
assert df["is_pano"].dtype == object
assert df["id"][2999] == str(500000000000 + 2999 * 7919)
assert df["sequence_id"][1999] == "sequence-0049"
assert df["height"].tolist()[:3] == [3000, 3001, 3000]
assert df["lon"][1000] == 13.0 + 1000 * 1e-7
assert df["is_pano"].isna().sum() == 334
print("OK")
"#,
        &[&path],
    );
    assert!(out.trim_end().ends_with("OK"), "{out}");
    // Repeated sequence ids and heights: a dictionary; unique ids and
    // coordinates: plain; booleans are bit-packed anyway.
    for g in 0..3 {
        assert!(out.contains(&format!("dict {g} 0 1 1 0 0")), "{out}");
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
