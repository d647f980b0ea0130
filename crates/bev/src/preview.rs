//! Colour previews of masks, with a legend, for people to look at.
//!
//! Colours come from [`BevClass::color`], the one palette every mapit
//! picture uses. Labels are drawn with a tiny built-in bitmap font so the
//! crate needs no font files.

use mapit_core::mask::MASK_SIZE;
use mapit_core::{BevClass, BevMask, VisibilityMask};
use tiny_skia::{Color, Paint, Pixmap, Rect, Transform};

const SCALE: u32 = 2;
const LEGEND_W: u32 = 150;

/// Draws `mask` (2× enlarged) with hidden pixels shaded when `visibility`
/// is given, the camera marked at the bottom of Mapper's view, and a legend.
/// Returns PNG bytes.
pub fn preview_png(mask: &BevMask, visibility: Option<&VisibilityMask>, title: &str) -> Vec<u8> {
    let side = MASK_SIZE as u32 * SCALE;
    let mut pm = Pixmap::new(side + LEGEND_W, side).expect("non-zero size");
    pm.fill(Color::WHITE);
    let rgb = mask.to_rgb();
    let data = pm.data_mut();
    let stride = (side + LEGEND_W) as usize * 4;
    for r in 0..MASK_SIZE {
        for c in 0..MASK_SIZE {
            let mut px = [
                rgb[(r * MASK_SIZE + c) * 3],
                rgb[(r * MASK_SIZE + c) * 3 + 1],
                rgb[(r * MASK_SIZE + c) * 3 + 2],
            ];
            if visibility.is_some_and(|v| !v.is_visible(r, c)) {
                // Hidden: blend halfway to a neutral grey so classes stay
                // legible.
                for v in &mut px {
                    *v = ((*v as u16 + 150) / 2) as u8;
                }
            }
            for dy in 0..SCALE as usize {
                for dx in 0..SCALE as usize {
                    let o = (r * SCALE as usize + dy) * stride + (c * SCALE as usize + dx) * 4;
                    data[o..o + 4].copy_from_slice(&[px[0], px[1], px[2], 255]);
                }
            }
        }
    }
    let mut paint = Paint::default();
    // Mapper's 50 m × 50 m window (rows 12..112, cols 62..162).
    paint.set_color_rgba8(0, 0, 0, 160);
    let s = SCALE as f32;
    for rect in [
        Rect::from_xywh(62.0 * s, 12.0 * s, 100.0 * s, 1.0),
        Rect::from_xywh(62.0 * s, 112.0 * s, 100.0 * s, 1.0),
        Rect::from_xywh(62.0 * s, 12.0 * s, 1.0, 100.0 * s),
        Rect::from_xywh(162.0 * s, 12.0 * s, 1.0, 100.0 * s),
    ]
    .into_iter()
    .flatten()
    {
        pm.fill_rect(rect, &paint, Transform::identity(), None);
    }
    // The camera: a small wedge pointing up at the centre of pixel (112, 112).
    let mut pb = tiny_skia::PathBuilder::new();
    let (cx, cy) = (112.5 * s, 112.5 * s);
    pb.move_to(cx, cy - 7.0);
    pb.line_to(cx - 5.0, cy + 5.0);
    pb.line_to(cx + 5.0, cy + 5.0);
    pb.close();
    if let Some(path) = pb.finish() {
        paint.set_color_rgba8(220, 20, 60, 255);
        pm.fill_path(
            &path,
            &paint,
            tiny_skia::FillRule::Winding,
            Transform::identity(),
            None,
        );
    }

    draw_legend(
        &mut pm,
        side as i32 + 10,
        title,
        &BevClass::PAINT_ORDER,
        true,
    );
    if visibility.is_some() {
        draw_text(
            &mut pm,
            side as i32 + 10,
            34 + 9 * 20 + 6,
            "shaded: hidden",
            [90, 90, 90],
        );
    }
    pm.encode_png()
        .expect("encoding an in-memory pixmap cannot fail")
}

/// The title and a colour swatch with a name per class, top to bottom in
/// reverse paint order (what is painted last is listed first).
fn draw_legend(pm: &mut Pixmap, x0: i32, title: &str, classes: &[BevClass], mark_unused: bool) {
    let mut paint = Paint::default();
    draw_text(pm, x0, 10, &title.to_ascii_lowercase(), [0, 0, 0]);
    for (i, class) in classes.iter().rev().enumerate() {
        let y = 34 + i as i32 * 20;
        let [r, g, b] = class.color();
        paint.set_color_rgba8(r, g, b, 255);
        if let Some(rect) = Rect::from_xywh(x0 as f32, y as f32, 14.0, 14.0) {
            pm.fill_rect(rect, &paint, Transform::identity(), None);
        }
        let used = BevClass::MAPPER.contains(class);
        let label = if used || !mark_unused {
            class.name().to_string()
        } else {
            format!("{} (unused)", class.name())
        };
        let ink = if used { [0, 0, 0] } else { [120, 120, 120] };
        draw_text(pm, x0 + 20, y + 3, &label, ink);
    }
}

/// Draws a Mapper prediction: `probabilities` is `(6, rows, cols)` in
/// Mapper's class order, `valid` the camera frustum. As MIA's viewer does,
/// a cell takes the colour of the first class above 0.25 (void: light grey)
/// and cells outside the frustum are white. Row 0 (farthest) is at the
/// top; the camera sits below the bottom centre. Returns PNG bytes.
pub fn prediction_png(
    probabilities: &[f32],
    valid: &[bool],
    rows: usize,
    cols: usize,
    title: &str,
) -> Vec<u8> {
    const CELL: u32 = 4;
    let (w, h) = (cols as u32 * CELL, rows as u32 * CELL);
    let mut pm = Pixmap::new(w + LEGEND_W, h.max(34 + 6 * 20 + 10)).expect("non-zero size");
    pm.fill(Color::WHITE);
    let stride = (w + LEGEND_W) as usize * 4;
    let plane = rows * cols;
    let data = pm.data_mut();
    for r in 0..rows {
        for c in 0..cols {
            let i = r * cols + c;
            let px = if !valid.get(i).copied().unwrap_or(false) {
                [255, 255, 255]
            } else {
                (0..BevClass::MAPPER.len())
                    .find(|&k| probabilities.get(k * plane + i).is_some_and(|&p| p > 0.25))
                    .map(|k| BevClass::MAPPER[k].color())
                    .unwrap_or([228, 228, 228])
            };
            for dy in 0..CELL as usize {
                for dx in 0..CELL as usize {
                    let o = (r * CELL as usize + dy) * stride + (c * CELL as usize + dx) * 4;
                    data[o..o + 4].copy_from_slice(&[px[0], px[1], px[2], 255]);
                }
            }
        }
    }
    // MIA's viewer gives precedence to earlier classes: list them first.
    let order: Vec<BevClass> = BevClass::MAPPER.iter().rev().copied().collect();
    draw_legend(&mut pm, w as i32 + 10, title, &order, false);
    pm.encode_png()
        .expect("encoding an in-memory pixmap cannot fail")
}

/// 5×7 glyphs, one row per byte (bit 4 is the leftmost column).
fn glyph(ch: char) -> [u8; 7] {
    match ch {
        'a' => [0, 0, 14, 1, 15, 17, 15],
        'b' => [16, 16, 22, 25, 17, 17, 30],
        'c' => [0, 0, 14, 16, 16, 17, 14],
        'd' => [1, 1, 13, 19, 17, 17, 15],
        'e' => [0, 0, 14, 17, 31, 16, 14],
        'f' => [6, 9, 8, 28, 8, 8, 8],
        'g' => [0, 15, 17, 17, 15, 1, 14],
        'h' => [16, 16, 22, 25, 17, 17, 17],
        'i' => [4, 0, 12, 4, 4, 4, 14],
        'j' => [2, 0, 6, 2, 2, 18, 12],
        'k' => [16, 16, 18, 20, 24, 20, 18],
        'l' => [12, 4, 4, 4, 4, 4, 14],
        'm' => [0, 0, 26, 21, 21, 17, 17],
        'n' => [0, 0, 22, 25, 17, 17, 17],
        'o' => [0, 0, 14, 17, 17, 17, 14],
        'p' => [0, 0, 30, 17, 30, 16, 16],
        'q' => [0, 0, 13, 19, 15, 1, 1],
        'r' => [0, 0, 22, 25, 16, 16, 16],
        's' => [0, 0, 14, 16, 14, 1, 30],
        't' => [8, 8, 28, 8, 8, 9, 6],
        'u' => [0, 0, 17, 17, 17, 19, 13],
        'v' => [0, 0, 17, 17, 17, 10, 4],
        'w' => [0, 0, 17, 17, 21, 21, 10],
        'x' => [0, 0, 17, 10, 4, 10, 17],
        'y' => [0, 0, 17, 17, 15, 1, 14],
        'z' => [0, 0, 31, 2, 4, 8, 31],
        '0' => [14, 17, 19, 21, 25, 17, 14],
        '1' => [4, 12, 4, 4, 4, 4, 14],
        '2' => [14, 17, 1, 2, 4, 8, 31],
        '3' => [31, 2, 4, 2, 1, 17, 14],
        '4' => [2, 6, 10, 18, 31, 2, 2],
        '5' => [31, 16, 30, 1, 1, 17, 14],
        '6' => [6, 8, 16, 30, 17, 17, 14],
        '7' => [31, 1, 2, 4, 8, 8, 8],
        '8' => [14, 17, 17, 14, 17, 17, 14],
        '9' => [14, 17, 17, 15, 1, 2, 12],
        '-' => [0, 0, 0, 31, 0, 0, 0],
        '_' => [0, 0, 0, 0, 0, 0, 31],
        '.' => [0, 0, 0, 0, 0, 12, 12],
        ':' => [0, 12, 12, 0, 12, 12, 0],
        '(' => [2, 4, 8, 8, 8, 4, 2],
        ')' => [8, 4, 2, 2, 2, 4, 8],
        _ => [0; 7],
    }
}

fn draw_text(pm: &mut Pixmap, x: i32, y: i32, text: &str, rgb: [u8; 3]) {
    let (w, h) = (pm.width() as i32, pm.height() as i32);
    let data = pm.data_mut();
    for (i, ch) in text.chars().take(20).enumerate() {
        let g = glyph(ch);
        for (row, bits) in g.iter().enumerate() {
            for col in 0..5 {
                if bits & (1 << (4 - col)) != 0 {
                    let (px, py) = (x + i as i32 * 6 + col, y + row as i32);
                    if px >= 0 && px < w && py >= 0 && py < h {
                        let o = ((py * w + px) * 4) as usize;
                        data[o..o + 4].copy_from_slice(&[rgb[0], rgb[1], rgb[2], 255]);
                    }
                }
            }
        }
    }
}
