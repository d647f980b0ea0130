//! Percent-encoding, once for every client.
//!
//! The data engine (ureq) and the browser app (fetch) build their URLs and
//! form bodies by hand, so that a request is the same bytes from both; this
//! module is the one encoder they share.

/// Percent-encodes a query value, keeping RFC 3986 unreserved characters and
/// `,` and `:` (legal in a query, and what Mapillary's own examples show for
/// `bbox=` and `fields=`).
pub fn encode_query_value(v: &str) -> String {
    encode(v, b"-_.~,:")
}

/// Percent-encodes a value of an `application/x-www-form-urlencoded` body
/// (or a strict query value): only the unreserved characters stay, so `,`,
/// `:`, `;` and spaces are escaped — what Overpass' `data=` and Nominatim's
/// `city=` receive.
pub fn encode_form_value(v: &str) -> String {
    encode(v, b"-_.~")
}

fn encode(v: &str, keep: &[u8]) -> String {
    const HEX: &[u8; 16] = b"0123456789ABCDEF";
    let mut out = String::with_capacity(v.len());
    for b in v.bytes() {
        if b.is_ascii_alphanumeric() || keep.contains(&b) {
            out.push(b as char);
        } else {
            out.push('%');
            out.push(HEX[usize::from(b >> 4)] as char);
            out.push(HEX[usize::from(b & 15)] as char);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn query_values_keep_commas_and_colons() {
        assert_eq!(encode_query_value("a,b:c"), "a,b:c");
        assert_eq!(encode_query_value("a b&c=d/é"), "a%20b%26c%3Dd%2F%C3%A9");
    }

    #[test]
    fn form_values_escape_everything_reserved() {
        assert_eq!(
            encode_form_value("way(1,2);out:json"),
            "way%281%2C2%29%3Bout%3Ajson"
        );
        assert_eq!(encode_form_value("Grand Junction"), "Grand%20Junction");
        assert_eq!(encode_form_value("AZaz09-_.~"), "AZaz09-_.~");
    }
}
