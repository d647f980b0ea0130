//! Pixels on canvases: the BEV mask (with the visibility mask and the
//! camera frustum), Mapper's prediction, and the gravity-aligned photo.
//! Canvases are found by element id, so async tasks need no view handles.

use mapit_core::mask::MASK_SIZE;
use mapit_core::metrics::{COL0, GRID, ROW0};
use mapit_core::{BevClass, BevMask, VisibilityMask};
use mapit_mapper::Preprocessed;
use wasm_bindgen::{Clamped, JsCast};
use web_sys::{CanvasRenderingContext2d, HtmlCanvasElement, ImageData};

use crate::net::js_text;

pub const PHOTO: &str = "photo-canvas";
pub const MASK: &str = "mask-canvas";
pub const PRED: &str = "pred-canvas";

fn canvas(id: &str) -> Option<HtmlCanvasElement> {
    web_sys::window()?
        .document()?
        .get_element_by_id(id)?
        .dyn_into()
        .ok()
}

fn context(c: &HtmlCanvasElement) -> Result<CanvasRenderingContext2d, String> {
    c.get_context("2d")
        .map_err(js_text)?
        .ok_or("The browser gave no 2D canvas context.")?
        .dyn_into()
        .map_err(|_| "The canvas context is not 2D.".to_string())
}

fn put(id: &str, rgba: &[u8], w: u32, h: u32) -> Result<CanvasRenderingContext2d, String> {
    let c = canvas(id).ok_or_else(|| format!("The page has no #{id}."))?;
    c.set_width(w);
    c.set_height(h);
    let ctx = context(&c)?;
    let img = ImageData::new_with_u8_clamped_array_and_sh(Clamped(rgba), w, h).map_err(js_text)?;
    ctx.put_image_data(&img, 0.0, 0.0).map_err(js_text)?;
    Ok(ctx)
}

/// Empties a canvas, so a stale picture never sits next to an error.
pub fn clear(id: &str) {
    if let Some(c) = canvas(id) {
        if let Ok(ctx) = context(&c) {
            ctx.clear_rect(0.0, 0.0, c.width() as f64, c.height() as f64);
        }
    }
}

fn rgba_of(rgb: &[u8]) -> Vec<u8> {
    let mut rgba = Vec::with_capacity(rgb.len() / 3 * 4);
    for px in rgb.chunks_exact(3) {
        rgba.extend_from_slice(&[px[0], px[1], px[2], 255]);
    }
    rgba
}

/// The two edges of the horizontal field of view, from the camera at
/// (cx, cy) looking up, out to `len` pixels.
fn frustum(ctx: &CanvasRenderingContext2d, cx: f64, cy: f64, fov_deg: f64, len: f64) {
    let half = (fov_deg / 2.0).to_radians();
    ctx.begin_path();
    ctx.move_to(cx - len * half.sin(), cy - len * half.cos());
    ctx.line_to(cx, cy);
    ctx.line_to(cx + len * half.sin(), cy - len * half.cos());
    ctx.set_stroke_style_str("rgba(220,20,60,0.85)");
    ctx.set_line_width(1.0);
    ctx.stroke();
}

fn camera_mark(ctx: &CanvasRenderingContext2d, x: f64, y: f64, s: f64) {
    ctx.begin_path();
    ctx.move_to(x, y - 6.0 * s);
    ctx.line_to(x - 3.5 * s, y + 4.0 * s);
    ctx.line_to(x + 3.5 * s, y + 4.0 * s);
    ctx.close_path();
    ctx.set_fill_style_str("#dc143c");
    ctx.fill();
}

/// The mask at 1:1, hidden pixels greyed when `visibility` is given, with
/// Mapper's 50 m window, the camera and (for a photo) its field of view.
pub fn mask(
    m: &BevMask,
    visibility: Option<&VisibilityMask>,
    fov: Option<f64>,
) -> Result<(), String> {
    let mut rgba = rgba_of(&m.to_rgb());
    if let Some(v) = visibility {
        for (i, px) in rgba.chunks_exact_mut(4).enumerate() {
            if v.data[i] != mapit_core::mask::VISIBLE {
                for c in &mut px[..3] {
                    *c = (*c as u16 * 2 / 5 + 40) as u8;
                }
            }
        }
    }
    let ctx = put(MASK, &rgba, MASK_SIZE as u32, MASK_SIZE as u32)?;
    ctx.set_stroke_style_str("rgba(0,0,0,0.6)");
    ctx.set_line_width(1.0);
    ctx.stroke_rect(
        COL0 as f64 + 0.5,
        ROW0 as f64 + 0.5,
        GRID as f64 - 1.0,
        GRID as f64 - 1.0,
    );
    if let Some(f) = fov {
        frustum(&ctx, 112.5, 112.5, f, 100.0);
    }
    camera_mark(&ctx, 112.5, 112.0, 1.0);
    Ok(())
}

/// Mapper's prediction on its 100×100 grid: classes with p > 0.5 painted in
/// the mask's palette and order, cells outside the frustum grey.
pub fn prediction(prob: &[f32], valid: &[bool]) -> Result<(), String> {
    let n = GRID * GRID;
    let mut rgba = vec![255u8; n * 4];
    let order: Vec<(usize, BevClass)> = BevClass::PAINT_ORDER
        .iter()
        .filter_map(|c| {
            BevClass::MAPPER
                .iter()
                .position(|m| m == c)
                .map(|k| (k, *c))
        })
        .collect();
    for i in 0..n {
        let px = &mut rgba[i * 4..i * 4 + 4];
        if !valid[i] {
            px[..3].copy_from_slice(&[222, 222, 222]);
            continue;
        }
        for &(k, c) in &order {
            if prob[k * n + i] > 0.5 {
                px[..3].copy_from_slice(&c.color());
            }
        }
    }
    let ctx = put(PRED, &rgba, GRID as u32, GRID as u32)?;
    camera_mark(&ctx, 50.0, 99.0, 0.6);
    Ok(())
}

/// The photo as Mapper sees it: gravity-aligned, the padding cut off.
pub fn photo(input: &Preprocessed, width: usize, height: usize) -> Result<(), String> {
    let shape = input.image.shape();
    let (h, w) = (shape[1], shape[2]);
    let (cw, ch) = (width.min(w), height.min(h));
    let data = input.image.data();
    let mut rgba = vec![255u8; cw * ch * 4];
    for y in 0..ch {
        for x in 0..cw {
            let o = (y * cw + x) * 4;
            for c in 0..3 {
                rgba[o + c] = (data[c * w * h + y * w + x].clamp(0.0, 1.0) * 255.0).round() as u8;
            }
        }
    }
    put(PHOTO, &rgba, cw as u32, ch as u32)?;
    Ok(())
}
