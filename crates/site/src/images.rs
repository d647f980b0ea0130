//! The site's pictures: JPEG thumbnails of the photos and PNG pictures of
//! the masks.
//!
//! Thumbnails are area averages (each output pixel is the mean of the
//! source pixels it covers, fractions included): a 4× reduction of a
//! cobbled street then shows grey cobbles, not the moiré that point
//! sampling gives. The averaging is [`mapit_photo::resample::resize_area`],
//! the resampler the data engine shrinks its photos with, so the project has
//! one. Mask pictures take their colours from
//! [`BevClass::color`](mapit_core::BevClass::color) through [`BevMask::to_rgb`], the one palette the
//! CLI previews and the app use, so the legend on the site means the same
//! thing as everywhere else.

use mapit_core::mask::{MASK_SIZE, NUM_CLASSES};
use mapit_core::{BevClass, BevMask, VisibilityMask};
use mapit_photo::resample::resize_area;
use mapit_photo::Rgb8Image;

use crate::SiteError;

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
pub fn decode_jpeg(bytes: &[u8]) -> Result<Rgb8Image, SiteError> {
    // MIA's photos are at most 2048 px; a header claiming more than
    // MAX_SIDE is refused before gigabytes are allocated for it.
    mapit_photo::decode_rgb(bytes, MAX_SIDE as u32)
        .map_err(|e| SiteError::JpegDecode(e.to_string()))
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

/// Encodes RGB8 as a baseline JPEG, 4:2:0, standard Huffman tables.
///
/// Optimised Huffman tables would save a few per cent, but zune-jpeg 0.4
/// (the decoder the rest of mapit uses) rejects jpeg-encoder's optimised
/// 4:2:0 output when the height is not a multiple of 16, although libjpeg
/// reads it: standard tables keep every thumbnail readable by both.
pub fn encode_jpeg(img: &Rgb8Image, quality: u8) -> Result<Vec<u8>, SiteError> {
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
    let (w, h) = (img.width as usize, img.height as usize);
    let thumb = thumb_of(&img, THUMB_SIDE, THUMB_MAX_BYTES)?;
    let (pw, ph) = fit(w, h, PHOTO_SIDE);
    let photo = if (pw, ph) == (w, h) {
        jpeg.to_vec()
    } else {
        encode_jpeg(&resize_area(&img, pw as u32, ph as u32)?, JPEG_QUALITY)?
    };
    Ok(PhotoSet {
        thumb,
        photo,
        original: (w, h),
    })
}

/// The thumbnail of `img`: fitted in `side`, encoded at [`JPEG_QUALITY`]
/// and again at lower qualities while it takes more than `max_bytes`.
fn thumb_of(img: &Rgb8Image, side: usize, max_bytes: usize) -> Result<Vec<u8>, SiteError> {
    let (tw, th) = fit(img.width as usize, img.height as usize, side);
    let small = resize_area(img, tw as u32, th as u32)?;
    let mut thumb = encode_jpeg(&small, JPEG_QUALITY)?;
    for q in [65, 50, 35] {
        if thumb.len() <= max_bytes {
            break;
        }
        thumb = encode_jpeg(&small, q)?;
    }
    Ok(thumb)
}

/// Longest side of a gallery thumbnail on a site that links the dataset's
/// photos: a gallery card shows its photo 130 to 230 CSS px wide, and
/// MIA's 512 px photos halve exactly, which `resize_area` does in a
/// fraction of the time of any other factor.
pub const LINKED_THUMB_SIDE: usize = 256;

/// Most bytes a [`LINKED_THUMB_SIDE`] thumbnail may take
/// ([`THUMB_MAX_BYTES`] for its smaller area).
pub const LINKED_THUMB_MAX_BYTES: usize = 19_000;

/// The gallery thumbnail alone, for a site that shows the dataset's own
/// photo on its sample pages.
pub fn thumbnail(jpeg: &[u8]) -> Result<Vec<u8>, SiteError> {
    thumb_of(
        &decode_jpeg(jpeg)?,
        LINKED_THUMB_SIDE,
        LINKED_THUMB_MAX_BYTES,
    )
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
    rgb_png(MASK_SIZE, MASK_SIZE, &shaded_rgb(mask, visibility))
}

/// A colour blended halfway towards the grey of hidden pixels.
fn shade(c: [u8; 3]) -> [u8; 3] {
    c.map(|v| ((v as u16 + HIDDEN_GREY) / 2) as u8)
}

/// The mask in the palette, hidden pixels blended towards grey.
fn shaded_rgb(mask: &BevMask, visibility: Option<&VisibilityMask>) -> Vec<u8> {
    let mut rgb = mask.to_rgb();
    if let Some(v) = visibility {
        for (i, px) in rgb.chunks_exact_mut(3).enumerate() {
            if !v.is_visible(i / MASK_SIZE, i % MASK_SIZE) {
                px.copy_from_slice(&shade([px[0], px[1], px[2]]));
            }
        }
    }
    rgb
}

/// [`mask_png`]'s picture as an 8-bit palette PNG: the same pixels in
/// fewer bytes and far less time, for a site that links the dataset (its
/// gallery and its sample pages both show this one picture).
pub fn mask_png_indexed(
    mask: &BevMask,
    visibility: Option<&VisibilityMask>,
) -> Result<Vec<u8>, SiteError> {
    // Entry 0 is the white ground, 1 + k the k-th class of the paint
    // order; the same again shaded, for pixels hidden from the camera.
    const SHADED: u8 = 1 + NUM_CLASSES as u8;
    let plain: Vec<[u8; 3]> = std::iter::once([255, 255, 255])
        .chain(BevClass::PAINT_ORDER.iter().map(|c| c.color()))
        .collect();
    let palette: Vec<[u8; 3]> = plain
        .iter()
        .copied()
        .chain(plain.iter().map(|&c| shade(c)))
        .collect();
    // The entry of each set of channels (bit c for channel c): as in
    // `BevMask::to_rgb`, the class painted last shows.
    let mut top = [0u8; 1 << NUM_CLASSES];
    for (set, t) in top.iter_mut().enumerate() {
        *t = BevClass::PAINT_ORDER
            .iter()
            .rposition(|c| set & (1 << c.channel()) != 0)
            .map_or(0, |k| k as u8 + 1);
    }
    if let Some(v) = visibility {
        check_visibility(v)?;
    }
    let set = |px: &[u8]| {
        // A mask's values are 0 or 1, so one multiplication gathers bytes
        // 0..8 into the top byte (bit k from byte k; the partial products
        // never overlap, so nothing carries) and byte 8 is bit 8: an
        // eighth of the time of testing the nine bytes one by one, which
        // took a tenth of a linked site's CPU.
        let low = u64::from_le_bytes(px[..8].try_into().expect("9 bytes")) & 0x0101_0101_0101_0101;
        (low.wrapping_mul(0x0102_0408_1020_4080) >> 56) as usize | usize::from(px[8] & 1) << 8
    };
    const _: () = assert!(NUM_CLASSES == 9, "`set` reads 9 channels");
    let pixels = mask.as_bytes().chunks_exact(NUM_CLASSES);
    let indices: Vec<u8> = match visibility {
        None => pixels.map(|px| top[set(px)]).collect(),
        Some(v) => pixels
            .zip(&v.data)
            .map(|(px, &vis)| {
                top[set(px)]
                    + if vis != mapit_core::mask::VISIBLE {
                        SHADED
                    } else {
                        0
                    }
            })
            .collect(),
    };
    indexed_png(
        MASK_SIZE,
        MASK_SIZE,
        &palette,
        png::BitDepth::Eight,
        &indices,
    )
}

/// [`visibility_png`]'s picture as a 1-bit palette PNG.
pub fn visibility_png_indexed(v: &VisibilityMask) -> Result<Vec<u8>, SiteError> {
    check_visibility(v)?;
    let stride = MASK_SIZE.div_ceil(8);
    let mut rows = vec![0u8; stride * MASK_SIZE];
    for (row, bits) in v
        .data
        .chunks_exact(MASK_SIZE)
        .zip(rows.chunks_exact_mut(stride))
    {
        for (px, byte) in row.chunks(8).zip(bits.iter_mut()) {
            for (k, &x) in px.iter().enumerate() {
                if x != mapit_core::mask::VISIBLE {
                    *byte |= 0x80 >> k;
                }
            }
        }
    }
    indexed_png(
        MASK_SIZE,
        MASK_SIZE,
        &[VISIBLE_RGB, HIDDEN_RGB],
        png::BitDepth::One,
        &rows,
    )
}

/// Size above which a palette PNG is compressed again with zlib.
const RECOMPRESS_ABOVE: usize = 6_000;

/// A palette PNG of packed rows, with fdeflate's fastest deflate after
/// each row's best filter: for a street mask, a tenth of the time of
/// zlib's levels at about the same size (roads and blocks run across the
/// rows, so a row is mostly the one above). A busy picture, which that
/// deflate leaves large, is compressed again with zlib's default level.
fn indexed_png(
    width: usize,
    height: usize,
    palette: &[[u8; 3]],
    depth: png::BitDepth,
    rows: &[u8],
) -> Result<Vec<u8>, SiteError> {
    let fast = indexed_png_with(
        width,
        height,
        palette,
        depth,
        rows,
        png::DeflateCompression::FdeflateUltraFast,
    )?;
    if fast.len() <= RECOMPRESS_ABOVE {
        return Ok(fast);
    }
    indexed_png_with(
        width,
        height,
        palette,
        depth,
        rows,
        png::DeflateCompression::Level(6),
    )
}

fn indexed_png_with(
    width: usize,
    height: usize,
    palette: &[[u8; 3]],
    depth: png::BitDepth,
    rows: &[u8],
    deflate: png::DeflateCompression,
) -> Result<Vec<u8>, SiteError> {
    let mut out = Vec::new();
    let err = |e: png::EncodingError| SiteError::PngEncode(e.to_string());
    let mut e = png::Encoder::new(&mut out, width as u32, height as u32);
    e.set_color(png::ColorType::Indexed);
    e.set_depth(depth);
    e.set_palette(palette.concat());
    e.set_deflate_compression(deflate);
    e.set_filter(png::Filter::Adaptive);
    let mut w = e.write_header().map_err(err)?;
    w.write_image_data(rows).map_err(err)?;
    w.finish().map_err(err)?;
    Ok(out)
}

fn check_visibility(v: &VisibilityMask) -> Result<(), SiteError> {
    if v.data.len() != MASK_SIZE * MASK_SIZE {
        return Err(SiteError::Mask(format!(
            "visibility mask of {} values, expected 224 × 224",
            v.data.len()
        )));
    }
    Ok(())
}

/// Colour of visible pixels in the visibility picture.
pub const VISIBLE_RGB: [u8; 3] = [255, 255, 255];
/// Colour of hidden pixels in the visibility picture.
pub const HIDDEN_RGB: [u8; 3] = [90, 90, 96];

/// The visibility mask as a picture: visible white, hidden dark grey.
pub fn visibility_png(v: &VisibilityMask) -> Result<Vec<u8>, SiteError> {
    check_visibility(v)?;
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
        let img = Rgb8Image::new(4, 2, data).unwrap();
        let d = resize_area(&img, 2, 1).unwrap();
        assert_eq!(d.data, vec![25, 25, 25, 90, 90, 90]);
        // A non-integer ratio (3 → 2): weights 1, ½ | ½, 1 of [0, 90, 180].
        let img = Rgb8Image::new(3, 1, [0, 90, 180].iter().flat_map(|&v| px(v)).collect()).unwrap();
        assert_eq!(
            resize_area(&img, 2, 1).unwrap().data,
            vec![30, 30, 30, 150, 150, 150]
        );
        // A uniform picture stays uniform at any size.
        let img = Rgb8Image::new(97, 61, [37, 120, 201].repeat(97 * 61)).unwrap();
        let d = resize_area(&img, 13, 7).unwrap();
        assert!(d.data.chunks(3).all(|c| c == [37, 120, 201]));
        // A fine checkerboard averages to mid grey instead of aliasing.
        let cb: Vec<u8> = (0..64 * 64)
            .flat_map(|i| px(if (i % 64 + i / 64) % 2 == 0 { 0 } else { 255 }))
            .collect();
        let d = resize_area(&Rgb8Image::new(64, 64, cb).unwrap(), 5, 5).unwrap();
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
        let mean =
            |i: &Rgb8Image| i.data.iter().map(|&v| v as f64).sum::<f64>() / i.data.len() as f64;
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
        let img = Rgb8Image::new(640, 480, noise).unwrap();
        let jpeg = encode_jpeg(&img, 95).unwrap();
        let first = encode_jpeg(&resize_area(&img, 320, 240).unwrap(), JPEG_QUALITY).unwrap();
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
        let img = Rgb8Image::new(16, 16, [1, 2, 3].repeat(256)).unwrap();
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
            let img = Rgb8Image::new(w, h, [200, 30, 40].repeat((w * h) as usize)).unwrap();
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

    #[test]
    fn palette_pictures_have_the_same_pixels_in_fewer_bytes() {
        let mut m = BevMask::new();
        for r in 0..224 {
            for c in 0..224 {
                let k =
                    [BevClass::Road, BevClass::Building, BevClass::Sidewalk][(r / 20 + c / 30) % 3];
                m.set(r, c, k, (r * 7 + c) % 5 != 0);
            }
        }
        // Every class, overlapping in every way, in one corner.
        let mut x: u32 = 3;
        for r in 0..40 {
            for c in 0..40 {
                for k in BevClass::ALL {
                    x = x.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                    m.set(r, c, k, x >> 30 == 0);
                }
            }
        }
        let mut vis = VisibilityMask {
            data: vec![0; 224 * 224],
        };
        for i in (0..224 * 224).filter(|i| i % 224 > 150) {
            vis.data[i] = mapit_core::mask::HIDDEN;
        }
        let rgba = mask_png(&m, Some(&vis)).unwrap();
        let indexed = mask_png_indexed(&m, Some(&vis)).unwrap();
        assert_eq!(decode_png(&indexed), decode_png(&rgba));
        assert_eq!(
            decode_png(&mask_png_indexed(&m, None).unwrap()),
            decode_png(&mask_png(&m, None).unwrap())
        );
        assert!(
            indexed.len() * 2 < rgba.len(),
            "{} vs {}",
            indexed.len(),
            rgba.len()
        );
        let v_rgba = visibility_png(&vis).unwrap();
        let v_indexed = visibility_png_indexed(&vis).unwrap();
        assert_eq!(decode_png(&v_indexed), decode_png(&v_rgba));
        assert!(v_indexed.len() < 1_000, "{} bytes", v_indexed.len());
        assert!(visibility_png_indexed(&VisibilityMask { data: vec![0; 3] }).is_err());
    }

    #[test]
    fn linked_thumbnails_are_gallery_sized() {
        let jpeg = std::fs::read(mapit_fixtures::path("images/lund/01.jpg")).unwrap();
        let t = thumbnail(&jpeg).unwrap();
        let img = decode_jpeg(&t).unwrap();
        assert_eq!((img.width, img.height), (256, 192));
        assert!(t.len() <= LINKED_THUMB_MAX_BYTES, "{} bytes", t.len());
    }
}
