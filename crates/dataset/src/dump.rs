//! `dump.json`: the poses and cameras of a place, per sequence, in
//! OrienterNet's format, which MIA keeps.
//!
//! ```text
//! { "<sequence>": { "views":   { "<id>_undistorted": { "latlong": [lat, lon], "t_c2w": [x, y, z],
//!                                                      "R_c2w": [[..], [..], [..]], "roll_pitch_yaw": [r, p, y],
//!                                                      "capture_time": ms, "gps_position": [lat, lon, alt],
//!                                                      "compass_angle": deg, "index": rank, .. } },
//!                   "cameras": { "<id>_undistorted": { "model": "PINHOLE", "width": w, "height": h,
//!                                                      "params": [fx, fy, cx, cy] } } } }
//! ```
//!
//! `t_c2w` is the camera centre in metres in the place's local east-north-up
//! frame; the camera of a view has the view's name, and MIA's data module
//! refuses any model but `PINHOLE`. MIA writes the file with Python's
//! `json.dump`, which puts bare `NaN` tokens where a value is missing, and
//! its numbers drift between integers and floats; the reader
//! ([`parse_dump`]) is lenient about both: a field that is missing or of the
//! wrong type is `None`, never an error; only a file that cannot be read as
//! a whole is one. mapit writes strict JSON (`null` for a missing value)
//! with [`DumpBuilder`].
//!
//! The reader (`read`) and the writer (`write`) share only the format's
//! names (`keys`).

mod keys;
mod read;
mod write;

pub use keys::{CAMERAS, INDEX, PINHOLE, VIEWS};
pub use read::{parse_dump, python_json_to_json, Camera, DumpError, View};
pub use write::{finite, DumpBuilder, ViewEntry};
