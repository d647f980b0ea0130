//! Our reader reads what polars writes with its own (Rust) Parquet writer:
//! its default zstd and the other codecs, several row groups, its `item`
//! list naming, `large_string`/`large_list` columns.
//!
//! Skipped with a notice when python3/polars are missing, failing under
//! `CI` (`tests/run.sh` installs polars).

mod common;

use common::{big, have_polars, have_pyarrow, python, s, tmp_path, PY_BIG};
use mapit_table::Table;

#[test]
fn our_reader_reads_what_polars_writes() {
    if !have_pyarrow() || !have_polars() {
        return;
    }
    let dir = tmp_path("polars");
    std::fs::create_dir_all(&dir).unwrap();
    let script = format!(
        "import sys\nimport pyarrow as pa, pyarrow.parquet as pq, polars as pl\n{PY_BIG}{}",
        r#"
out = sys.argv[1]
df = pl.from_arrow(big(3000))
paths = [f"{out}/polars_default.parquet"]
df.write_parquet(paths[0])
for codec in ["zstd", "snappy", "gzip", "uncompressed"]:
    paths.append(f"{out}/polars_{codec}.parquet")
    df.write_parquet(paths[-1], compression=codec, row_group_size=700, data_page_size=300)
for p in paths:
    m = pq.ParquetFile(p).metadata
    print("file", p, m.num_row_groups, m.row_group(0).column(0).compression, m.created_by.split()[0])
small = pl.DataFrame({
    "id": ["a", None, "ü"],
    "n": pl.Series([1, None, -3], dtype=pl.Int64),
    "ok": [True, None, False],
    "l": pl.Series([[1.5, None], None, []], dtype=pl.List(pl.Float64)),
})
small.write_parquet(f"{out}/polars_small.parquet")
"#
    );
    let out = python(&script, &[&dir]);
    let want = big(3000);
    let mut files = 0;
    for line in out.lines().filter_map(|l| l.strip_prefix("file ")) {
        let [path, groups, codec, writer] = line.split(' ').collect::<Vec<_>>()[..] else {
            panic!("{line}")
        };
        // Written by polars itself, not through pyarrow.
        assert!(writer.to_lowercase().contains("polars"), "{line}");
        if path.ends_with("default.parquet") {
            assert_eq!(codec, "ZSTD", "{line}");
        } else {
            assert!(groups.parse::<usize>().unwrap() >= 2, "{line}");
        }
        let mut t = Table::from_parquet(&std::fs::read(path).unwrap())
            .unwrap_or_else(|e| panic!("{path}: {e}"));
        t.set_metadata(vec![]);
        assert_eq!(t, want, "{path}");
        files += 1;
    }
    assert_eq!(files, 5);

    let small =
        Table::from_parquet(&std::fs::read(dir.join("polars_small.parquet")).unwrap()).unwrap();
    assert_eq!(small.utf8("id").unwrap(), [s("a"), None, s("ü")]);
    assert_eq!(small.int64("n").unwrap(), [Some(1), None, Some(-3)]);
    assert_eq!(small.bool("ok").unwrap(), [Some(true), None, Some(false)]);
    assert_eq!(
        small.list_f64("l").unwrap(),
        [Some(vec![Some(1.5), None]), None, Some(vec![])]
    );
}
