//! The site's pictures: JPEG thumbnails of the photos and PNG pictures of
//! the masks.
//!
//! Thumbnails are area averages (each output pixel is the mean of the
//! source pixels it covers, fractions included): a 4× reduction of a
//! cobbled street then shows grey cobbles, not the moiré that point
//! sampling gives. Mask pictures take their colours from
//! [`BevClass::color`](mapit_core::BevClass::color) through [`BevMask::to_rgb`], the one palette the
//! CLI previews and the app use, so the legend on the site means the same
//! thing as everywhere else.

use mapit_core::mask::MASK_SIZE;
use mapit_core::{BevMask, VisibilityMask};

use crate::SiteError;

/// An RGB8 picture, row-major.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Rgb8 {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `width·height·3` bytes.
    pub data: Vec<u8>,
}

impl Rgb8 {
    /// Checks that the data has the right length for the size.
    pub fn new(width: usize, height: usize, data: Vec<u8>) -> Result<Rgb8, SiteError> {
        if width == 0 || height == 0 || data.len() != width * height * 3 {
            return Err(SiteError::ImageSize {
                width,
                height,
                bytes: data.len(),
            });
        }
        Ok(Rgb8 {
            width,
            height,
            data,
        })
    }
}

/// Longest side of a gallery thumbnail, pixels (shown at about 240 CSS px;
/// 320 keeps them sharp on 1.3× screens at ~20 KB each).
pub const THUMB_SIDE: usize = 320;

/// Longest side of the photo on a sample page; MIA's undistorted images
/// (512 px) are kept as they are.
pub const PHOTO_SIDE: usize = 1024;

/// JPEG quality of thumbnails and re-encoded photos.
pub const JPEG_QUALITY: u8 = 82;

/// Most bytes a thumbnail may take: a busy photo is encoded again at lower
/// qualities until it fits, which keeps a gallery page of 48 pairs under
/// 2 MB (street photos come out at 15–20 KB at [`JPEG_QUALITY`]).
pub const THUMB_MAX_BYTES: usize = 30_000;

/// Largest photo side decoded, pixels.
pub const MAX_SIDE: usize = 8192;

/// Decodes a JPEG into RGB8 (greyscale and CMYK are converted); photos
/// wider or taller than [`MAX_SIDE`] are refused.
pub fn decode_jpeg(bytes: &[u8]) -> Result<Rgb8, SiteError> {
    // MIA's photos are at most 2048 px; a header claiming more than
    // MAX_SIDE is refused before gigabytes are allocated for it.
    let img = mapit_photo::decode_rgb(bytes, MAX_SIDE as u32)
        .map_err(|e| SiteError::JpegDecode(e.to_string()))?;
    Rgb8::new(img.width as usize, img.height as usize, img.data)
}

/// The size of `width × height` scaled to fit in `max_side × max_side`,
/// never enlarged, at least 1×1.
pub fn fit(width: usize, height: usize, max_side: usize) -> (usize, usize) {
    let long = width.max(height);
    if long <= max_side || long == 0 {
        return (width.max(1), height.max(1));
    }
    let s = max_side as f64 / long as f64;
    (
        ((width as f64 * s).round() as usize).clamp(1, max_side),
        ((height as f64 * s).round() as usize).clamp(1, max_side),
    )
}

/// For each output index along one axis, the source indices it covers and
/// their weights (the covered fraction of each, normalised to sum to 1).
fn area_weights(src: usize, dst: usize) -> Vec<Vec<(usize, f32)>> {
    let scale = src as f64 / dst as f64;
    (0..dst)
        .map(|o| {
            let (a, b) = (o as f64 * scale, ((o + 1) as f64 * scale).min(src as f64));
            let mut w = Vec::new();
            let mut i = a.floor() as usize;
            while (i as f64) < b && i < src {
                let cover = (b.min(i as f64 + 1.0) - a.max(i as f64)).max(0.0);
                if cover > 0.0 {
                    w.push((i, (cover / (b - a)) as f32));
                }
                i += 1;
            }
            w
        })
        .collect()
}

/// Area-average resampling to `width × height` (meant for reductions; an
/// enlargement repeats pixels). Separable: rows first, then columns.
pub fn downscale(img: &Rgb8, width: usize, height: usize) -> Rgb8 {
    let (width, height) = (width.max(1), height.max(1));
    if (width, height) == (img.width, img.height) {
        return img.clone();
    }
    let wx = area_weights(img.width, width);
    let wy = area_weights(img.height, height);
    // Horizontal pass into f32, one row of the source at a time.
    let mut tmp = vec![0f32; width * img.height * 3];
    for y in 0..img.height {
        let row = &img.data[y * img.width * 3..(y + 1) * img.width * 3];
        for (x, ws) in wx.iter().enumerate() {
            let mut acc = [0f32; 3];
            for &(i, w) in ws {
                for c in 0..3 {
                    acc[c] += row[i * 3 + c] as f32 * w;
                }
            }
            tmp[(y * width + x) * 3..][..3].copy_from_slice(&acc);
        }
    }
    let mut out = vec![0u8; width * height * 3];
    for (y, ws) in wy.iter().enumerate() {
        for x in 0..width {
            let mut acc = [0f32; 3];
            for &(j, w) in ws {
                for c in 0..3 {
                    acc[c] += tmp[(j * width + x) * 3 + c] * w;
                }
            }
            for c in 0..3 {
                out[(y * width + x) * 3 + c] = acc[c].round().clamp(0.0, 255.0) as u8;
            }
        }
    }
    Rgb8 {
        width,
        height,
        data: out,
    }
}

/// Encodes RGB8 as a baseline JPEG, 4:2:0, standard Huffman tables.
///
/// Optimised Huffman tables would save a few per cent, but zune-jpeg 0.4
/// (the decoder the rest of mapit uses) rejects jpeg-encoder's optimised
/// 4:2:0 output when the height is not a multiple of 16, although libjpeg
/// reads it: standard tables keep every thumbnail readable by both.
pub fn encode_jpeg(img: &Rgb8, quality: u8) -> Result<Vec<u8>, SiteError> {
    let (w, h) = (
        u16::try_from(img.width)
            .map_err(|_| SiteError::JpegEncode("wider than 65535 px".into()))?,
        u16::try_from(img.height)
            .map_err(|_| SiteError::JpegEncode("taller than 65535 px".into()))?,
    );
    let mut out = Vec::new();
    let mut e = jpeg_encoder::Encoder::new(&mut out, quality);
    e.set_sampling_factor(jpeg_encoder::SamplingFactor::R_4_2_0);
    e.encode(&img.data, w, h, jpeg_encoder::ColorType::Rgb)
        .map_err(|e| SiteError::JpegEncode(e.to_string()))?;
    Ok(out)
}

/// What [`photo_and_thumbnail`] makes of one photo.
#[derive(Clone, Debug)]
pub struct PhotoSet {
    /// The gallery thumbnail (JPEG).
    pub thumb: Vec<u8>,
    /// The sample page's photo (JPEG): the original bytes when it already
    /// fits in [`PHOTO_SIDE`], else a re-encoded reduction.
    pub photo: Vec<u8>,
    /// Size of the original, pixels.
    pub original: (usize, usize),
}

/// Decodes a photo once and makes its thumbnail and page-sized version.
pub fn photo_and_thumbnail(jpeg: &[u8]) -> Result<PhotoSet, SiteError> {
    let img = decode_jpeg(jpeg)?;
    let (tw, th) = fit(img.width, img.height, THUMB_SIDE);
    let small = downscale(&img, tw, th);
    let mut thumb = encode_jpeg(&small, JPEG_QUALITY)?;
    for q in [65, 50, 35] {
        if thumb.len() <= THUMB_MAX_BYTES {
            break;
        }
        thumb = encode_jpeg(&small, q)?;
    }
    let (pw, ph) = fit(img.width, img.height, PHOTO_SIDE);
    let photo = if (pw, ph) == (img.width, img.height) {
        jpeg.to_vec()
    } else {
        encode_jpeg(&downscale(&img, pw, ph), JPEG_QUALITY)?
    };
    Ok(PhotoSet {
        thumb,
        photo,
        original: (img.width, img.height),
    })
}

/// Grey that hidden pixels are blended halfway towards, as in
/// `mapit_bev::preview`, so the two pictures of a mask agree.
const HIDDEN_GREY: u16 = 150;

fn rgb_png(width: usize, height: usize, rgb: &[u8]) -> Result<Vec<u8>, SiteError> {
    let mut pm =
        tiny_skia::Pixmap::new(width as u32, height as u32).ok_or(SiteError::ImageSize {
            width,
            height,
            bytes: rgb.len(),
        })?;
    for (px, c) in pm.data_mut().chunks_exact_mut(4).zip(rgb.chunks_exact(3)) {
        px.copy_from_slice(&[c[0], c[1], c[2], 255]);
    }
    pm.encode_png()
        .map_err(|e| SiteError::PngEncode(e.to_string()))
}

/// The mask at 1 px per cell (224 × 224) in the shared palette on white,
/// with pixels hidden from the camera shaded when `visibility` is given: the
/// gallery's picture.
pub fn mask_png(mask: &BevMask, visibility: Option<&VisibilityMask>) -> Result<Vec<u8>, SiteError> {
    let mut rgb = mask.to_rgb();
    if let Some(v) = visibility {
        for (i, px) in rgb.chunks_exact_mut(3).enumerate() {
            if !v.is_visible(i / MASK_SIZE, i % MASK_SIZE) {
                for c in px {
                    *c = ((*c as u16 + HIDDEN_GREY) / 2) as u8;
                }
            }
        }
    }
    rgb_png(MASK_SIZE, MASK_SIZE, &rgb)
}

/// Colour of visible pixels in the visibility picture.
pub const VISIBLE_RGB: [u8; 3] = [255, 255, 255];
/// Colour of hidden pixels in the visibility picture.
pub const HIDDEN_RGB: [u8; 3] = [90, 90, 96];

/// The visibility mask as a picture: visible white, hidden dark grey.
pub fn visibility_png(v: &VisibilityMask) -> Result<Vec<u8>, SiteError> {
    if v.data.len() != MASK_SIZE * MASK_SIZE {
        return Err(SiteError::Mask(format!(
            "visibility mask of {} values, expected 224 × 224",
            v.data.len()
        )));
    }
    let rgb: Vec<u8> = v
        .data
        .iter()
        .flat_map(|&x| {
            if x == mapit_core::mask::VISIBLE {
                VISIBLE_RGB
            } else {
                HIDDEN_RGB
            }
        })
        .collect();
    rgb_png(MASK_SIZE, MASK_SIZE, &rgb)
}

/// The sample page's mask picture: `mapit_bev`'s preview (2×, legend,
/// Mapper's window and the camera marked), the same picture `mapit bev
/// --preview` writes.
pub fn preview_png(mask: &BevMask, visibility: Option<&VisibilityMask>, title: &str) -> Vec<u8> {
    mapit_bev::preview::preview_png(mask, visibility, title)
}

#[cfg(test)]
mod tests {
    use super::*;
    use mapit_core::BevClass;

    fn decode_png(bytes: &[u8]) -> (u32, u32, Vec<u8>) {
        let pm = tiny_skia::Pixmap::decode_png(bytes).unwrap();
        (pm.width(), pm.height(), pm.data().to_vec())
    }

    #[test]
    fn fit_keeps_aspect_and_never_enlarges() {
        assert_eq!(fit(1024, 768, 320), (320, 240));
        assert_eq!(fit(768, 1024, 320), (240, 320));
        assert_eq!(fit(512, 384, 1024), (512, 384));
        assert_eq!(fit(10_000, 1, 320), (320, 1));
        assert_eq!(fit(0, 0, 320), (1, 1));
    }

    #[test]
    fn area_average_is_exact_on_blocks_and_keeps_the_mean() {
        // 4×2 → 2×1: each output pixel is the mean of a 2×2 block.
        let px = |v: u8| [v, v, v];
        let data: Vec<u8> = [10, 20, 100, 200, 30, 40, 0, 60]
            .iter()
            .flat_map(|&v| px(v))
            .collect();
        let img = Rgb8::new(4, 2, data).unwrap();
        let d = downscale(&img, 2, 1);
        assert_eq!(d.data, vec![25, 25, 25, 90, 90, 90]);
        // A non-integer ratio (3 → 2): weights 1, ½ | ½, 1 of [0, 90, 180].
        let img = Rgb8::new(3, 1, [0, 90, 180].iter().flat_map(|&v| px(v)).collect()).unwrap();
        assert_eq!(downscale(&img, 2, 1).data, vec![30, 30, 30, 150, 150, 150]);
        // A uniform picture stays uniform at any size.
        let img = Rgb8::new(97, 61, [37, 120, 201].repeat(97 * 61)).unwrap();
        let d = downscale(&img, 13, 7);
        assert!(d.data.chunks(3).all(|c| c == [37, 120, 201]));
        // A fine checkerboard averages to mid grey instead of aliasing.
        let cb: Vec<u8> = (0..64 * 64)
            .flat_map(|i| px(if (i % 64 + i / 64) % 2 == 0 { 0 } else { 255 }))
            .collect();
        let d = downscale(&Rgb8::new(64, 64, cb).unwrap(), 5, 5);
        assert!(
            d.data.iter().all(|&v| (118..=137).contains(&v)),
            "{:?}",
            d.data
        );
    }

    #[test]
    fn thumbnails_of_a_real_photo() {
        let path = mapit_fixtures::path("images/lund/01.jpg");
        let Ok(jpeg) = std::fs::read(&path) else {
            panic!("fixture {} not readable", path.display());
        };
        let set = photo_and_thumbnail(&jpeg).unwrap();
        assert_eq!(set.original, (1024, 768));
        let t = decode_jpeg(&set.thumb).unwrap();
        assert_eq!((t.width, t.height), (320, 240));
        assert!(
            set.thumb.len() < 60_000,
            "thumbnail of {} bytes",
            set.thumb.len()
        );
        // 1024 px fits the page size: the original bytes are kept.
        assert_eq!(set.photo, jpeg);
        // The thumbnail looks like the photo: mean colours agree.
        let orig = decode_jpeg(&jpeg).unwrap();
        let mean = |i: &Rgb8| i.data.iter().map(|&v| v as f64).sum::<f64>() / i.data.len() as f64;
        assert!((mean(&orig) - mean(&t)).abs() < 3.0);
        assert!(matches!(
            photo_and_thumbnail(b"\xFF\xD8garbage"),
            Err(SiteError::JpegDecode(_))
        ));
        assert!(matches!(
            photo_and_thumbnail(b"GIF89a"),
            Err(SiteError::JpegDecode(_))
        ));
        assert!(photo_and_thumbnail(&jpeg[..jpeg.len() / 50]).is_err());
    }

    #[test]
    fn busy_thumbnails_are_encoded_smaller() {
        // Noise is the worst case for JPEG: at quality 82 a 320 × 240 of
        // it takes ~100 KB.
        let mut x: u32 = 1;
        let noise: Vec<u8> = (0..640 * 480 * 3)
            .map(|_| {
                x = x.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                (x >> 24) as u8
            })
            .collect();
        let img = Rgb8::new(640, 480, noise).unwrap();
        let jpeg = encode_jpeg(&img, 95).unwrap();
        let first = encode_jpeg(&downscale(&img, 320, 240), JPEG_QUALITY).unwrap();
        assert!(
            first.len() > THUMB_MAX_BYTES,
            "noise should not fit at full quality"
        );
        let set = photo_and_thumbnail(&jpeg).unwrap();
        assert!(set.thumb.len() < first.len());
        let t = decode_jpeg(&set.thumb).unwrap();
        assert_eq!((t.width, t.height), (320, 240));
    }

    #[test]
    fn oversized_headers_are_refused() {
        let img = Rgb8::new(16, 16, [1, 2, 3].repeat(256)).unwrap();
        let mut jpeg = encode_jpeg(&img, 90).unwrap();
        // SOF0: FF C0, length (2), precision (1), height (2), width (2).
        let sof = jpeg.windows(2).position(|w| w == [0xFF, 0xC0]).unwrap();
        jpeg[sof + 5..sof + 9].copy_from_slice(&[0x4E, 0x20, 0x4E, 0x20]); // 20000 × 20000
        assert!(matches!(decode_jpeg(&jpeg), Err(SiteError::JpegDecode(_))));
    }

    #[test]
    fn jpeg_round_trip() {
        // Sizes that are not whole 16-pixel MCUs included (zune-jpeg
        // rejects optimised Huffman tables there; see encode_jpeg).
        for (w, h) in [(16, 8), (17, 9), (1, 1), (320, 240), (33, 7)] {
            let img = Rgb8::new(w, h, [200, 30, 40].repeat(w * h)).unwrap();
            let back = decode_jpeg(&encode_jpeg(&img, 90).unwrap()).unwrap();
            assert_eq!((back.width, back.height), (w, h));
            assert!(back
                .data
                .chunks(3)
                .all(|c| (c[0] as i32 - 200).abs() < 8 && (c[1] as i32 - 30).abs() < 8));
        }
    }

    #[test]
    fn mask_pictures_use_the_palette() {
        let mut m = BevMask::new();
        m.set(0, 0, BevClass::Road, true);
        m.set(0, 1, BevClass::Building, true);
        m.set(0, 1, BevClass::Road, true); // building is painted over road
        let mut vis = VisibilityMask {
            data: vec![0; 224 * 224],
        };
        vis.data[2] = mapit_core::mask::HIDDEN;
        let (w, h, px) = decode_png(&mask_png(&m, Some(&vis)).unwrap());
        assert_eq!((w, h), (224, 224));
        assert_eq!(px[0..3], BevClass::Road.color());
        assert_eq!(px[4..7], BevClass::Building.color());
        // Hidden empty ground: white blended halfway to grey.
        assert_eq!(px[8..11], [202, 202, 202]);
        assert_eq!(px[12..15], [255, 255, 255]);
        let (_, _, vp) = decode_png(&visibility_png(&vis).unwrap());
        assert_eq!(vp[0..3], VISIBLE_RGB);
        assert_eq!(vp[8..11], HIDDEN_RGB);
        assert!(visibility_png(&VisibilityMask { data: vec![0; 3] }).is_err());
        let p = preview_png(&m, Some(&vis), "x");
        assert!(p.starts_with(b"\x89PNG"));
    }
}
