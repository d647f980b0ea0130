//! Writer → reader round trips, table validation, and the reader's
//! behaviour on damaged bytes. These need no Python.

mod common;

use common::sample;
use mapit_table::{Column, ColumnData, DataType, Table, TableError};

#[test]
fn every_type_round_trips() {
    let t = sample().with_metadata("mapit", "v1").with_metadata("k", "");
    let back = Table::from_parquet(&t.to_parquet()).unwrap();
    assert_eq!(back, t);
    assert_eq!(back.metadata_value("mapit"), Some("v1"));
    assert_eq!(
        back.column_names().collect::<Vec<_>>(),
        [
            "id",
            "captured_at",
            "compass_angle",
            "is_pano",
            "geometry.coordinates"
        ]
    );
}

#[test]
fn nan_and_negative_zero_keep_their_bits() {
    let t = Table::new(vec![Column::float64(
        "f",
        vec![Some(f64::NAN), Some(-0.0), None],
    )])
    .unwrap();
    let back = Table::from_parquet(&t.to_parquet()).unwrap();
    let v = back.float64("f").unwrap();
    assert!(v[0].unwrap().is_nan());
    assert_eq!(v[1].unwrap().to_bits(), (-0.0f64).to_bits());
    assert_eq!(v[2], None);
}

#[test]
fn empty_tables_round_trip() {
    let empty_cols = Table::new(vec![
        Column::utf8("a", vec![]),
        Column::list_f64("b", vec![]),
        Column::bool("c", vec![]),
    ])
    .unwrap();
    assert_eq!(
        Table::from_parquet(&empty_cols.to_parquet()).unwrap(),
        empty_cols
    );

    let no_cols = Table::new(vec![]).unwrap();
    assert_eq!(no_cols.num_rows(), 0);
    assert_eq!(Table::from_parquet(&no_cols.to_parquet()).unwrap(), no_cols);
}

#[test]
fn all_null_and_long_columns_split_into_pages() {
    // 300k rows are 2.4 MB of doubles alone: many pages per column chunk.
    let n = 300_000;
    let t = Table::new(vec![
        Column::float64("f", (0..n).map(|i| Some(i as f64)).collect()),
        Column::utf8(
            "s",
            (0..n)
                .map(|i| (i % 3 != 0).then(|| format!("row{i}")))
                .collect(),
        ),
        Column::list_f64(
            "l",
            (0..n)
                .map(|i| match i % 4 {
                    0 => None,
                    1 => Some(vec![]),
                    _ => Some(vec![Some(i as f64), None, Some(-(i as f64))]),
                })
                .collect(),
        ),
        Column::bool("b", (0..n).map(|i| Some(i % 5 == 0)).collect()),
    ])
    .unwrap();
    let bytes = t.to_parquet();
    assert_eq!(Table::from_parquet(&bytes).unwrap(), t);

    let nulls = Table::new(vec![Column::int64("n", vec![None; 1_200_000])]).unwrap();
    let bytes = nulls.to_parquet();
    // Run-length encoded levels, no values: far under a byte a row.
    assert!(
        bytes.len() < 8 * 1024,
        "all-null column is {} bytes",
        bytes.len()
    );
    assert_eq!(Table::from_parquet(&bytes).unwrap(), nulls);
}

#[test]
fn ten_thousand_rows_have_a_sane_size() {
    let n = 10_000;
    let t = Table::new(vec![
        Column::utf8(
            "id",
            (0..n)
                .map(|i| Some(format!("{}", 100_000_000_000u64 + i)))
                .collect(),
        ),
        Column::int64(
            "captured_at",
            (0..n).map(|i| Some(1_600_000_000_000 + i as i64)).collect(),
        ),
        Column::float64(
            "compass_angle",
            (0..n).map(|i| Some(i as f64 * 0.1)).collect(),
        ),
        Column::bool("is_pano", (0..n).map(|i| Some(i % 2 == 0)).collect()),
        Column::list_f64(
            "geometry.coordinates",
            (0..n)
                .map(|i| Some(vec![Some(i as f64), Some(-(i as f64))]))
                .collect(),
        ),
    ])
    .unwrap();
    let bytes = t.to_parquet();
    // Raw values: ids 12 B + 4 B length, 8 + 8 B, 1 bit, 2 × 8 B = 48 B/row;
    // snappy finds the repeats in ids and times that count up.
    let raw = n as usize * 48;
    eprintln!("10k rows: {} bytes ({raw} raw)", bytes.len());
    assert!(bytes.len() < raw * 3 / 4, "{} bytes", bytes.len());
    assert_eq!(Table::from_parquet(&bytes).unwrap(), t);
}

#[test]
fn several_row_groups_round_trip() {
    let t = sample().with_metadata("k", "v");
    for rows in [1, 2, 4, 5, 100] {
        let bytes = t.to_parquet_with_row_groups(rows);
        assert_eq!(
            Table::from_parquet(&bytes).unwrap(),
            t,
            "{rows} rows a group"
        );
        assert_eq!(Table::parquet_num_rows(&bytes), Ok(5));
    }
}

#[test]
fn named_columns_are_read_alone_in_the_order_asked() {
    let bytes = sample().to_parquet_with_row_groups(2);
    let t = Table::from_parquet_columns(
        &bytes,
        &["geometry.coordinates", "nope", "id", "geometry.coordinates"],
    )
    .unwrap();
    assert_eq!(
        t.column_names().collect::<Vec<_>>(),
        ["geometry.coordinates", "id"]
    );
    assert_eq!(t.num_rows(), 5);
    assert_eq!(t.column("id"), sample().column("id"));
    assert_eq!(
        t.column("geometry.coordinates"),
        sample().column("geometry.coordinates")
    );
    assert_eq!(
        t.int64("captured_at"),
        Err(TableError::NoSuchColumn("captured_at".into()))
    );
    let none = Table::from_parquet_columns(&bytes, &[]).unwrap();
    assert_eq!((none.num_columns(), none.num_rows()), (0, 0));
    assert_eq!(Table::parquet_num_rows(&bytes), Ok(5));
    assert_eq!(
        Table::parquet_num_rows(b"PAR1"),
        Err(TableError::Truncated("no room for a footer".into()))
    );
}

#[test]
fn table_new_checks_shape() {
    let err = Table::new(vec![
        Column::int64("a", vec![Some(1)]),
        Column::int64("b", vec![]),
    ])
    .unwrap_err();
    assert_eq!(
        err,
        TableError::LengthMismatch {
            name: "b".into(),
            len: 0,
            expected: 1
        }
    );
    let err = Table::new(vec![
        Column::int64("a", vec![Some(1)]),
        Column::utf8("a", vec![None]),
    ])
    .unwrap_err();
    assert_eq!(err, TableError::DuplicateColumn("a".into()));
}

#[test]
fn accessors_check_name_and_type() {
    let t = sample();
    assert_eq!(t.num_rows(), 5);
    assert_eq!(t.num_columns(), 5);
    assert_eq!(
        t.utf8("id").unwrap()[3].as_deref(),
        Some("Zürich — 東京 🚲")
    );
    assert_eq!(t.int64("captured_at").unwrap()[4], Some(i64::MAX));
    assert_eq!(t.bool("is_pano").unwrap()[2], None);
    assert_eq!(t.list_f64("geometry.coordinates").unwrap()[2], Some(vec![]));
    assert_eq!(t.float64("compass_angle").unwrap()[0], Some(0.5));
    assert_eq!(
        t.int64("id").unwrap_err(),
        TableError::WrongType {
            name: "id".into(),
            actual: DataType::Utf8,
            requested: DataType::Int64
        }
    );
    assert_eq!(
        t.utf8("nope").unwrap_err(),
        TableError::NoSuchColumn("nope".into())
    );
    let c = t.column("is_pano").unwrap();
    assert_eq!(c.data_type(), DataType::Bool);
    assert!(matches!(c.data(), ColumnData::Bool(v) if v.len() == 5));
    assert_eq!(DataType::ListFloat64.to_string(), "list<float64>");
}

#[test]
fn wrong_magic_and_truncation_are_typed_errors() {
    let bytes = sample().to_parquet();
    assert_eq!(
        Table::from_parquet(b""),
        Err(TableError::Truncated("file shorter than its magic".into()))
    );
    assert_eq!(
        Table::from_parquet(b"GIF89a...."),
        Err(TableError::BadMagic)
    );
    let mut other = bytes.clone();
    other[0] = b'X';
    assert_eq!(Table::from_parquet(&other), Err(TableError::BadMagic));
    // Every proper prefix fails (the tail magic is gone), cleanly.
    for n in 0..bytes.len() {
        let err = Table::from_parquet(&bytes[..n]).unwrap_err();
        assert!(
            matches!(
                err,
                TableError::Truncated(_) | TableError::BadMagic | TableError::Corrupt(_)
            ),
            "prefix {n}: {err:?}"
        );
    }
    // A footer length pointing before the file start.
    let mut bad_len = bytes.clone();
    let at = bad_len.len() - 8;
    bad_len[at..at + 4].copy_from_slice(&u32::MAX.to_le_bytes());
    let err = Table::from_parquet(&bad_len).unwrap_err();
    assert!(
        matches!(err, TableError::Corrupt(_) | TableError::Truncated(_)),
        "{err:?}"
    );
    // Data cut out of the middle, footer kept.
    let footer_len = u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap()) as usize;
    let mut holed = bytes[..4].to_vec();
    holed.extend_from_slice(&bytes[bytes.len() - 8 - footer_len..]);
    assert!(Table::from_parquet(&holed).is_err());
}

#[test]
fn flipped_bytes_never_panic() {
    let bytes = sample().to_parquet();
    // Deterministic xorshift, so a failure reproduces.
    let mut state = 0x2545_F491_4F6C_DD1Du64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let mut errors = 0;
    for _ in 0..20_000 {
        let mut b = bytes.clone();
        for _ in 0..1 + next() % 4 {
            let i = (next() % b.len() as u64) as usize;
            b[i] ^= 1 << (next() % 8);
        }
        if Table::from_parquet(&b).is_err() {
            errors += 1;
        }
    }
    // Most flips hit values (still a valid file); many hit structure.
    assert!(
        errors > 1000,
        "only {errors} of 20000 damaged files were rejected"
    );
    for i in 0..bytes.len() {
        for v in [0x00, 0xFF, 0x80] {
            let mut b = bytes.clone();
            b[i] = v;
            let _ = Table::from_parquet(&b);
        }
    }
}
