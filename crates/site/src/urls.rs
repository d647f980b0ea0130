//! The site's URL scheme: where each page and picture lives, relative to
//! the site root, and how a page reaches another. All links are relative,
//! so a site works wherever it is copied, `file://` included; `root` is the
//! way back to the site root from a page (`../../`). Every name from the
//! data passes through [`slug`] where it names a file.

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
