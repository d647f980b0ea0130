//! What a photo's EXIF block says about the camera: where it stood, where it
//! looked, and its focal length — what a visitor's own photo needs to become
//! a pose and a pinhole camera.
//!
//! Values that cannot be meant (a zero denominator, a latitude of 91°, a
//! negative focal length) are read as absent, so a caller falls back to
//! asking the user rather than placing a photo in the sea.

use exif::{In, Reader, Tag, Value};

/// Why an EXIF block could not be read at all.
#[derive(Debug, thiserror::Error, Clone, PartialEq, Eq)]
#[error("EXIF is unreadable: {0}")]
pub struct ExifError(String);

/// A GPS fix from `GPSLatitude`/`GPSLongitude` (with their `…Ref`s) and
/// `GPSAltitude`/`GPSAltitudeRef`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GpsPosition {
    /// Degrees, north positive.
    pub lat: f64,
    /// Degrees, east positive.
    pub lon: f64,
    /// Metres above sea level (negative below), when recorded.
    pub altitude: Option<f64>,
}

/// Which north `GPSImgDirection` is measured from (`GPSImgDirectionRef`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum North {
    /// `T`.
    True,
    /// `M`.
    Magnetic,
    /// The reference tag is missing or holds something else.
    Unknown,
}

/// The direction the camera looked (`GPSImgDirection`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Direction {
    /// Degrees clockwise from `north`, in [0, 360).
    pub degrees: f64,
    /// Its reference.
    pub north: North,
}

/// The focal-plane resolution (`FocalPlaneXResolution`,
/// `FocalPlaneYResolution`, `FocalPlaneResolutionUnit`): pixels per
/// millimetre on the sensor, for the image as the camera recorded it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FocalPlane {
    /// Pixels per mm along the stored image's x axis.
    pub x_per_mm: f64,
    /// Pixels per mm along its y axis.
    pub y_per_mm: f64,
}

/// The EXIF fields mapit uses; `None` where the file does not say (or says
/// something impossible).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Exif {
    /// Where the photo was taken.
    pub gps: Option<GpsPosition>,
    /// Where the camera looked.
    pub direction: Option<Direction>,
    /// `FocalLength`, mm (the real lens focal length).
    pub focal_length_mm: Option<f64>,
    /// `FocalLengthIn35mmFilm`, mm.
    pub focal_length_35mm: Option<f64>,
    /// The sensor's pixel density, from which its size follows.
    pub focal_plane: Option<FocalPlane>,
    /// `PixelXDimension` × `PixelYDimension`: the size the focal-plane
    /// resolution refers to, when recorded.
    pub pixel_dimensions: Option<(u32, u32)>,
}

/// A numeric field's values. The standard says RATIONAL for every field
/// read here, but writers also use floats (Pillow writes `FocalLength` as a
/// DOUBLE) or integers.
fn rationals(v: &Value) -> Option<Vec<f64>> {
    match v {
        Value::Rational(r) => Some(r.iter().map(|r| r.to_f64()).collect()),
        Value::SRational(r) => Some(r.iter().map(|r| r.to_f64()).collect()),
        Value::Double(d) => Some(d.clone()),
        Value::Float(f) => Some(f.iter().map(|&f| f64::from(f)).collect()),
        Value::Byte(_) | Value::Short(_) | Value::Long(_) => {
            Some((0..).map_while(|i| v.get_uint(i)).map(f64::from).collect())
        }
        _ => None,
    }
}

fn ascii_first(v: &Value) -> Option<u8> {
    match v {
        Value::Ascii(s) => s.first().and_then(|s| s.first()).copied(),
        _ => None,
    }
}

fn positive(x: f64) -> Option<f64> {
    (x.is_finite() && x > 0.0).then_some(x)
}

impl Exif {
    /// Reads the fields from a raw EXIF block (TIFF structure, as
    /// `image`'s `exif_metadata` returns it). Entries that are broken are
    /// skipped; only a block with no readable structure is an error.
    pub fn from_tiff(raw: Vec<u8>) -> Result<Exif, ExifError> {
        let parsed = match Reader::new().continue_on_error(true).read_raw(raw) {
            Ok(e) => e,
            Err(e) => e
                .distill_partial_result(|_| {})
                .map_err(|e| ExifError(e.to_string()))?,
        };
        let get = |tag: Tag| parsed.get_field(tag, In::PRIMARY).map(|f| &f.value);
        let number = |tag: Tag| {
            get(tag)
                .and_then(rationals)
                .and_then(|v| v.first().copied())
        };
        // Degrees, minutes, seconds, signed by the reference letter.
        let dms = |tag: Tag, reference: Tag, negative: u8, max: f64| -> Option<f64> {
            let v = get(tag).and_then(rationals)?;
            let deg = match v.as_slice() {
                [d, m, s] => d + m / 60.0 + s / 3600.0,
                [d, m] => d + m / 60.0,
                [d] => *d,
                _ => return None,
            };
            let sign = match get(reference).and_then(ascii_first) {
                Some(c) if c.eq_ignore_ascii_case(&negative) => -1.0,
                _ => 1.0,
            };
            (deg.is_finite() && deg.abs() <= max).then_some(sign * deg)
        };
        let gps = match (
            dms(Tag::GPSLatitude, Tag::GPSLatitudeRef, b'S', 90.0),
            dms(Tag::GPSLongitude, Tag::GPSLongitudeRef, b'W', 180.0),
        ) {
            (Some(lat), Some(lon)) => Some(GpsPosition {
                lat,
                lon,
                altitude: number(Tag::GPSAltitude).filter(|a| a.is_finite()).map(|a| {
                    // GPSAltitudeRef 1: below sea level.
                    match get(Tag::GPSAltitudeRef).and_then(|v| v.get_uint(0)) {
                        Some(1) => -a,
                        _ => a,
                    }
                }),
            }),
            _ => None,
        };
        let direction = number(Tag::GPSImgDirection)
            .filter(|d| d.is_finite() && (0.0..=360.0).contains(d))
            .map(|d| Direction {
                degrees: d.rem_euclid(360.0),
                north: match get(Tag::GPSImgDirectionRef).and_then(ascii_first) {
                    Some(b'T' | b't') => North::True,
                    Some(b'M' | b'm') => North::Magnetic,
                    _ => North::Unknown,
                },
            });
        let focal_length_35mm = get(Tag::FocalLengthIn35mmFilm)
            .and_then(|v| v.get_uint(0))
            .and_then(|f| positive(f64::from(f)));
        // FocalPlaneResolutionUnit: 2 inch (the default), 3 cm, 4 mm, 5 µm.
        let unit_mm = match get(Tag::FocalPlaneResolutionUnit).and_then(|v| v.get_uint(0)) {
            None | Some(2) => Some(25.4),
            Some(3) => Some(10.0),
            Some(4) => Some(1.0),
            Some(5) => Some(0.001),
            Some(_) => None,
        };
        let focal_plane = match (
            unit_mm,
            number(Tag::FocalPlaneXResolution).and_then(positive),
            number(Tag::FocalPlaneYResolution).and_then(positive),
        ) {
            (Some(u), Some(x), Some(y)) => Some(FocalPlane {
                x_per_mm: x / u,
                y_per_mm: y / u,
            }),
            _ => None,
        };
        let pixel_dimensions = match (
            get(Tag::PixelXDimension).and_then(|v| v.get_uint(0)),
            get(Tag::PixelYDimension).and_then(|v| v.get_uint(0)),
        ) {
            (Some(w), Some(h)) if w > 0 && h > 0 => Some((w, h)),
            _ => None,
        };
        Ok(Exif {
            gps,
            direction,
            focal_length_mm: number(Tag::FocalLength).and_then(positive),
            focal_length_35mm,
            focal_plane,
            pixel_dimensions,
        })
    }

    /// The sensor's size in mm, `(width, height)` along the stored image's
    /// axes: the recorded pixel dimensions (else `stored_size`) over the
    /// focal-plane resolution.
    pub fn sensor_size_mm(&self, stored_size: (u32, u32)) -> Option<(f64, f64)> {
        let fp = self.focal_plane?;
        let (w, h) = self.pixel_dimensions.unwrap_or(stored_size);
        Some((f64::from(w) / fp.x_per_mm, f64::from(h) / fp.y_per_mm))
    }

    /// The focal length over the image's longer side (see the crate doc):
    /// `FocalLengthIn35mmFilm / 36` when recorded, else `FocalLength` over
    /// the sensor's longer side.
    pub fn focal_ratio(&self, stored_size: (u32, u32)) -> Option<f64> {
        if let Some(f35) = self.focal_length_35mm {
            return Some(f35 / 36.0);
        }
        let f = self.focal_length_mm?;
        let (w, h) = self.sensor_size_mm(stored_size)?;
        positive(f / w.max(h))
    }
}
