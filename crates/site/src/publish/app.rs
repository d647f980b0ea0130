//! The built browser app inside the site: copied into [`APP_DIR`] through
//! [`Output::put`], so unchanged files are left alone and the files of an
//! earlier app are swept with the rest of a run's stale files.

use std::path::Path;

use super::error::PublishError;
use super::output::Output;
use crate::urls::APP_DIR;

impl Output<'_> {
    /// Copies every file under `dir` (trunk's `dist/`) into the site's
    /// [`APP_DIR`]. Directories reached through a symbolic link are not
    /// walked, so a link cannot make the copy loop.
    pub fn copy_app(&self, dir: &Path) -> Result<(), PublishError> {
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
                self.put(&format!("{APP_DIR}/{rel}"), &self.read(&e.path)?)?;
            }
        }
        Ok(())
    }
}
