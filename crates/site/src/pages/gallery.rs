//! Gallery pages (`gallery/<place>/<split>/<n>.html`): a page of photo and
//! mask cards with windowed navigation between pages.

use std::fmt::Write;

use crate::config::SiteConfig;
use crate::dataset::{format_utc, Sample};
use crate::escape::html;
use crate::layout::{class_legend, fmt_count, layout, Section};
use crate::paginate::{NavItem, Pagination};
use crate::urls::{gallery_path, image_path, root_of, sample_path, ImageKind};

/// What a gallery card shows of a sample.
#[derive(Clone, Debug, PartialEq)]
pub struct GalleryItem {
    /// Image id.
    pub id: String,
    /// Capture time, ms since the epoch.
    pub captured: Option<i64>,
}

impl GalleryItem {
    /// The card of a sample.
    pub fn of(s: &Sample) -> GalleryItem {
        GalleryItem {
            id: s.view.id.clone(),
            captured: s.capture_time_ms(),
        }
    }
}

fn pager(b: &mut String, p: &Pagination, page: usize, href: impl Fn(usize) -> String) {
    b.push_str(r#"<nav class="pager" aria-label="Pages">"#);
    if page > 1 {
        let _ = write!(
            b,
            r#"<a rel="prev" href="{}">‹ previous</a>"#,
            html(&href(page - 1))
        );
    } else {
        b.push_str(r#"<span class="off">‹ previous</span>"#);
    }
    for item in p.nav(page) {
        match item {
            NavItem::Page(n) if n == page => {
                let _ = write!(
                    b,
                    r#"<span class="current" aria-current="page">{}</span>"#,
                    fmt_count(n as u64)
                );
            }
            NavItem::Page(n) => {
                let _ = write!(
                    b,
                    r#"<a href="{}">{}</a>"#,
                    html(&href(n)),
                    fmt_count(n as u64)
                );
            }
            NavItem::Gap => b.push_str(r#"<span class="gap">…</span>"#),
        }
    }
    if page < p.pages() {
        let _ = write!(
            b,
            r#"<a rel="next" href="{}">next ›</a>"#,
            html(&href(page + 1))
        );
    } else {
        b.push_str(r#"<span class="off">next ›</span>"#);
    }
    b.push_str("</nav>");
}

/// Gallery page `page` of a place's split; `items` are that page's
/// samples (the caller slices them with [`Pagination::range`]).
pub fn gallery_page(
    cfg: &SiteConfig,
    place: &str,
    split: &str,
    pagination: &Pagination,
    page: usize,
    items: &[GalleryItem],
) -> String {
    let path = gallery_path(place, split, page);
    let root = root_of(&path);
    let mut b = String::new();
    let _ = write!(
        b,
        r#"<nav class="crumbs"><a href="{root}index.html#galleries">Galleries</a> › {} › {}</nav>
<h1>{} · {}</h1>
<p class="lead">{} pairs · page {} of {}. Each card: the photo, and its BEV mask (56 m × 56 m ahead of the camera, camera at the bottom centre).</p>
"#,
        html(place),
        html(split),
        html(place),
        html(split),
        fmt_count(pagination.total as u64),
        fmt_count(page as u64),
        fmt_count(pagination.pages() as u64)
    );
    b.push_str(&class_legend());
    let href = |n: usize| format!("{n}.html");
    pager(&mut b, pagination, page, href);
    b.push_str(r#"<ul class="grid">"#);
    for it in items {
        let id = html(&it.id);
        let date = it
            .captured
            .map(|t| format_utc(t)[..10].to_string())
            .unwrap_or_default();
        let _ = write!(
            b,
            r#"<li><a class="pair" href="{root}{}"><img class="photo" src="{root}{}" alt="Photo {id}" loading="lazy"><img class="mask" src="{root}{}" alt="BEV mask {id}" loading="lazy"></a><span class="cap">{id}{}{}</span></li>"#,
            html(&sample_path(place, &it.id)),
            html(&image_path(place, &it.id, ImageKind::Thumb)),
            html(&image_path(place, &it.id, ImageKind::Mask)),
            if date.is_empty() { "" } else { " · " },
            date
        );
    }
    b.push_str("</ul>");
    if items.is_empty() {
        b.push_str("<p>No pairs on this page.</p>");
    }
    pager(&mut b, pagination, page, href);
    layout(
        cfg,
        &path,
        &format!("{place} · {split} · page {page}"),
        Section::Galleries,
        "",
        &b,
    )
}
