//! The Graph API requests mapit sends: one image entity, an image search
//! over the documented parameters, and a sequence's image ids, each
//! checked before it is built and carrying the token in the header.

use mapit_core::time::iso8601_utc;

use crate::request::{
    check_id, graph_request, path_with_query, Endpoints, Request, RequestError, Token,
};
use crate::tiles::Bbox;

use super::fields::{fields_param, ImageField};

/// `GET {graph}/{image_id}?fields=…`: one image entity.
pub fn image_request(
    endpoints: &Endpoints,
    token: &Token,
    image_id: &str,
    fields: &[ImageField],
) -> Result<Request, RequestError> {
    check_id("image id", image_id)?;
    let q = path_with_query(
        &format!("/{image_id}"),
        &[("fields", fields_param(fields)?)],
    );
    graph_request(endpoints, token, q)
}

/// The most images one `/images` search returns (the documented max and default).
pub const MAX_SEARCH_LIMIT: u32 = 2000;

/// Filters of `GET {graph}/images`, limited to the parameters Mapillary
/// documents for image search: `bbox`, `start_captured_at`,
/// `end_captured_at`, `organization_id`, `sequence_ids`, `limit` (and
/// `fields`). `make`, `model` and `is_pano` are not documented search
/// parameters, so they are not offered; filter on the returned fields
/// instead ([`crate::filters`]).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ImageSearch {
    /// `bbox=minLon,minLat,maxLon,maxLat` (no antimeridian wrap).
    pub bbox: Option<Bbox>,
    /// Images captured after this time, ms since the epoch. Sent as ISO 8601
    /// UTC with whole seconds, floored (a superset; filter exactly later).
    pub start_captured_at_ms: Option<i64>,
    /// Images captured before this time, ms since the epoch. Sent rounded up
    /// to the next whole second.
    pub end_captured_at_ms: Option<i64>,
    /// `organization_id`.
    pub organization_id: Option<String>,
    /// `sequence_ids` (comma separated).
    pub sequence_ids: Vec<String>,
    /// `limit`, 1–[`MAX_SEARCH_LIMIT`]; the server default is 2000.
    pub limit: Option<u32>,
}

/// `GET {graph}/images?fields=…&…`: an image search.
pub fn image_search_request(
    endpoints: &Endpoints,
    token: &Token,
    search: &ImageSearch,
    fields: &[ImageField],
) -> Result<Request, RequestError> {
    let mut q = vec![("fields", fields_param(fields)?)];
    if let Some(b) = search.bbox {
        let b =
            Bbox::new(b.west, b.south, b.east, b.north).map_err(|e| RequestError::Parameter {
                name: "bbox",
                message: e.to_string(),
            })?;
        if b.west > b.east {
            return Err(RequestError::Parameter {
                name: "bbox",
                message: format!(
                    "west {} is east of east {} (split it at the antimeridian)",
                    b.west, b.east
                ),
            });
        }
        q.push((
            "bbox",
            format!("{},{},{},{}", b.west, b.south, b.east, b.north),
        ));
    }
    if let (Some(s), Some(e)) = (search.start_captured_at_ms, search.end_captured_at_ms) {
        if s > e {
            return Err(RequestError::Parameter {
                name: "start_captured_at",
                message: format!("start {s} ms is after end {e} ms"),
            });
        }
    }
    if let Some(s) = search.start_captured_at_ms {
        q.push(("start_captured_at", iso8601_utc(s)));
    }
    if let Some(e) = search.end_captured_at_ms {
        q.push(("end_captured_at", iso8601_utc(e.saturating_add(999))));
    }
    if let Some(o) = &search.organization_id {
        check_id("organization id", o)?;
        q.push(("organization_id", o.clone()));
    }
    if !search.sequence_ids.is_empty() {
        for s in &search.sequence_ids {
            check_id("sequence id", s)?;
        }
        q.push(("sequence_ids", search.sequence_ids.join(",")));
    }
    if let Some(l) = search.limit {
        if !(1..=MAX_SEARCH_LIMIT).contains(&l) {
            return Err(RequestError::Parameter {
                name: "limit",
                message: format!("{l} is outside 1..={MAX_SEARCH_LIMIT}"),
            });
        }
        q.push(("limit", l.to_string()));
    }
    graph_request(endpoints, token, path_with_query("/images", &q))
}

/// `GET {graph}/image_ids?sequence_id=…`: the image ids of a sequence, in
/// capture order.
pub fn sequence_image_ids_request(
    endpoints: &Endpoints,
    token: &Token,
    sequence_id: &str,
) -> Result<Request, RequestError> {
    check_id("sequence id", sequence_id)?;
    let q = path_with_query("/image_ids", &[("sequence_id", sequence_id.to_owned())]);
    graph_request(endpoints, token, q)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::graph::fields::MIA_IMAGE_FIELDS;

    fn tok() -> Token {
        Token::new("MLY|1|abc").unwrap()
    }

    #[test]
    fn builders() {
        let e = Endpoints::default();
        let r = image_request(
            &e,
            &tok(),
            "135511895288847",
            &[ImageField::Id, ImageField::Geometry],
        )
        .unwrap();
        assert_eq!(
            r.url(),
            "https://graph.mapillary.com/135511895288847?fields=id,geometry"
        );
        assert_eq!(r.header("Authorization"), Some("OAuth MLY|1|abc"));
        assert!(image_request(&e, &tok(), "1/../2", &MIA_IMAGE_FIELDS).is_err());
        assert!(image_request(&e, &tok(), "1", &[]).is_err());

        let r = sequence_image_ids_request(&e, &tok(), "7nfcwfvjdtphz7yj6zat6a").unwrap();
        assert_eq!(
            r.url(),
            "https://graph.mapillary.com/image_ids?sequence_id=7nfcwfvjdtphz7yj6zat6a"
        );

        let s = ImageSearch {
            bbox: Some(Bbox::new(12.967, 55.597, 13.008, 55.607).unwrap()),
            start_captured_at_ms: Some(1_483_228_800_000),
            end_captured_at_ms: Some(1_563_721_072_184),
            organization_id: Some("5".into()),
            sequence_ids: vec!["a1".into(), "b2".into()],
            limit: Some(2000),
        };
        let r = image_search_request(&e, &tok(), &s, &[ImageField::Id]).unwrap();
        assert_eq!(
            r.url(),
            "https://graph.mapillary.com/images?fields=id&bbox=12.967,55.597,13.008,55.607\
             &start_captured_at=2017-01-01T00:00:00Z&end_captured_at=2019-07-21T14:57:53Z\
             &organization_id=5&sequence_ids=a1,b2&limit=2000"
        );
        let bad =
            |s: ImageSearch| image_search_request(&e, &tok(), &s, &[ImageField::Id]).unwrap_err();
        assert!(matches!(
            bad(ImageSearch {
                limit: Some(0),
                ..Default::default()
            }),
            RequestError::Parameter { name: "limit", .. }
        ));
        assert!(matches!(
            bad(ImageSearch {
                limit: Some(2001),
                ..Default::default()
            }),
            RequestError::Parameter { name: "limit", .. }
        ));
        assert!(matches!(
            bad(ImageSearch {
                bbox: Some(Bbox {
                    west: 10.0,
                    south: 0.0,
                    east: -10.0,
                    north: 1.0
                }),
                ..Default::default()
            }),
            RequestError::Parameter { name: "bbox", .. }
        ));
        assert!(matches!(
            bad(ImageSearch {
                start_captured_at_ms: Some(2),
                end_captured_at_ms: Some(1),
                ..Default::default()
            }),
            RequestError::Parameter {
                name: "start_captured_at",
                ..
            }
        ));
        assert!(matches!(
            bad(ImageSearch {
                sequence_ids: vec!["a,b".into()],
                ..Default::default()
            }),
            RequestError::Id {
                what: "sequence id",
                ..
            }
        ));
    }
}
