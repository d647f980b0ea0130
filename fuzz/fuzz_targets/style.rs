//! Style TOML: any text gives a validated `Style` or a `StyleError`.
#![no_main]

use libfuzzer_sys::fuzz_target;
use mapit_bev::Style;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = Style::from_toml(text);
    }
});
