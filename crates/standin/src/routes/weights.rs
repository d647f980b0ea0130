//! Model weights at Hugging Face-shaped paths: the Hub's `resolve/` URLs
//! (the file, or a redirect to the CDN on another origin: `crate::hf`) and
//! the CDN's own, both answering `Range` requests as RFC 9110 writes them
//! unless the `ranges` mode is off.

use crate::http::{Request, Response};
use crate::state::State;

/// `/hf-cdn/…`, where the Hub's redirects point.
pub(super) fn cdn(state: &State, rest: &str, req: &Request) -> Response {
    let r = crate::hf::cdn_path(rest, req).and_then(|rest| {
        let bytes = weights_file(state, &rest)?;
        let mut r = serve_bytes(state, &bytes, req);
        crate::hf::cdn_headers(&mut r, &bytes, &rest);
        Ok(r)
    });
    r.unwrap_or_else(|e| e)
}

/// `/hf/{owner}/{repo}/resolve/{revision}/{path}`, as Hugging Face serves
/// a repository's files: from `{weights}/{owner}/{repo}/{path}`, with
/// `Range` requests answered 206 (one range: `bytes=a-b`, `bytes=a-`,
/// `bytes=-n`) unless [`crate::Modes::ranges`] is off, when the whole file
/// comes back with 200 as from a server that ignores the header. HEAD gets
/// the same headers without the body. In the Hub's redirect modes
/// (`crate::hf`) the answer is a 302 to the CDN instead.
pub(super) fn resolve(state: &State, rest: &str, req: &Request) -> Response {
    let bytes = match weights_file(state, rest) {
        Ok(b) => b,
        Err(r) => return r,
    };
    if let Some(r) = crate::hf::resolve(state, rest, &bytes) {
        return r;
    }
    serve_bytes(state, &bytes, req)
}

/// The file `{owner}/{repo}/resolve/{revision}/{path}` names, or the 404.
fn weights_file(state: &State, rest: &str) -> Result<Vec<u8>, Response> {
    let Some(dir) = &state.data.weights else {
        return Err(Response::text(
            404,
            "stand-in: no weights folder (Options::weights)",
        ));
    };
    let parts: Vec<&str> = rest.splitn(5, '/').collect();
    let [owner, repo, "resolve", _revision, file] = parts.as_slice() else {
        return Err(Response::text(404, "Entry not found"));
    };
    if [owner, repo].iter().any(|p| p.contains("..")) || file.split('/').any(|p| p == "..") {
        return Err(Response::text(400, "bad path"));
    }
    std::fs::read(dir.join(owner).join(repo).join(file))
        .map_err(|_| Response::text(404, "Entry not found"))
}

/// A file's bytes as answer to `req`: whole, or the range asked for.
fn serve_bytes(state: &State, bytes: &[u8], req: &Request) -> Response {
    let total = bytes.len() as u64;
    let ranges = state.modes.lock().expect("modes").ranges;
    let range = req.header("range").filter(|_| ranges);
    let mut r = match range.map(|h| parse_range(h, total)) {
        None => Response::new(200, "application/octet-stream", bytes.to_vec()),
        Some(Some((a, b))) => {
            let mut r = Response::new(
                206,
                "application/octet-stream",
                bytes[a as usize..=b as usize].to_vec(),
            );
            r.headers
                .push(("Content-Range", format!("bytes {a}-{b}/{total}")));
            r
        }
        Some(None) => {
            let mut r = Response::text(416, "Range Not Satisfiable");
            r.headers
                .push(("Content-Range", format!("bytes */{total}")));
            r
        }
    };
    if ranges {
        r.headers.push(("Accept-Ranges", "bytes".into()));
    }
    if req.method == "HEAD" {
        r.head_length = Some(r.body.len() as u64);
        r.body.clear();
    }
    r
}

/// One `bytes=` range of a `total`-byte file, as inclusive offsets; `None`
/// when it cannot be satisfied.
fn parse_range(header: &str, total: u64) -> Option<(u64, u64)> {
    let spec = header.trim().strip_prefix("bytes=")?;
    let (a, b) = spec.split_once('-')?;
    let (a, b) = match (a.trim(), b.trim()) {
        ("", n) => {
            let n: u64 = n.parse().ok()?;
            (total.checked_sub(n.min(total))?, total.checked_sub(1)?)
        }
        (a, "") => (a.parse().ok()?, total.checked_sub(1)?),
        (a, b) => (
            a.parse().ok()?,
            b.parse::<u64>().ok()?.min(total.checked_sub(1)?),
        ),
    };
    (a <= b && b < total).then_some((a, b))
}

#[cfg(test)]
mod tests {
    use super::parse_range;

    #[test]
    fn ranges_are_read_as_rfc_9110_writes_them() {
        assert_eq!(parse_range("bytes=0-99", 1000), Some((0, 99)));
        assert_eq!(parse_range("bytes=990-", 1000), Some((990, 999)));
        assert_eq!(parse_range("bytes=-10", 1000), Some((990, 999)));
        // A suffix longer than the file is the whole file; an end past it
        // is cut at the end.
        assert_eq!(parse_range("bytes=-5000", 1000), Some((0, 999)));
        assert_eq!(parse_range("bytes=900-5000", 1000), Some((900, 999)));
        for bad in [
            "bytes=1000-",
            "bytes=5-2",
            "items=0-1",
            "bytes=x-y",
            "bytes=-0",
        ] {
            assert_eq!(parse_range(bad, 1000), None, "{bad}");
        }
        assert_eq!(parse_range("bytes=0-0", 0), None);
    }
}
