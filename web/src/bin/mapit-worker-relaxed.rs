//! The Mapper Web Worker built with relaxed SIMD (the `relaxed-simd`
//! feature; `src/worker/script.rs` says which browsers get it). The same
//! program as `mapit-worker`.

fn main() {
    mapit_web::start_worker();
}
