//! mapit in the browser, first slice (issue 5): the bundled Helsinki sample
//! is fetched from the same origin, parsed by `mapit-osm` and rendered by
//! `mapit-bev` as WebAssembly, so the page works from any static file server
//! with no network. A click on the overview picks the camera, a slider sets
//! the heading, and the mask is drawn in the shared palette.
//!
//! Everything reaches the page as Leptos text nodes or attributes, never as
//! HTML, and every failure (fetch, parse, pose outside the data) becomes a
//! message in the page instead of a panic.

mod city;

use city::{overview_layers, City, Layer, Projection, STYLES};
use leptos::prelude::*;
use mapit_core::mask::MASK_SIZE;
use mapit_core::{BevClass, BevMask, Pose};
use mapit_osm::LatLon;
use wasm_bindgen::{Clamped, JsCast, JsValue};
use wasm_bindgen_futures::JsFuture;
use web_sys::{CanvasRenderingContext2d, HtmlCanvasElement, ImageData};

/// Relative, so the app works under any path a static server puts it at.
const SAMPLE_URL: &str = "sample/helsinki.osm.pbf";

/// The first pose starts at `hel-05` of `static/sample/helsinki-poses.json`
/// (Unioninkatu), a street the sample is known to cover.
const START: (f64, f64, f64) = (60.1687974, 24.9509871, 177.8);

/// The overview's largest size in CSS pixels.
const OVERVIEW_W: f64 = 560.0;
const OVERVIEW_H: f64 = 620.0;

fn main() {
    console_error_panic_hook::set_once();
    leptos::mount::mount_to_body(App);
}

/// Where loading the sample stands.
#[derive(Clone, Debug, PartialEq)]
enum Load {
    Fetching,
    Parsing,
    Ready {
        summary: String,
        proj: Projection,
        layers: Vec<Layer>,
    },
    Failed(String),
}

/// The latest render's result, for the text under the mask.
#[derive(Clone, Debug, PartialEq)]
enum Outcome {
    Waiting,
    Drawn {
        render_ms: f64,
        build_ms: Option<f64>,
        /// Share of the mask's pixels per class, in paint order.
        shares: Vec<(BevClass, f64)>,
    },
    Failed(String),
}

fn now() -> f64 {
    web_sys::window()
        .and_then(|w| w.performance())
        .map(|p| p.now())
        .unwrap_or(0.0)
}

/// A JS exception as text; its `message` when it has one.
fn js_text(v: JsValue) -> String {
    v.dyn_ref::<js_sys::Error>()
        .map(|e| String::from(e.message()))
        .or_else(|| v.as_string())
        .unwrap_or_else(|| format!("{v:?}"))
}

async fn fetch_bytes(url: &str) -> Result<Vec<u8>, String> {
    let window = web_sys::window().ok_or("No window object: the app must run in a page.")?;
    let resp = JsFuture::from(window.fetch_with_str(url))
        .await
        .map_err(|e| format!("Fetching {url} failed: {}", js_text(e)))?;
    let resp: web_sys::Response = resp
        .dyn_into()
        .map_err(|_| format!("Fetching {url} gave no response."))?;
    if !resp.ok() {
        return Err(format!(
            "Fetching {url} failed: HTTP {} {}",
            resp.status(),
            resp.status_text()
        ));
    }
    let buf = resp
        .array_buffer()
        .map_err(|e| format!("Reading {url} failed: {}", js_text(e)))?;
    let buf = JsFuture::from(buf)
        .await
        .map_err(|e| format!("Reading {url} failed: {}", js_text(e)))?;
    Ok(js_sys::Uint8Array::new(&buf).to_vec())
}

/// Paints `mask` at 1:1 on a 224×224 canvas (CSS enlarges it, pixelated),
/// with Mapper's 50 m window and the camera marked as in the CLI preview.
fn draw_mask(canvas: &HtmlCanvasElement, mask: &BevMask) -> Result<(), String> {
    let ctx: CanvasRenderingContext2d = canvas
        .get_context("2d")
        .map_err(js_text)?
        .ok_or("The browser gave no 2D canvas context.")?
        .dyn_into()
        .map_err(|_| "The canvas context is not 2D.")?;
    let rgb = mask.to_rgb();
    let mut rgba = Vec::with_capacity(MASK_SIZE * MASK_SIZE * 4);
    for px in rgb.chunks_exact(3) {
        rgba.extend_from_slice(&[px[0], px[1], px[2], 255]);
    }
    let img = ImageData::new_with_u8_clamped_array_and_sh(
        Clamped(&rgba),
        MASK_SIZE as u32,
        MASK_SIZE as u32,
    )
    .map_err(js_text)?;
    ctx.put_image_data(&img, 0.0, 0.0).map_err(js_text)?;
    // Mapper's window: rows 12..112, cols 62..162.
    ctx.set_stroke_style_str("rgba(0,0,0,0.6)");
    ctx.set_line_width(1.0);
    ctx.stroke_rect(62.5, 12.5, 99.0, 99.0);
    // The camera sits at the centre of pixel (112, 112), looking up.
    ctx.begin_path();
    ctx.move_to(112.5, 106.0);
    ctx.line_to(109.0, 116.0);
    ctx.line_to(116.0, 116.0);
    ctx.close_path();
    ctx.set_fill_style_str("#dc143c");
    ctx.fill();
    Ok(())
}

fn clear_canvas(canvas: &HtmlCanvasElement) {
    if let Ok(Some(ctx)) = canvas.get_context("2d") {
        if let Ok(ctx) = ctx.dyn_into::<CanvasRenderingContext2d>() {
            ctx.clear_rect(0.0, 0.0, canvas.width() as f64, canvas.height() as f64);
        }
    }
}

#[component]
fn App() -> impl IntoView {
    let load = RwSignal::new(Load::Fetching);
    // The parsed city is not reactive state: it is large, mutated only to
    // cache renderers, and read by the render effect.
    let city = StoredValue::new_local(None::<City>);
    let pick = RwSignal::new(LatLon::new(START.0, START.1));
    let heading = RwSignal::new(START.2);
    let style = RwSignal::new(STYLES[0]);
    let outcome = RwSignal::new(Outcome::Waiting);
    let canvas_ref = NodeRef::<leptos::html::Canvas>::new();

    leptos::task::spawn_local(async move {
        let bytes = match fetch_bytes(SAMPLE_URL).await {
            Ok(b) => b,
            Err(e) => {
                load.set(Load::Failed(e));
                return;
            }
        };
        load.set(Load::Parsing);
        let t0 = now();
        match City::from_pbf(&bytes) {
            Ok(c) => {
                let parse_ms = now() - t0;
                let proj = Projection::fit(c.bounds(), OVERVIEW_W, OVERVIEW_H);
                let layers = overview_layers(c.data(), &proj);
                let summary = format!(
                    "{} ({:.0} kB): {} nodes, {} ways, {} relations, parsed in {:.0} ms",
                    SAMPLE_URL,
                    bytes.len() as f64 / 1000.0,
                    c.data().nodes.len(),
                    c.data().ways.len(),
                    c.data().relations.len(),
                    parse_ms
                );
                city.set_value(Some(c));
                load.set(Load::Ready {
                    summary,
                    proj,
                    layers,
                });
            }
            Err(e) => load.set(Load::Failed(e)),
        }
    });

    // Re-render whenever the pose or the style changes, once the city is in.
    Effect::new(move |_| {
        let ready = load.with(|l| matches!(l, Load::Ready { .. }));
        let (p, h, s) = (pick.get(), heading.get(), style.get());
        let Some(canvas) = canvas_ref.get() else {
            return;
        };
        if !ready {
            return;
        }
        let pose = Pose {
            id: "picked".into(),
            lat: p.lat,
            lon: p.lon,
            heading: h,
        };
        let mut result = Err("The sample is not loaded.".to_string());
        city.update_value(|c| {
            if let Some(c) = c {
                let t0 = now();
                result = c.render(s, &pose, now).map(|r| {
                    // Style building happens at most once per style and is
                    // reported apart, so this is the per-mask cost.
                    let ms = now() - t0 - r.build_ms.unwrap_or(0.0);
                    (r, ms)
                });
            }
        });
        let next = match result {
            Ok((r, render_ms)) => match draw_mask(&canvas, &r.mask) {
                Ok(()) => {
                    let total = (MASK_SIZE * MASK_SIZE) as f64;
                    let shares = BevClass::PAINT_ORDER
                        .iter()
                        .rev()
                        .map(|&c| (c, r.mask.count(c) as f64 / total * 100.0))
                        .collect();
                    Outcome::Drawn {
                        render_ms,
                        build_ms: r.build_ms,
                        shares,
                    }
                }
                Err(e) => Outcome::Failed(format!("Drawing the mask failed: {e}")),
            },
            Err(e) => {
                // A stale mask next to an error would read as this pose's.
                clear_canvas(&canvas);
                Outcome::Failed(e)
            }
        };
        outcome.set(next);
    });

    let on_click = move |ev: web_sys::MouseEvent| {
        let Some(target) = ev
            .current_target()
            .and_then(|t| t.dyn_into::<web_sys::Element>().ok())
        else {
            return;
        };
        let Load::Ready { proj, .. } = load.get_untracked() else {
            return;
        };
        let rect = target.get_bounding_client_rect();
        if rect.width() <= 0.0 || rect.height() <= 0.0 {
            return;
        }
        // The SVG may be scaled by CSS; map client pixels to viewBox units.
        let x = (ev.client_x() as f64 - rect.left()) * proj.width / rect.width();
        let y = (ev.client_y() as f64 - rect.top()) * proj.height / rect.height();
        pick.set(proj.to_latlon(x, y));
    };

    let status = move || match load.get() {
        Load::Fetching => format!("Fetching {SAMPLE_URL} …"),
        Load::Parsing => "Parsing the extract …".to_string(),
        Load::Ready { summary, .. } => summary,
        Load::Failed(_) => String::new(),
    };
    let load_error = move || match load.get() {
        Load::Failed(e) => Some(view! { <p class="error" role="alert">{e}</p> }),
        _ => None,
    };

    let overview = move || {
        let Load::Ready { proj, layers, .. } = load.get() else {
            return None;
        };
        let marker = move || {
            let (x, y) = proj.to_px(pick.get());
            let h = heading.get().to_radians();
            // A 30 px arrow along the heading (clockwise from north, y down).
            let (hx, hy) = (x + 30.0 * h.sin(), y - 30.0 * h.cos());
            (x, y, hx, hy)
        };
        Some(view! {
            <svg
                class="overview"
                width=proj.width
                height=proj.height
                viewBox=format!("0 0 {} {}", proj.width, proj.height)
                on:click=on_click
            >
                <title>"Roads of the sample extract: click to place the camera"</title>
                <rect class="ground" x="0" y="0" width=proj.width height=proj.height></rect>
                {layers
                    .into_iter()
                    .map(|l| view! { <path class=l.class d=l.d></path> })
                    .collect_view()}
                <line
                    class="heading"
                    x1=move || marker().0
                    y1=move || marker().1
                    x2=move || marker().2
                    y2=move || marker().3
                ></line>
                <circle class="camera" r="5" cx=move || marker().0 cy=move || marker().1></circle>
            </svg>
        })
    };

    let result_text = move || {
        match outcome.get() {
        Outcome::Waiting => None,
        Outcome::Drawn {
            render_ms,
            build_ms,
            ..
        } => Some(match build_ms {
            Some(b) => format!(
                "Rendered in {render_ms:.1} ms (styling and indexing the extract for {} first: {b:.0} ms).",
                style.get_untracked()
            ),
            None => format!("Rendered in {render_ms:.1} ms."),
        }),
        Outcome::Failed(_) => None,
    }
    };
    let render_error = move || match outcome.get() {
        Outcome::Failed(e) => Some(view! { <p class="error" role="alert">{e}</p> }),
        _ => None,
    };
    let share = move |c: BevClass| {
        move || match outcome.get() {
            Outcome::Drawn { shares, .. } => shares
                .iter()
                .find(|(k, _)| *k == c)
                .map(|(_, s)| format!("{s:.1} %"))
                .unwrap_or_default(),
            _ => String::new(),
        }
    };
    let legend = BevClass::PAINT_ORDER
        .iter()
        .rev()
        .map(|&c| {
            view! {
                <li>
                    <svg class="swatch" width="14" height="14" viewBox="0 0 14 14">
                        <rect width="14" height="14" fill=c.hex()></rect>
                    </svg>
                    <span class="name">{c.name()}</span>
                    <span class="share">{share(c)}</span>
                </li>
            }
        })
        .collect_view();

    view! {
        <header>
            <h1>"mapit — BEV masks in the browser"</h1>
            <p class="status">{status}</p>
            {load_error}
        </header>
        <main>
            <section class="pick">
                <h2>"Camera"</h2>
                {overview}
                <div class="controls">
                    <label>
                        "Heading "
                        <input
                            type="range"
                            min="0"
                            max="359"
                            step="1"
                            prop:value=move || heading.get()
                            on:input=move |ev| {
                                if let Ok(h) = event_target_value(&ev).parse::<f64>() {
                                    heading.set(h);
                                }
                            }
                        />
                        <output>{move || format!("{:.0}°", heading.get())}</output>
                    </label>
                    <label>
                        "Style "
                        <select on:change=move |ev| {
                            let v = event_target_value(&ev);
                            if let Some(s) = STYLES.into_iter().find(|s| *s == v) {
                                style.set(s);
                            }
                        }>
                            {STYLES
                                .into_iter()
                                .map(|s| view! { <option value=s selected=move || style.get() == s>{s}</option> })
                                .collect_view()}
                        </select>
                    </label>
                    <p class="coords">
                        {move || {
                            let p = pick.get();
                            format!("{:.6}, {:.6}", p.lat, p.lon)
                        }}
                    </p>
                </div>
            </section>
            <section class="mask">
                <h2>"BEV mask (112 m × 112 m, 0.5 m per pixel)"</h2>
                <canvas node_ref=canvas_ref width="224" height="224"></canvas>
                <p class="timing">{result_text}</p>
                {render_error}
                <ul class="legend">{legend}</ul>
                <p class="note">"Frame: Mapper's 50 m window. Red wedge: the camera, looking up."</p>
            </section>
        </main>
    }
}
