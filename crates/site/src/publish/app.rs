//! The built browser app inside the site: copied into [`APP_DIR`] through
//! [`Output::put`], so unchanged files are left alone and the files of an
//! earlier app are swept with the rest of a run's stale files.
//!
//! The app's `_headers` (the COOP/COEP headers its page needs, in the
//! format Netlify and Cloudflare Pages read) only counts at a site's root,
//! so it is also written there with its paths moved under [`APP_DIR`]: the
//! site's own pages get no such headers (under COEP every cross-origin
//! file they show, map tiles included, would need CORS or CORP). That file
//! starts with [`HEADERS_MARK`]: one without it is the host's own, never
//! overwritten, and ours goes with the app when a run has none.

use std::path::Path;

use super::error::PublishError;
use super::output::Output;
use crate::urls::APP_DIR;

impl Output<'_> {
    /// Copies every file under `dir` (trunk's `dist/`) into the site's
    /// [`APP_DIR`]. Directories reached through a symbolic link are not
    /// walked, so a link cannot make the copy loop. Returns a warning where
    /// the site's root holds a `_headers` of its own, left as it is.
    pub fn copy_app(&self, dir: &Path) -> Result<Option<String>, PublishError> {
        let mut warning = None;
        let mut stack = vec![dir.to_path_buf()];
        while let Some(d) = stack.pop() {
            for e in self.list(&d)? {
                if e.is_dir {
                    stack.push(e.path);
                    continue;
                }
                let rel = e
                    .path
                    .strip_prefix(dir)
                    .ok()
                    .and_then(|r| r.to_str())
                    .ok_or_else(|| PublishError::AppFileName {
                        path: e.path.clone(),
                    })?
                    .replace(std::path::MAIN_SEPARATOR, "/");
                let bytes = self.read(&e.path)?;
                if rel == HEADERS_FILE {
                    let root = self.root().join(HEADERS_FILE);
                    match self.read(&root) {
                        Ok(theirs) if !is_ours(&theirs) => {
                            warning = Some(format!(
                                "{} is not mapit's: left as it is; add the rules of {APP_DIR}/{HEADERS_FILE} \
                                 under /{APP_DIR}/ for the app's threads",
                                root.display()
                            ))
                        }
                        _ => {
                            let text = String::from_utf8_lossy(&bytes);
                            self.put(HEADERS_FILE, under_app(&text).as_bytes())?;
                        }
                    }
                }
                self.put(&format!("{APP_DIR}/{rel}"), &bytes)?;
            }
        }
        Ok(warning)
    }

    /// Removes the root `_headers` an earlier run wrote for its app, where
    /// this run wrote none (a host's own file stays).
    pub(super) fn remove_stale_headers(&self) -> Result<usize, PublishError> {
        let p = self.root().join(HEADERS_FILE);
        if self.is_expected(HEADERS_FILE) || !self.read(&p).is_ok_and(|b| is_ours(&b)) {
            return Ok(0);
        }
        self.remove(&p)?;
        Ok(1)
    }
}

/// The file of headers static hosts read at a site's root.
const HEADERS_FILE: &str = "_headers";

/// The first line of the `_headers` this module writes.
pub const HEADERS_MARK: &str =
    "# Written by `mapit site --app`: the app's headers (app/_headers), under /app/.";

fn is_ours(bytes: &[u8]) -> bool {
    bytes.starts_with(HEADERS_MARK.as_bytes())
}

/// A `_headers` file's rules with their paths under [`APP_DIR`]: a line
/// that starts with `/` is a path pattern; the rest (headers, comments)
/// stays as it is.
fn under_app(text: &str) -> String {
    let mut out = String::with_capacity(text.len() + 128);
    out.push_str(HEADERS_MARK);
    out.push('\n');
    for line in text.lines() {
        if line.starts_with('/') {
            out.push('/');
            out.push_str(APP_DIR);
        }
        out.push_str(line);
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_apps_headers_apply_under_its_folder() {
        let app = include_str!("../../../../web/_headers");
        let site = under_app(app);
        assert!(site.contains(&format!("\n/{APP_DIR}/*\n")), "{site}");
        assert!(site.contains("\n  Cross-Origin-Embedder-Policy: require-corp\n"));
        assert!(!site.lines().any(|l| l == "/*"), "{site}");
        assert_eq!(site.lines().count(), app.lines().count() + 1);
        assert!(is_ours(site.as_bytes()) && !is_ours(app.as_bytes()));
    }
}
