//! Which build of the worker the page starts. WebAssembly has no run-time
//! feature test inside a module (a module that uses an instruction the
//! browser lacks does not load at all), so the worker is built four
//! times: with SIMD128, which every current browser runs; with relaxed
//! SIMD too (`f32x4.relaxed_madd` in the matrix kernel: Chrome since 114;
//! not in Safari yet); and both again with threads (shared memory,
//! `src/worker/pool.rs`), which a page may only use when it is
//! cross-origin isolated (COOP/COEP). The page asks the browser to
//! validate a tiny module that uses relaxed SIMD, reads
//! `crossOriginIsolated`, and lists the builds it can run, best first;
//! the threaded builds need a nightly toolchain
//! (`scripts/threaded-worker.sh`) and may be missing from a `dist/`,
//! so the single-thread one is the fallback.

use js_sys::{Uint8Array, WebAssembly};

/// The SIMD128 worker trunk writes next to the page (`data-loader-shim`).
const SIMD_URL: &str = "./mapit-worker_loader.js";
/// The relaxed-SIMD worker (the `relaxed-simd` feature).
const RELAXED_URL: &str = "./mapit-worker-relaxed_loader.js";
/// The threaded SIMD128 worker (the `threads` feature).
const THREADS_URL: &str = "./mapit-worker-threads_loader.js";
/// The threaded relaxed-SIMD worker (`threads` and `relaxed-simd`).
const THREADS_RELAXED_URL: &str = "./mapit-worker-threads-relaxed_loader.js";

/// A module with one function, `() -> v128`, whose body is
/// `f32x4.relaxed_madd` (0xfd 0x105) of three zero constants.
#[rustfmt::skip]
const RELAXED_PROBE: &[u8] = &[
    0x00, 0x61, 0x73, 0x6d, 0x01, 0x00, 0x00, 0x00, // magic, version 1
    0x01, 0x05, 0x01, 0x60, 0x00, 0x01, 0x7b,       // types: () -> v128
    0x03, 0x02, 0x01, 0x00,                         // functions: one, of type 0
    0x0a, 0x3d, 0x01,                               // code: 61 bytes, one body
    0x3b, 0x00,                                     // 59 bytes, no locals
    0xfd, 0x0c, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, // v128.const 0
    0xfd, 0x0c, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0,
    0xfd, 0x0c, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0,
    0xfd, 0x85, 0x02,                               // f32x4.relaxed_madd
    0x0b,                                           // end
];

/// Whether this browser runs WebAssembly relaxed SIMD.
pub fn has_relaxed_simd() -> bool {
    WebAssembly::validate(&Uint8Array::from(RELAXED_PROBE).into()).unwrap_or(false)
}

/// Whether this page may share memory with its workers (served with
/// COOP `same-origin` and COEP `require-corp` or `credentialless`).
pub fn is_cross_origin_isolated() -> bool {
    js_sys::Reflect::get(&js_sys::global(), &"crossOriginIsolated".into())
        .ok()
        .and_then(|v| v.as_bool())
        .unwrap_or(false)
}

/// A build of the worker the page may start.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Build {
    /// Its loader script.
    pub url: &'static str,
    /// Why the model runs on one thread in it (`None`: threaded).
    pub one_thread: Option<&'static str>,
}

/// The worker builds this browser can run, best first.
pub(crate) fn builds() -> Vec<Build> {
    let relaxed = has_relaxed_simd();
    let isolated = is_cross_origin_isolated();
    let mut builds = Vec::with_capacity(2);
    if isolated {
        builds.push(Build {
            url: if relaxed {
                THREADS_RELAXED_URL
            } else {
                THREADS_URL
            },
            one_thread: None,
        });
    }
    builds.push(Build {
        url: if relaxed { RELAXED_URL } else { SIMD_URL },
        // Reached on an isolated page only when the threaded build did not
        // start: its script is missing.
        one_thread: Some(if isolated {
            "this site has no threaded build"
        } else {
            "threads need a cross-origin isolated page (COOP and COEP headers)"
        }),
    });
    builds
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_probe_sizes_its_sections_right() {
        // The code section's size and the body's size count the bytes
        // after them; the body ends the module.
        assert_eq!(RELAXED_PROBE.len(), 82);
        assert_eq!(usize::from(RELAXED_PROBE[20]), RELAXED_PROBE.len() - 21);
        assert_eq!(usize::from(RELAXED_PROBE[22]), RELAXED_PROBE.len() - 23);
        assert_eq!(RELAXED_PROBE.last(), Some(&0x0b));
    }
}
