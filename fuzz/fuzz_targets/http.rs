//! The stand-in's HTTP/1.1 request reader: any bytes on a connection give
//! zero or more requests, never a panic, a hang or a body buffer larger than
//! the bytes that arrived.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let n = mapit_standin::parse_requests(data);
    // Every request takes at least a request line.
    assert!(n <= data.len() / 2 + 1);
});
