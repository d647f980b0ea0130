//! The site's URL scheme: where each page and picture lives, relative to
//! the site root, and how a page reaches another. All links are relative,
//! so a site works wherever it is copied, `file://` included; `root` is the
//! way back to the site root from a page (`../../`). Every name from the
//! data passes through [`slug`] where it names a file. A site that links
//! its dataset reaches it by a relative URL too ([`dataset_link`]).

use std::borrow::Cow;
use std::path::{Component, Path, PathBuf};

use crate::config::SiteConfig;
use crate::escape::{slug, url_component};

/// The folder of the site where `mapit site --app` copies the browser app.
pub const APP_DIR: &str = "app";

/// The app link of a site that carries the app in [`APP_DIR`]: the app
/// opens the image named in its URL fragment.
pub const APP_URL_IN_SITE: &str = "app/index.html#image={id}";

/// The kinds of picture made per sample, and their file suffixes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageKind {
    /// Gallery thumbnail of the photo (JPEG).
    Thumb,
    /// The photo on the sample page (JPEG).
    Photo,
    /// The mask at 1 px per cell (PNG).
    Mask,
    /// The mask with legend, `mapit bev --preview`'s picture (PNG).
    Preview,
    /// The visibility mask (PNG).
    Visibility,
}

impl ImageKind {
    /// All kinds.
    pub const ALL: [ImageKind; 5] = [
        ImageKind::Thumb,
        ImageKind::Photo,
        ImageKind::Mask,
        ImageKind::Preview,
        ImageKind::Visibility,
    ];

    fn suffix(self) -> &'static str {
        match self {
            ImageKind::Thumb => "thumb.jpg",
            ImageKind::Photo => "photo.jpg",
            ImageKind::Mask => "mask.png",
            ImageKind::Preview => "preview.png",
            ImageKind::Visibility => "vis.png",
        }
    }
}

/// Path (from the site root) of gallery page `page` of a place's split.
pub fn gallery_path(place: &str, split: &str, page: usize) -> String {
    format!("gallery/{}/{}/{page}.html", slug(place), slug(split))
}

/// Path of a sample's page.
pub fn sample_path(place: &str, id: &str) -> String {
    format!("samples/{}/{}.html", slug(place), slug(id))
}

/// Path of one of a sample's pictures.
pub fn image_path(place: &str, id: &str, kind: ImageKind) -> String {
    format!("img/{}/{}.{}", slug(place), slug(id), kind.suffix())
}

/// Path of a place's map points script.
pub fn points_path(place: &str) -> String {
    format!("data/points-{}.js", slug(place))
}

/// Path of a place's static position plot.
pub fn plot_path(place: &str) -> String {
    format!("data/plot-{}.svg", slug(place))
}

/// The folder of a place's point tiles, beside its points script (only a
/// place with more points than one file holds has one).
pub fn points_tiles_dir(place: &str) -> String {
    format!("data/points-{}", slug(place))
}

/// Path of tile `n` of a place's points.
pub fn points_tile_path(place: &str, n: usize) -> String {
    format!("{}/{n}.js", points_tiles_dir(place))
}

/// The folders that hold only `place`'s files: a run that leaves a place
/// as it was keeps them whole, without listing them.
pub fn place_dirs(place: &str) -> [String; 4] {
    let s = slug(place);
    [
        format!("gallery/{s}"),
        format!("samples/{s}"),
        format!("img/{s}"),
        points_tiles_dir(place),
    ]
}

/// The files of `place` outside [`place_dirs`] (where it has positions).
pub fn place_files(place: &str) -> [String; 2] {
    [points_path(place), plot_path(place)]
}

/// The URL of a dataset's file from the site root: `dataset_url` (see
/// [`SiteConfig::dataset_url`]) and the file's path inside the dataset,
/// `/`-separated, each segment percent-encoded (the dataset's names are
/// real file names, not slugs).
pub fn dataset_file_url(dataset_url: &str, rel: &str) -> String {
    // Each segment as a URL component, so `&`, `#`, `?` or a space in a
    // place's name cannot end the path.
    let segments: Vec<Cow<'_, str>> = rel.split('/').map(url_component).collect();
    format!("{dataset_url}{}", segments.join("/"))
}

/// How a site's pages reach the dataset they link
/// ([`SiteConfig::dataset_url`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DatasetLink {
    /// The dataset's root from the site's, ending in `/` (`../` for a site
    /// at `<dataset>/site`).
    pub url: String,
    /// Whether the site is inside the dataset: publishing the dataset's
    /// folder then publishes the site with every link resolving.
    pub inside: bool,
    /// The deepest folder holding both, which must be published (or
    /// copied) whole, the two keeping their places in it.
    pub shared: PathBuf,
}

/// Why a site cannot link its dataset.
#[derive(Debug, thiserror::Error)]
pub enum DatasetLinkError {
    /// The two share no folder but the file system's root, which no
    /// published site reaches.
    #[error("the site ({}) and the dataset ({}) share no folder but /, so no relative link reaches the dataset from a published site", .site.display(), .dataset.display())]
    NothingShared {
        /// The site's folder.
        site: PathBuf,
        /// The dataset's folder.
        dataset: PathBuf,
    },
    /// A folder whose name is not UTF-8, which no link can name.
    #[error("{} is not UTF-8, which no link can name", .0.display())]
    NotUtf8(PathBuf),
}

/// The link from a site at `site` to its dataset at `dataset`, both
/// absolute with links resolved.
pub fn dataset_link(site: &Path, dataset: &Path) -> Result<DatasetLink, DatasetLinkError> {
    let names = |p: &Path| -> Result<Vec<String>, DatasetLinkError> {
        p.components()
            .filter(|c| matches!(c, Component::Normal(_)))
            .map(|c| {
                c.as_os_str()
                    .to_str()
                    .map(str::to_owned)
                    .ok_or_else(|| DatasetLinkError::NotUtf8(p.to_path_buf()))
            })
            .collect()
    };
    let (sn, dn) = (names(site)?, names(dataset)?);
    let common = sn.iter().zip(&dn).take_while(|(a, b)| a == b).count();
    if common == 0 {
        return Err(DatasetLinkError::NothingShared {
            site: site.to_path_buf(),
            dataset: dataset.to_path_buf(),
        });
    }
    let mut url = "../".repeat(sn.len() - common);
    for n in &dn[common..] {
        url.push_str(&url_component(n));
        url.push('/');
    }
    Ok(DatasetLink {
        url,
        inside: common == dn.len(),
        shared: std::iter::once(PathBuf::from("/"))
            .chain(dn[..common].iter().map(PathBuf::from))
            .collect(),
    })
}

/// The way back to the site root from a page at `path`.
pub fn root_of(path: &str) -> String {
    "../".repeat(path.matches('/').count())
}

/// The app link of an image: [`SiteConfig::app_url`] with the id filled
/// in, made relative to the page unless it is absolute; `None` when the
/// site has no app to link to.
pub fn app_link(cfg: &SiteConfig, root: &str, id: &str) -> Option<String> {
    let url = cfg.app_url.as_ref()?.replace("{id}", &url_component(id));
    Some(if url.contains("://") || url.starts_with('/') {
        url
    } else {
        format!("{root}{url}")
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_and_relative_roots() {
        assert_eq!(
            gallery_path("new_york", "train", 3),
            "gallery/new_york/train/3.html"
        );
        assert_eq!(sample_path("lund", "123"), "samples/lund/123.html");
        assert_eq!(
            image_path("lund", "123", ImageKind::Thumb),
            "img/lund/123.thumb.jpg"
        );
        assert_eq!(
            sample_path("../..", "../x"),
            "samples/~2E.~2F../~2E.~2Fx.html"
        );
        assert_eq!(root_of("index.html"), "");
        assert_eq!(root_of("samples/lund/1.html"), "../../");
        assert_eq!(root_of("gallery/a/b/1.html"), "../../../");
    }

    #[test]
    fn dataset_links_encode_each_segment() {
        assert_eq!(
            dataset_file_url("../../", "espoo & <co>/images/1_undistorted.jpg"),
            "../../espoo%20%26%20%3Cco%3E/images/1_undistorted.jpg"
        );
        assert_eq!(
            place_dirs("a b"),
            [
                "gallery/a~20b",
                "samples/a~20b",
                "img/a~20b",
                "data/points-a~20b"
            ]
            .map(String::from)
        );
        assert_eq!(points_tile_path("lund", 3), "data/points-lund/3.js");
    }

    #[test]
    fn a_site_reaches_its_dataset_inside_or_beside_it_only() {
        let link = |s: &str, d: &str| dataset_link(Path::new(s), Path::new(d));
        let inside = link("/data/mia/site", "/data/mia").unwrap();
        assert_eq!((inside.url.as_str(), inside.inside), ("../", true));
        assert_eq!(
            link("/data/mia/www/site", "/data/mia").unwrap().url,
            "../../"
        );
        let beside = link("/srv/www/site", "/srv/mia data").unwrap();
        assert_eq!(beside.url, "../../mia%20data/");
        assert!(!beside.inside);
        assert_eq!(beside.shared, Path::new("/srv"));
        assert!(matches!(
            link("/tmp/site", "/data/mia"),
            Err(DatasetLinkError::NothingShared { .. })
        ));
    }

    #[test]
    fn app_links_go_where_the_app_is_or_nowhere() {
        let none = SiteConfig::default();
        assert_eq!(app_link(&none, "../../", "1"), None);
        let inside = SiteConfig {
            app_url: Some(APP_URL_IN_SITE.into()),
            ..SiteConfig::default()
        };
        // From samples/<place>/<id>.html, two levels up is the site root.
        assert_eq!(
            app_link(&inside, "../../", "12 3").as_deref(),
            Some("../../app/index.html#image=12%203")
        );
        assert!(APP_URL_IN_SITE.starts_with(&format!("{APP_DIR}/")));
        let abs = SiteConfig {
            app_url: Some("https://app.example/#image={id}".into()),
            ..SiteConfig::default()
        };
        assert_eq!(
            app_link(&abs, "../../", "1").as_deref(),
            Some("https://app.example/#image=1")
        );
        let rooted = SiteConfig {
            app_url: Some("/app/#image={id}".into()),
            ..SiteConfig::default()
        };
        assert_eq!(
            app_link(&rooted, "../../", "1").as_deref(),
            Some("/app/#image=1")
        );
    }
}
