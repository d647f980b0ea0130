//! File size and write/read times of a 10,000-row table shaped like MIA's
//! `image_metadata.parquet` (the widest table a dataset carries).
//!
//! ```text
//! cargo run --release -p mapit-table --example bench_table [-- ROWS RUNS [OUT.parquet]]
//! ```
//!
//! With `OUT.parquet` it also saves the file, e.g. to compare with what
//! pyarrow makes of the same table.
//!
//! Prints the median of `RUNS` (default 21) timings of each operation, so a
//! noisy machine shifts the figures less than single runs would. The data
//! is synthetic but has the shapes that decide Parquet sizes: unique numeric
//! ids, long unique signed URLs, sequence ids shared by runs of ~40 images,
//! a handful of camera makes/models/types, increasing capture times, short
//! coordinate lists, and a few percent nulls where Mapillary leaves fields
//! out.

use std::time::{Duration, Instant};

use mapit_table::{Column, Table};

/// A deterministic xorshift generator, so every run measures the same bytes.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }

    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// True with probability `p`.
    fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }

    fn token(&mut self, len: usize) -> String {
        const ALPHABET: &[u8] = b"abcdefghijklmnopqrstuvwxyz0123456789";
        (0..len)
            .map(|_| ALPHABET[(self.next() % ALPHABET.len() as u64) as usize] as char)
            .collect()
    }
}

fn image_metadata(n: usize) -> Table {
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let cameras = [
        ("apple", "iphone 12", "perspective", 0.78),
        ("gopro", "hero8 black", "fisheye", 0.52),
        ("samsung", "sm-g991b", "perspective", 0.81),
        ("ricoh", "theta z1", "spherical", 0.5),
        ("garmin", "virb 360", "equirectangular", 0.5),
    ];
    let mut cols: Vec<Vec<Option<String>>> = vec![Vec::new(); 10];
    let (mut ints, mut floats, mut lists, mut bools) = (
        vec![Vec::new(); 4],
        vec![Vec::new(); 9],
        vec![Vec::new(); 4],
        Vec::with_capacity(n),
    );
    let (mut sequence, mut camera, mut t, mut lon, mut lat) =
        (rng.token(22), 0usize, 1_600_000_000_000i64, 13.19, 55.70);
    for i in 0..n {
        if i % 40 == 0 {
            sequence = rng.token(22);
            camera = (rng.next() % cameras.len() as u64) as usize;
            t += 86_400_000 * (1 + (rng.next() % 30) as i64);
            lon = 13.15 + rng.unit() * 0.1;
            lat = 55.68 + rng.unit() * 0.05;
        }
        let (make, model, ctype, focal) = cameras[camera];
        t += 1000 + (rng.next() % 2000) as i64;
        lon += (rng.unit() - 0.5) * 1e-4;
        lat += (rng.unit() - 0.5) * 1e-4;
        let id = (100_000_000_000_000 + rng.next() % 900_000_000_000_000).to_string();
        let has_sfm = !rng.chance(0.05);
        let heading = rng.unit() * 360.0;
        let url = |size: &str, rng: &mut Rng| {
            Some(format!(
                "https://scontent-arn2-1.xx.fbcdn.net/m1/v/t6/{}.jpg?stp=s{size}x{size}&ccb=10-5&oh=00_{}&oe={:X}&_nc_sid=201bca",
                rng.token(120),
                rng.token(40),
                rng.next() >> 32
            ))
        };
        let strings = [
            Some(id),
            Some(ctype.to_owned()),
            url("2048", &mut rng),
            url("4032", &mut rng),
            Some(sequence.clone()),
            Some(make.to_owned()),
            Some(model.to_owned()),
            has_sfm.then(|| rng.token(16)),
            has_sfm.then(|| rng.token(80)),
            Some(format!("user{}", camera * 7 + 3)),
        ];
        for (c, v) in cols.iter_mut().zip(strings) {
            c.push(v);
        }
        ints[0].push(Some(3000));
        ints[1].push(Some(4000));
        ints[2].push(Some(t));
        ints[3].push((!rng.chance(0.02)).then_some(1 + (rng.next() % 8) as i64));
        let sfm = |v: f64| has_sfm.then_some(v);
        let row = [
            Some(heading),
            Some(20.0 + rng.unit() * 10.0),
            sfm(heading + rng.unit() - 0.5),
            sfm(18.0 + rng.unit() * 10.0),
            Some(rng.unit()),
            Some(lon),
            Some(lat),
            sfm(lon + (rng.unit() - 0.5) * 1e-5),
            sfm(lat + (rng.unit() - 0.5) * 1e-5),
        ];
        for (c, v) in floats.iter_mut().zip(row) {
            c.push(v);
        }
        lists[0].push((ctype != "spherical").then(|| vec![Some(focal), Some(-0.01), Some(0.002)]));
        lists[1].push(has_sfm.then(|| (0..3).map(|_| Some(rng.unit() - 0.5)).collect()));
        lists[2].push(Some(vec![Some(lon), Some(lat)]));
        lists[3].push(has_sfm.then(|| vec![floats[7][i], floats[8][i]]));
        bools.push(Some(ctype == "spherical" || ctype == "equirectangular"));
    }
    let mut s = cols.into_iter();
    let mut i = ints.into_iter();
    let mut f = floats.into_iter();
    let mut l = lists.into_iter();
    let mut s = |name: &str| Column::utf8(name, s.next().unwrap());
    let mut i = |name: &str| Column::int64(name, i.next().unwrap());
    let mut f = |name: &str| Column::float64(name, f.next().unwrap());
    let mut l = |name: &str| Column::list_f64(name, l.next().unwrap());
    // Columns in the order MIA's files have them.
    let columns = vec![
        s("id"),
        i("height"),
        i("width"),
        l("camera_parameters"),
        s("camera_type"),
        i("captured_at"),
        f("compass_angle"),
        f("altitude"),
        f("computed_compass_angle"),
        f("computed_altitude"),
        l("computed_rotation"),
        s("thumb_2048_url"),
        s("thumb_original_url"),
        s("sequence"),
        s("make"),
        s("model"),
        Column::bool("is_pano", bools),
        f("quality_score"),
        i("exif_orientation"),
        l("geometry.coordinates"),
        l("computed_geometry.coordinates"),
        s("sfm_cluster.id"),
        s("sfm_cluster.url"),
        s("creator.username"),
        f("geometry.long"),
        f("geometry.lat"),
        f("computed_geometry.long"),
        f("computed_geometry.lat"),
    ];
    Table::new(columns).expect("consistent columns")
}

fn median(mut f: impl FnMut(), runs: usize) -> Duration {
    let mut times: Vec<Duration> = (0..runs)
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed()
        })
        .collect();
    times.sort();
    times[runs / 2]
}

fn ms(d: Duration) -> String {
    format!("{:.2} ms", d.as_secs_f64() * 1e3)
}

fn main() {
    let mut args = std::env::args().skip(1);
    let rows: usize = args.next().map_or(10_000, |a| a.parse().expect("ROWS"));
    let runs: usize = args.next().map_or(21, |a| a.parse().expect("RUNS"));
    let table = image_metadata(rows);
    let bytes = table.to_parquet();
    if let Some(out) = args.next() {
        std::fs::write(&out, &bytes).expect("write OUT.parquet");
    }
    assert_eq!(
        Table::from_parquet(&bytes).expect("reads its own file"),
        table
    );
    println!(
        "image_metadata-like table: {rows} rows, {} columns; median of {runs} runs",
        table.num_columns()
    );
    println!("file size   {} bytes", bytes.len());
    println!(
        "write       {}",
        ms(median(
            || {
                std::hint::black_box(table.to_parquet());
            },
            runs
        ))
    );
    println!(
        "read        {}",
        ms(median(
            || {
                std::hint::black_box(Table::from_parquet(&bytes).unwrap());
            },
            runs
        ))
    );
    // What `mapit stats` reads of this table.
    let stats_columns = ["make", "model", "camera_type"];
    println!(
        "read 3 col. {}",
        ms(median(
            || {
                std::hint::black_box(Table::from_parquet_columns(&bytes, &stats_columns).unwrap());
            },
            runs
        ))
    );
}
