use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};
use mapit_table::{Column, Table};
fn s(v: &str) -> Option<String> { Some(v.to_owned()) }
fn main() {
    let t = Table::new(vec![
        Column::utf8("id", vec![s("1"), None, s(""), s("Zürich — 東京 🚲"), s("x")]),
        Column::int64("captured_at", vec![Some(i64::MIN), Some(-1), None, Some(0), Some(i64::MAX)]),
        Column::float64("compass_angle", vec![Some(0.5), None, Some(-0.0), Some(f64::INFINITY), Some(1e-300)]),
        Column::bool("is_pano", vec![Some(true), Some(false), None, Some(true), None]),
        Column::list_f64("geometry.coordinates", vec![Some(vec![Some(2.35), Some(48.85)]), None, Some(vec![]), Some(vec![None, Some(1.0), None]), Some(vec![Some(-1.5)])]),
    ]).unwrap();
    let bytes = t.to_parquet();
    let seen: Arc<Mutex<BTreeMap<String, usize>>> = Default::default();
    let s2 = seen.clone();
    std::panic::set_hook(Box::new(move |info| {
        let loc = info.location().map(|l| format!("{}:{}", l.file(), l.line())).unwrap_or_default();
        let msg = info.payload().downcast_ref::<String>().cloned().or_else(|| info.payload().downcast_ref::<&str>().map(|s| s.to_string())).unwrap_or_default();
        *s2.lock().unwrap().entry(format!("{loc} {msg}")).or_default() += 1;
    }));
    let mut state = 0x2545_F491_4F6C_DD1Du64;
    let mut next = move || { state ^= state << 13; state ^= state >> 7; state ^= state << 17; state };
    let mut errs = 0;
    for _ in 0..20_000 {
        let mut b = bytes.clone();
        for _ in 0..1 + next() % 4 { let i = (next() % b.len() as u64) as usize; b[i] ^= 1 << (next() % 8); }
        if Table::from_parquet(&b).is_err() { errs += 1; }
    }
    for i in 0..bytes.len() { for v in [0x00, 0xFF, 0x80] { let mut b = bytes.clone(); b[i] = v; let _ = Table::from_parquet(&b); } }
    println!("len {} errors {errs}", bytes.len());
    for (k, v) in seen.lock().unwrap().iter() { println!("{v:6} {k}"); }
}
