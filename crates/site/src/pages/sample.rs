//! A sample's page (`samples/<place>/<id>.html`): the photo, the mask,
//! the visibility mask, the metadata, and links to Mapillary, the app (where
//! the site has one), the neighbours and its gallery page. A site published
//! alone shows its own copies; one beside its dataset shows the dataset's
//! photo and links its mask files.

use std::fmt::Write;

use crate::config::SiteConfig;
use crate::dataset::{format_utc, Sample};
use crate::escape::{html, slug, url_component};
use crate::layout::{class_legend, layout, Section};
use crate::urls::{
    app_link, dataset_file_url, gallery_path, image_path, root_of, sample_path, ImageKind,
};

/// Where a sample page links to besides itself.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SampleNav {
    /// Previous sample of the same place and split.
    pub prev: Option<String>,
    /// Next sample of the same place and split.
    pub next: Option<String>,
    /// The gallery page listing it.
    pub gallery_page: usize,
}

fn fmt_opt(x: Option<f64>, decimals: usize) -> String {
    x.map(|v| format!("{v:.decimals$}"))
        .unwrap_or_else(|| "—".into())
}

/// A sample's own files in the dataset, as `/`-separated paths from the
/// dataset's root (`lund/images/<view>.jpg`), for a page that shows and
/// links them instead of copies ([`SiteConfig::dataset_url`]).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct DatasetFiles {
    /// The photo.
    pub photo: String,
    /// The semantic mask (`.npy` or `.npz`).
    pub mask: String,
    /// The visibility mask, where there is one.
    pub visibility: Option<String>,
}

/// A sample's page: the photo, the mask, the visibility mask, metadata and
/// links (Mapillary, the app, neighbours, its gallery page), with the
/// site's copies of the pictures.
pub fn sample_page(cfg: &SiteConfig, s: &Sample, nav: &SampleNav) -> String {
    render(cfg, s, nav, None)
}

/// [`sample_page`] of a site that links its dataset: the dataset's own
/// photo, the site's palette picture of the mask with the legend beside
/// it, and links to the mask files. Falls back to [`sample_page`] where
/// `cfg` has no [`SiteConfig::dataset_url`].
pub fn linked_sample_page(
    cfg: &SiteConfig,
    s: &Sample,
    nav: &SampleNav,
    files: &DatasetFiles,
) -> String {
    render(cfg, s, nav, Some(files))
}

fn render(cfg: &SiteConfig, s: &Sample, nav: &SampleNav, files: Option<&DatasetFiles>) -> String {
    let id = &s.view.id;
    let path = sample_path(&s.place, id);
    let root = root_of(&path);
    let e = html(id);
    let mut b = String::new();
    let _ = write!(
        b,
        r#"<nav class="crumbs"><a href="{root}index.html#galleries">Galleries</a> › <a href="{root}{}">{} · {} · page {}</a> › {e}</nav>
<h1>Image {e}</h1>
<p class="lead"><a href="https://www.mapillary.com/app/?pKey={}">View on Mapillary</a>{}</p>
<div class="pairs">
"#,
        html(&gallery_path(&s.place, &s.split, nav.gallery_page.max(1))),
        html(&s.place),
        html(&s.split),
        nav.gallery_page.max(1),
        html(&url_component(id)),
        app_link(cfg, &root, id)
            .map(|u| format!(
                r#" · <a class="app-link" href="{}">Open in the mapit app</a>"#,
                html(&u)
            ))
            .unwrap_or_default(),
    );
    match files.zip(cfg.dataset_url.as_deref()) {
        Some((f, dataset)) => linked_pictures(&mut b, s, &root, f, dataset),
        None => copied_pictures(&mut b, s, &root),
    }
    b.push_str("</div>\n<h2>Metadata</h2>\n<table class=\"meta\"><tbody>\n");
    let mut row = |k: &str, v: String| {
        let _ = writeln!(b, "<tr><th>{}</th><td>{}</td></tr>", html(k), v);
    };
    let v = &s.view;
    let m = s.meta.clone().unwrap_or_default();
    row("Image id", e.to_string());
    row("Place", html(&s.place).into_owned());
    row("Split", html(&s.split).into_owned());
    row("Sequence", html(&v.sequence).into_owned());
    row(
        "Captured",
        s.capture_time_ms()
            .map(format_utc)
            .unwrap_or_else(|| "—".into()),
    );
    row(
        "Position (lat, lon)",
        match (v.lat, v.lon) {
            (Some(la), Some(lo)) => format!(
                r#"{la:.6}, {lo:.6} (<a href="https://www.openstreetmap.org/?mlat={la:.6}&amp;mlon={lo:.6}#map=19/{la:.6}/{lo:.6}">OpenStreetMap</a>)"#
            ),
            _ => "—".into(),
        },
    );
    row(
        "Heading (SfM, ° from north)",
        fmt_opt(m.computed_compass_angle, 1),
    );
    row("Compass (EXIF, °)", fmt_opt(v.compass_angle, 1));
    row(
        "Roll, pitch, yaw (°)",
        v.roll_pitch_yaw
            .map(|[r, p, y]| format!("{r:.2}, {p:.2}, {y:.2}"))
            .unwrap_or_else(|| "—".into()),
    );
    row(
        "Camera centre, local ENU (m)",
        v.t_c2w
            .map(|[x, y, z]| format!("{x:.2}, {y:.2}, {z:.2}"))
            .unwrap_or_else(|| "—".into()),
    );
    row(
        "GPS (lat, lon, alt)",
        v.gps_position
            .as_ref()
            .map(|g| {
                g.iter()
                    .map(|x| format!("{x:.6}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            })
            .unwrap_or_else(|| "—".into()),
    );
    let cam = v.camera.clone().unwrap_or_default();
    row(
        "Camera model (dump.json)",
        format!(
            "{}{}",
            html(cam.model.as_deref().unwrap_or("—")),
            match (cam.width, cam.height) {
                (Some(w), Some(h)) => format!(", {w} × {h} px"),
                _ => String::new(),
            }
        ),
    );
    row(
        "Intrinsics (fx, fy, cx, cy)",
        if cam.params.is_empty() {
            "—".into()
        } else {
            cam.params
                .iter()
                .map(|x| format!("{x:.2}"))
                .collect::<Vec<_>>()
                .join(", ")
        },
    );
    let make_model = format!(
        "{} {}",
        m.make.as_deref().unwrap_or(""),
        m.model.as_deref().unwrap_or("")
    );
    row(
        "Make and model",
        if make_model.trim().is_empty() {
            "—".into()
        } else {
            html(make_model.trim()).into_owned()
        },
    );
    row(
        "Camera type",
        html(m.camera_type.as_deref().unwrap_or("—")).into_owned(),
    );
    row(
        "Original size",
        m.original_size
            .map(|(w, h)| format!("{w} × {h} px"))
            .unwrap_or_else(|| "—".into()),
    );
    row(
        "Uploaded by",
        html(m.creator.as_deref().unwrap_or("—")).into_owned(),
    );
    row("Quality score", fmt_opt(m.quality_score, 2));
    b.push_str("</tbody></table>\n");
    b.push_str(r#"<nav class="pager" aria-label="Neighbours">"#);
    match &nav.prev {
        Some(p) => {
            let _ = write!(
                b,
                r#"<a rel="prev" href="{}.html">‹ {}</a>"#,
                html(&slug(p)),
                html(p)
            );
        }
        None => b.push_str(r#"<span class="off">‹ first</span>"#),
    }
    match &nav.next {
        Some(n) => {
            let _ = write!(
                b,
                r#"<a rel="next" href="{}.html">{} ›</a>"#,
                html(&slug(n)),
                html(n)
            );
        }
        None => b.push_str(r#"<span class="off">last ›</span>"#),
    }
    b.push_str("</nav>");
    layout(
        cfg,
        &path,
        &format!("Image {id}"),
        Section::Galleries,
        "",
        &b,
    )
}

/// The figures of a site that carries copies: its photo, the mask's
/// preview with legend, the visibility mask.
fn copied_pictures(b: &mut String, s: &Sample, root: &str) {
    let id = &s.view.id;
    let e = html(id);
    let _ = write!(
        b,
        r#"<figure><img class="photo" src="{root}{}" alt="Photo {e}"><figcaption>The undistorted photo (FPV).</figcaption></figure>
<figure><img class="preview" src="{root}{}" alt="BEV mask {e} with legend"><figcaption>The BEV mask; Mapper's 50 m × 50 m window outlined, hidden cells shaded.</figcaption></figure>
"#,
        html(&image_path(&s.place, id, ImageKind::Photo)),
        html(&image_path(&s.place, id, ImageKind::Preview)),
    );
    if s.has_visibility {
        let _ = writeln!(
            b,
            r#"<figure><img class="vis" src="{root}{}" alt="Visibility mask {e}"><figcaption>Visibility: white seen by the camera, grey hidden behind buildings.</figcaption></figure>"#,
            html(&image_path(&s.place, id, ImageKind::Visibility))
        );
    } else {
        b.push_str(
            "<figure><figcaption>No visibility mask in the dataset.</figcaption></figure>\n",
        );
    }
}

/// The figures of a site beside its dataset: the dataset's photo, the
/// site's small mask picture drawn at twice its size (the window and the
/// camera marked by the stylesheet, the legend in HTML), and links to the
/// dataset's mask files.
fn linked_pictures(b: &mut String, s: &Sample, root: &str, f: &DatasetFiles, dataset: &str) {
    let id = &s.view.id;
    let e = html(id);
    let file = |rel: &str| html(&format!("{root}{}", dataset_file_url(dataset, rel))).into_owned();
    let _ = write!(
        b,
        r#"<figure><img class="photo" src="{}" alt="Photo {e}"><figcaption>The undistorted photo (FPV), the dataset's file.</figcaption></figure>
<figure><div class="bev"><img class="mask" src="{root}{}" alt="BEV mask {e}" width="448" height="448"></div><figcaption>The BEV mask; Mapper's 50 m × 50 m window outlined, hidden cells shaded, the camera at the bottom. <a href="{}">Mask file</a>.</figcaption>{}</figure>
"#,
        file(&f.photo),
        html(&image_path(&s.place, id, ImageKind::Mask)),
        file(&f.mask),
        class_legend(),
    );
    match (&f.visibility, s.has_visibility) {
        (Some(v), true) => {
            let _ = writeln!(
                b,
                r#"<figure><img class="vis" src="{root}{}" alt="Visibility mask {e}"><figcaption>Visibility: white seen by the camera, grey hidden behind buildings. <a href="{}">Visibility file</a>.</figcaption></figure>"#,
                html(&image_path(&s.place, id, ImageKind::Visibility)),
                file(v),
            );
        }
        _ => b.push_str(
            "<figure><figcaption>No visibility mask in the dataset.</figcaption></figure>\n",
        ),
    }
}
