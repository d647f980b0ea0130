//! Mapillary Graph API v4: image fields, request builders, response and
//! error parsing.
//!
//! Requests ([`image_request`], [`image_search_request`],
//! [`sequence_image_ids_request`]) come back as [`Request`]s with the token in
//! the `Authorization` header. Responses are parsed from the status and body
//! the I/O layer received: [`parse_image`] for one entity, [`parse_image_list`]
//! and [`parse_image_ids`] for `{"data":[…]}` collections. Anything that is
//! not a success becomes an [`ApiError`] whose [`ApiError::class`] says
//! whether to retry ([`ErrorClass::Retryable`]: `is_transient`, HTTP 429,
//! 5xx) or give up ([`ErrorClass::Permanent`]: a bad token, a missing or
//! private image, a bad request). MIA retried nothing on the Graph API and
//! retried bad tokens on tiles.
//!
//! One module per job, each using only those listed after it: `requests`
//! (the request builders), `fields` (the entity's field names and MIA's
//! list), `parse` (bodies to entities and ids), `entity` (the
//! [`ImageEntity`] and its parts) and `error` (what a failure is and
//! whether to retry it).
//!
//! [`Request`]: crate::request::Request

mod entity;
mod error;
mod fields;
mod parse;
mod requests;

pub use entity::{Creator, GeoPoint, ImageEntity, Link};
pub use error::{classify_error, ApiError, ErrorClass, ErrorKind};
pub use fields::{ImageField, MIA_IMAGE_FIELDS};
pub use parse::{parse_image, parse_image_ids, parse_image_list};
pub use requests::{
    image_request, image_search_request, sequence_image_ids_request, ImageSearch, MAX_SEARCH_LIMIT,
};
