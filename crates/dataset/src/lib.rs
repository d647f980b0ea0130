//! MIA's dataset layout, in one place.
//!
//! Map It Anywhere (MIA) trains its Mapper model on a folder per place
//! (MIA calls a place a *scene*, or a city), and its data module finds
//! every file by name. `mapit curate` writes this layout, and `mapit stats`,
//! `mapit site` and `mapit eval` read it, all through this crate, so a name
//! is spelled once. It does no I/O: it names files, builds and parses their
//! bytes, and states the rules a dataset must follow; the callers read and
//! write.
//!
//! # The layout
//!
//! ```text
//! <dataset>/
//!   splits.json                          the split file for all places (MIA's `data.split`)
//!   <place>/
//!     dump.json                          poses and cameras, per sequence (OrienterNet's format)
//!     images/<id>_undistorted.jpg        the photo: undistorted, PINHOLE, longest side 512
//!     semantic_masks/<id>.npy | .npz     bool (224, 224, 9): the BEV mask, MIA's channel order
//!     flood_fill/<id>.npy | .npz         uint8 (224, 224): 0 visible, 127 hidden behind buildings
//!     image_points.parquet               every image of the place's tiles
//!     image_metadata.parquet             Graph API metadata of those images
//!     image_metadata_filtered.parquet    the images MIA's filters keep
//!     image_metadata_filtered_processed.parquet   the images in dump.json
//!     split.json                         this place's part of the split file
//!     boundary_info.json                 the place's query and bounding box
//!     osm_cache/, cache/views/, …        mapit curate's own work: OSM per z14 tile, pose records
//! ```
//!
//! ([`layout`] has every name; [`layout::Place`] joins them to a folder.)
//!
//! - A *view* is named `<id>_undistorted`; the image id is the view name up
//!   to its first `_`, which is how MIA's data module finds the masks.
//! - Masks: released MIA datasets carry `.npy` files, while MIA's own BEV
//!   stage saves `np.savez_compressed` archives (`.npz`: a ZIP whose single
//!   entry `arr_0.npy` is deflated). Readers take either ([`mask`]); mapit
//!   writes `.npy`, which is what MIA's training code loads.
//! - `dump.json` ([`dump`]) is written by Python's `json.dump`, so it may hold
//!   bare `NaN` tokens; readers accept them, mapit writes strict JSON
//!   ([`dump::DumpBuilder`]).
//! - The Parquet tables ([`tables`]) carry the Graph API's fields flattened
//!   with dots (`computed_geometry.long`), as pandas' `json_normalize` names
//!   them; integer columns turn into doubles where values are missing.
//! - The split file ([`split`]) maps stage → place → image ids. MIA's trainer
//!   loads it as it is, and it crashes or silently loses data unless the file
//!   follows the rules in [`split`]: all three stages, no empty list, integer
//!   ids, every id on disk with its image and both masks.
#![warn(missing_docs)]

pub mod dump;
pub mod layout;
pub mod mask;
pub mod split;
pub mod tables;

pub use dump::{Camera, View};
pub use layout::{MaskFormat, MaskKind, Place, TableFile};
pub use split::Splits;
