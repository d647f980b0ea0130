//! Escaping for the three places a string from a dataset ends up: HTML text
//! and attributes, file names (and so URL path segments), and URL query or
//! fragment components.
//!
//! Every id, camera make and model, place and split name comes from files
//! someone else wrote (Mapillary's API, a split file), so none of them is
//! trusted: a make of `<script>` must print as text, and an id of
//! `../../index` must not write outside the site.

use std::borrow::Cow;
use std::fmt::Write;

use mapit_core::fnv::fnv1a;

/// Escapes `&`, `<`, `>`, `"` and `'`, which makes the result safe both as
/// HTML text and inside a quoted attribute value.
pub fn html(s: &str) -> Cow<'_, str> {
    if !s.contains(['&', '<', '>', '"', '\'']) {
        return Cow::Borrowed(s);
    }
    let mut out = String::with_capacity(s.len() + 16);
    for ch in s.chars() {
        match ch {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    Cow::Owned(out)
}

/// Longest slug kept verbatim; longer ones are cut and suffixed with a hash,
/// so a file name stays well under the usual 255-byte limit even with the
/// `.preview.png` style suffixes added to it.
const MAX_SLUG: usize = 120;

/// A file-name-safe, URL-path-safe and injective form of `s`.
///
/// ASCII letters, digits, `-` and `_` are kept, and `.` where it is not the
/// first character (so no slug is `.`, `..` or a hidden file); every other
/// byte becomes `~XX` (upper-case hex), `~` included, so two different
/// strings never share a slug. Mapillary ids (digits) and MIA's place names
/// (`new_york`) come out unchanged. Slugs longer than 120 bytes are cut to
/// 100 and suffixed with `~h` and a 64-bit FNV-1a hash of the whole string.
pub fn slug(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for (i, b) in s.bytes().enumerate() {
        let keep = b.is_ascii_alphanumeric() || b == b'-' || b == b'_' || (b == b'.' && i > 0);
        if keep {
            out.push(b as char);
        } else {
            let _ = write!(out, "~{b:02X}");
        }
    }
    if out.is_empty() {
        return "~".to_string();
    }
    if out.len() > MAX_SLUG {
        // Cut on a char boundary (the slug is ASCII, so any index is one),
        // but never inside a `~XX` escape.
        let mut cut = 100;
        while out.as_bytes()[cut - 1] == b'~' || (cut >= 2 && out.as_bytes()[cut - 2] == b'~') {
            cut -= 1;
        }
        out.truncate(cut);
        let _ = write!(out, "~h{:016x}", fnv1a(s.as_bytes()));
    }
    out
}

/// Percent-encodes everything but RFC 3986's unreserved characters, for a
/// value placed in a URL query or fragment (`?pKey=<id>`, `#image=<id>`).
pub fn url_component(s: &str) -> Cow<'_, str> {
    let unreserved = |b: u8| b.is_ascii_alphanumeric() || matches!(b, b'-' | b'_' | b'.' | b'~');
    if s.bytes().all(unreserved) {
        return Cow::Borrowed(s);
    }
    Cow::Owned(mapit_core::url::encode_form_value(s))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn html_escapes_markup_and_quotes() {
        assert_eq!(html("plain text 123"), "plain text 123");
        assert!(matches!(html("plain"), Cow::Borrowed(_)));
        assert_eq!(
            html(r#"<script>alert("x")</script>"#),
            "&lt;script&gt;alert(&quot;x&quot;)&lt;/script&gt;"
        );
        assert_eq!(html("Tom & Jerry's"), "Tom &amp; Jerry&#39;s");
        // Already-escaped text is escaped again: it is data, not markup.
        assert_eq!(html("&amp;"), "&amp;amp;");
        assert_eq!(html("Zürich ✓"), "Zürich ✓");
    }

    #[test]
    fn slugs_are_safe_and_injective() {
        assert_eq!(slug("1234567890123456"), "1234567890123456");
        assert_eq!(slug("new_york"), "new_york");
        assert_eq!(slug("a.b-c"), "a.b-c");
        assert_eq!(slug("../../etc"), "~2E.~2F..~2Fetc");
        assert_eq!(slug(".hidden"), "~2Ehidden");
        assert_eq!(slug(""), "~");
        assert_eq!(slug("a b"), "a~20b");
        assert_eq!(slug("a~20b"), "a~7E20b");
        assert_eq!(slug("ü"), "~C3~BC");
        for s in ["../x", "a/b", "a\\b", "<x>", "a?b#c", "a%20"] {
            let t = slug(s);
            assert!(!t.contains(['/', '\\', '?', '#', '%', '<', '>']), "{t}");
            assert!(!t.starts_with('.'));
        }
        let long_a = "x".repeat(300);
        let long_b = format!("{}y", "x".repeat(299));
        let (a, b) = (slug(&long_a), slug(&long_b));
        assert!(a.len() <= MAX_SLUG && b.len() <= MAX_SLUG);
        assert_ne!(a, b);
        // A long string of escapes is never cut inside an escape.
        let s = slug(&"/".repeat(200));
        let head = s.split("~h").next().unwrap();
        assert!(
            head.len().is_multiple_of(3) && head.starts_with("~2F"),
            "{s}"
        );
    }

    #[test]
    fn url_components_percent_encode() {
        assert_eq!(url_component("1234"), "1234");
        assert_eq!(url_component("a b&c=d#e"), "a%20b%26c%3Dd%23e");
        assert_eq!(url_component("é"), "%C3%A9");
    }
}
