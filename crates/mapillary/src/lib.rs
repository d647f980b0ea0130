//! The sans-I/O half of `mapit curate`: everything between "a place" and "an
//! undistorted street photo with its pose", except the network and the disk.
//!
//! This crate builds requests and parses responses; the caller (the CLI, the
//! browser app) sends them and stores the results. It builds unchanged for
//! `wasm32-unknown-unknown`.
//!
//! # How data flows
//!
//! 1. **Tiles** — [`tiles::tiles_in_bbox`] (MIA's `mercantile.tiles` at z14,
//!    bit for bit) or [`tiles::tiles_in_polygons`] (only the tiles a city
//!    outline touches) give [`tiles::Tile`]s; [`request::coverage_tile`] turns
//!    each into a [`request::Request`].
//! 2. **Image points** — [`mvt::decode_tile`] decodes the vector tile and
//!    [`mvt::ImagePoints`] reads its `image` layer into [`mvt::ImagePoint`]s
//!    (id, position, capture time, heading, pano flag, sequence); clip them
//!    with [`tiles::Polygon::contains`] and [`mvt::dedup_image_points`].
//! 3. **Metadata** — [`graph::image_request`] with [`graph::MIA_IMAGE_FIELDS`]
//!    per image (or [`graph::image_search_request`],
//!    [`graph::sequence_image_ids_request`]); [`graph::parse_image`] gives an
//!    [`graph::ImageEntity`], and a failure is a [`graph::ApiError`] that says
//!    whether to retry.
//! 4. **Filters** — [`filters::Filter::from_call`] builds MIA's filters from
//!    a pipeline file's function names and keyword arguments (`mapit-config`
//!    reads the YAML); [`filters::Pipeline::apply`] keeps the usable images and
//!    reports the yield of each stage. It also runs on tile points, to drop
//!    old or panoramic images before any metadata request.
//! 5. **Keyframes** — [`keyframes::group_by_sequence`],
//!    [`keyframes::sequence_positions`] in the city's
//!    [`projection::Projection`], and [`keyframes::select_keyframes`] (4 m of
//!    path) choose which images to download at all.
//! 6. **Images** — [`camera::CameraModel`] from the metadata,
//!    [`camera::Pose`] (`R_c2w`, `t_c2w`, roll/pitch/yaw for `dump.json`), and
//!    [`camera::undistort_and_scale`] turns a decoded RGB thumbnail into the
//!    ≤ 512 px pinhole image and its [`camera::PinholeCamera`].
//!
//! What makes an image a pair — the pipeline `mapit curate` runs and the
//! SfM pose of the mask — is [`pair`]'s, for the engine and the browser app
//! alike: [`pair::verdict`] names the filter that drops an image,
//! [`pair::PairPose`] is where its mask stands.
//!
//! The token is a [`request::Token`]: validated before any request, sent
//! only in the `Authorization` header, redacted in every `Debug`/`Display`.
//!
//! ```
//! use mapit_mapillary::{filters::{Arg, Filter, Pipeline}, graph, request::{self, Endpoints, Token}, tiles};
//!
//! let token = Token::new("MLY|123|abc").unwrap();
//! let bbox = tiles::Bbox::parse("-79.9102,40.4277,-79.9011,40.4343").unwrap();
//! let tiles = tiles::tiles_in_bbox(&bbox, tiles::COVERAGE_ZOOM).unwrap();
//! assert_eq!(tiles.len(), 2);
//! let req = request::coverage_tile(&Endpoints::default(), &token, tiles[0], request::TileAuth::Header).unwrap();
//! assert_eq!(req.url(), "https://tiles.mapillary.com/maps/vtp/mly1_public/2/14/4555/6176");
//!
//! let body = br#"{"id":"1","captured_at":1625000000000,"camera_type":"perspective"}"#;
//! let image = graph::parse_image(200, body, Some("1")).unwrap();
//! let recent = Pipeline {
//!     name: "recent".into(),
//!     sequential: true,
//!     filters: vec![Filter::from_call("date_filter", &[("from_year".into(), Arg::Int(2017))]).unwrap()],
//! };
//! let (kept, report) = recent.apply(&[image]);
//! assert_eq!((kept, report.kept), (vec![0], 1));
//! ```
#![warn(missing_docs)]

pub mod camera;
pub mod filters;
pub mod graph;
pub mod keyframes;
pub mod mvt;
pub mod pair;
pub mod projection;
pub mod request;
pub mod tiles;
