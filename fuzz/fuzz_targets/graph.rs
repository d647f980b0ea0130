//! Graph API v4 answers: any body, with a success or an error status, gives
//! entities or a classified `ApiError`, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use mapit_mapillary::graph::{classify_error, parse_image, parse_image_ids, parse_image_list};

fuzz_target!(|data: &[u8]| {
    let _ = parse_image(200, data, None);
    let _ = parse_image(200, data, Some("135511895288847"));
    let _ = parse_image_list(200, data);
    let _ = parse_image_ids(200, data);
    for status in [400, 403, 404, 429, 500] {
        let e = classify_error(status, data);
        let _ = (e.class(), e.is_retryable(), e.to_string());
    }
});
