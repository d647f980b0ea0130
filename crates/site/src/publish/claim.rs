//! Which directories a site may clean up: an output directory is the
//! site's only when it was empty or carries the marker an earlier run left,
//! so a wrong `-o` never deletes someone's files; inside it, only the
//! folders of the site's URL scheme are swept.

use std::io;
use std::path::Path;

use super::disk::Disk;
use super::error::PublishError;
use crate::urls::APP_DIR;

/// The file that marks a directory as a site's output.
pub const MARKER: &str = ".mapit-site";

/// The output folders whose files the site owns: anything in them that a
/// run did not produce is stale and removed. Files beside them (the
/// marker, a host's own `CNAME`…) are left alone.
pub const OWNED_DIRS: [&str; 6] = ["gallery", "samples", "img", "data", "assets", APP_DIR];

/// What the marker says to whoever opens it.
fn marker_text() -> String {
    let dirs: Vec<String> = OWNED_DIRS.iter().map(|d| format!("{d}/")).collect();
    let (last, rest) = dirs.split_last().expect("the site owns folders");
    format!(
        "Written by `mapit site`; files under {} and {last} are replaced on every run.\n",
        rest.join(", ")
    )
}

/// Creates `out`, or checks that an existing one is empty or an earlier
/// site, and leaves the marker in it.
pub(super) fn claim(disk: &dyn Disk, out: &Path) -> Result<(), PublishError> {
    let marker = out.join(MARKER);
    match disk.list(out) {
        Ok(entries) if !entries.is_empty() && !disk.is_file(&marker) => {
            return Err(PublishError::NotASite {
                dir: out.to_path_buf(),
                marker: MARKER,
            })
        }
        Ok(_) => {}
        Err(e) if e.kind() == io::ErrorKind::NotFound => {}
        Err(e) => return Err(PublishError::io("listing", out)(e)),
    }
    disk.create_dir_all(out)
        .map_err(PublishError::io("creating directory", out))?;
    if !disk.is_file(&marker) {
        disk.write_atomic(&marker, marker_text().as_bytes())
            .map_err(PublishError::io("writing", &marker))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::super::mem_disk::MemDisk;
    use super::*;

    #[test]
    fn new_empty_and_earlier_sites_are_claimed() {
        let disk = MemDisk::default();
        claim(&disk, Path::new("/site")).unwrap();
        assert_eq!(
            disk.read(Path::new("/site/.mapit-site")).unwrap(),
            marker_text().as_bytes()
        );
        disk.add(Path::new("/site/index.html"), b"<html>");
        claim(&disk, Path::new("/site")).unwrap();
        disk.create_dir_all(Path::new("/empty")).unwrap();
        claim(&disk, Path::new("/empty")).unwrap();
        assert!(disk.is_file(Path::new("/empty/.mapit-site")));
    }

    #[test]
    fn someone_elses_directory_is_refused_untouched() {
        let disk = MemDisk::default();
        disk.add(Path::new("/home/notes.txt"), b"mine");
        let before = disk.files();
        let e = claim(&disk, Path::new("/home")).unwrap_err();
        assert!(matches!(e, PublishError::NotASite { .. }), "{e:?}");
        assert!(
            e.to_string()
                .contains("/home exists and is not a mapit site (no .mapit-site file)"),
            "{e}"
        );
        assert_eq!(disk.files(), before);
    }

    #[test]
    fn the_marker_names_every_owned_folder() {
        assert_eq!(
            marker_text(),
            "Written by `mapit site`; files under gallery/, samples/, img/, data/, assets/ and app/ are replaced on every run.\n"
        );
    }
}
