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

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value as Json};

use crate::request::{
    check_id, graph_request, path_with_query, Endpoints, Request, RequestError, Token,
};
use crate::tiles::Bbox;
use mapit_core::time::iso8601_utc;

/// A field of the image entity (the documented list plus what MIA asks for).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[allow(missing_docs)] // each variant is the field of the same name
pub enum ImageField {
    Id,
    Altitude,
    AtomicScale,
    CameraParameters,
    CameraType,
    CapturedAt,
    CompassAngle,
    ComputedAltitude,
    ComputedCompassAngle,
    ComputedGeometry,
    ComputedRotation,
    Creator,
    ExifOrientation,
    Geometry,
    Height,
    IsPano,
    Make,
    MergeCc,
    Mesh,
    Model,
    QualityScore,
    Sequence,
    SfmCluster,
    Thumb256Url,
    Thumb1024Url,
    Thumb2048Url,
    ThumbOriginalUrl,
    Width,
}

impl ImageField {
    /// The name the API uses.
    pub const fn as_str(self) -> &'static str {
        use ImageField::*;
        match self {
            Id => "id",
            Altitude => "altitude",
            AtomicScale => "atomic_scale",
            CameraParameters => "camera_parameters",
            CameraType => "camera_type",
            CapturedAt => "captured_at",
            CompassAngle => "compass_angle",
            ComputedAltitude => "computed_altitude",
            ComputedCompassAngle => "computed_compass_angle",
            ComputedGeometry => "computed_geometry",
            ComputedRotation => "computed_rotation",
            Creator => "creator",
            ExifOrientation => "exif_orientation",
            Geometry => "geometry",
            Height => "height",
            IsPano => "is_pano",
            Make => "make",
            MergeCc => "merge_cc",
            Mesh => "mesh",
            Model => "model",
            QualityScore => "quality_score",
            Sequence => "sequence",
            SfmCluster => "sfm_cluster",
            Thumb256Url => "thumb_256_url",
            Thumb1024Url => "thumb_1024_url",
            Thumb2048Url => "thumb_2048_url",
            ThumbOriginalUrl => "thumb_original_url",
            Width => "width",
        }
    }
}

/// The 23 fields MIA requests per image, in MIA's order
/// (`MapillaryDownloader.image_fields`).
pub const MIA_IMAGE_FIELDS: [ImageField; 23] = {
    use ImageField::*;
    [
        Id,
        Height,
        Width,
        CameraParameters,
        CameraType,
        CapturedAt,
        CompassAngle,
        Geometry,
        Altitude,
        ComputedCompassAngle,
        ComputedGeometry,
        ComputedAltitude,
        ComputedRotation,
        Thumb2048Url,
        ThumbOriginalUrl,
        Sequence,
        SfmCluster,
        Creator,
        Make,
        Model,
        IsPano,
        QualityScore,
        ExifOrientation,
    ]
};

fn fields_param(fields: &[ImageField]) -> Result<String, RequestError> {
    if fields.is_empty() {
        return Err(RequestError::Parameter {
            name: "fields",
            message: "at least one field is needed (the API returns only what is listed)".into(),
        });
    }
    Ok(fields
        .iter()
        .map(|f| f.as_str())
        .collect::<Vec<_>>()
        .join(","))
}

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

/// A GeoJSON point `{"type":"Point","coordinates":[lon, lat]}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GeoPoint {
    /// `[lon, lat]` (a third altitude value, if any, is kept).
    pub coordinates: Vec<f64>,
}

impl GeoPoint {
    /// `(lon, lat)`, if both are present and finite.
    pub fn lon_lat(&self) -> Option<(f64, f64)> {
        match self.coordinates.as_slice() {
            [lon, lat, ..] if lon.is_finite() && lat.is_finite() => Some((*lon, *lat)),
            _ => None,
        }
    }
}

/// An `{id, url}` link (`sfm_cluster`, `mesh`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Link {
    /// Id of the linked object.
    pub id: String,
    /// Its (signed, expiring) URL.
    #[serde(default)]
    pub url: Option<String>,
}

/// The uploader (`creator`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Creator {
    /// User id.
    pub id: String,
    /// User name.
    #[serde(default)]
    pub username: Option<String>,
}

/// An image entity. The Graph API omits fields without a value and returns
/// only the fields asked for, so everything but `id` is optional; fields not
/// listed here are kept in [`ImageEntity::extra`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ImageEntity {
    /// Image id (a string in Graph responses).
    pub id: String,
    /// Original upload height, px.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub height: Option<u32>,
    /// Original upload width, px.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub width: Option<u32>,
    /// `[focal, k1, k2]` for perspective/fisheye (focal normalised by the
    /// larger image side), empty for spherical.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub camera_parameters: Option<Vec<f64>>,
    /// `perspective`, `fisheye`, `spherical` or `equirectangular`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub camera_type: Option<String>,
    /// Capture time, ms since the epoch.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub captured_at: Option<i64>,
    /// Original (EXIF) heading, degrees clockwise from north.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub compass_angle: Option<f64>,
    /// Original (EXIF) GPS position.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub geometry: Option<GeoPoint>,
    /// Original (EXIF) altitude, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub altitude: Option<f64>,
    /// SfM heading, degrees clockwise from north.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub computed_compass_angle: Option<f64>,
    /// SfM position.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub computed_geometry: Option<GeoPoint>,
    /// SfM altitude, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub computed_altitude: Option<f64>,
    /// SfM world→camera rotation, angle-axis (3 values).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub computed_rotation: Option<Vec<f64>>,
    /// Signed 256 px thumbnail URL (expires).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thumb_256_url: Option<String>,
    /// Signed 1024 px thumbnail URL (expires).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thumb_1024_url: Option<String>,
    /// Signed 2048 px thumbnail URL (expires): what MIA downloads.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thumb_2048_url: Option<String>,
    /// Signed original-size URL (expires).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thumb_original_url: Option<String>,
    /// Sequence id.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sequence: Option<String>,
    /// SfM cluster (its id is `chunk_id` in `dump.json`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sfm_cluster: Option<Link>,
    /// Mesh link.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mesh: Option<Link>,
    /// Uploader.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub creator: Option<Creator>,
    /// Camera make, as uploaded (see [`crate::filters::normalize_make_model`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub make: Option<String>,
    /// Camera model, as uploaded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<String>,
    /// Whether the image is a panorama.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub is_pano: Option<bool>,
    /// Quality in `[0, 1]` (experimental).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub quality_score: Option<f64>,
    /// EXIF orientation 1–8.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exif_orientation: Option<i64>,
    /// SfM scale around the image.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub atomic_scale: Option<f64>,
    /// Connected-component id (a JSON float in real recordings, so `f64`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub merge_cc: Option<f64>,
    /// Any other field, verbatim.
    #[serde(flatten)]
    pub extra: Map<String, Json>,
}

/// How to react to an error.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorClass {
    /// Try again later (with backoff).
    Retryable,
    /// Retrying cannot help.
    Permanent,
}

/// Why a request failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorKind {
    /// The token is invalid, expired or revoked (code 190, `OAuthException`,
    /// HTTP 401): stop everything.
    InvalidToken,
    /// Rate limited (HTTP 429, or code 4 "Application request limit reached").
    RateLimited,
    /// The server says the error is transient (`is_transient: true`).
    Transient,
    /// HTTP 5xx without a more specific cause.
    Server,
    /// The object does not exist or is not visible (code 100, HTTP 404).
    NotFound,
    /// Forbidden (HTTP 403), e.g. an expired signed thumbnail URL: refresh
    /// the URL through the Graph API rather than retrying it.
    Forbidden,
    /// The server gave up on the query ("Query Timeout", code -2, subcode
    /// 3404014, sent with HTTP 400 and `is_transient: false`): the request
    /// was fine but too costly *this time*. The same query often succeeds
    /// when asked again, and a smaller one (a search over a smaller box)
    /// nearly always does. Never a reason to drop what was asked for.
    QueryTimeout,
    /// Any other client-side error (4xx).
    BadRequest,
    /// A 2xx answer whose body is not what the endpoint returns.
    Malformed,
}

/// A failed Graph API (or tile) response.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("HTTP {status}: {message} ({kind:?}{})", code.map(|c| format!(", code {c}")).unwrap_or_default())]
pub struct ApiError {
    /// The HTTP status.
    pub status: u16,
    /// The classification.
    pub kind: ErrorKind,
    /// `error.message`, or a description when the body had none.
    pub message: String,
    /// `error.type` (e.g. `MLYApiException`, `OAuthException`).
    pub error_type: Option<String>,
    /// `error.code`.
    pub code: Option<i64>,
    /// `error.error_subcode`.
    pub error_subcode: Option<i64>,
    /// `error.is_transient`.
    pub is_transient: Option<bool>,
    /// `error.fbtrace_id`, for support requests.
    pub fbtrace_id: Option<String>,
}

impl ApiError {
    /// Whether to retry.
    pub fn class(&self) -> ErrorClass {
        match self.kind {
            ErrorKind::RateLimited
            | ErrorKind::Transient
            | ErrorKind::Server
            | ErrorKind::QueryTimeout => ErrorClass::Retryable,
            _ => ErrorClass::Permanent,
        }
    }

    /// Whether retrying may help.
    pub fn is_retryable(&self) -> bool {
        self.class() == ErrorClass::Retryable
    }
}

/// Classifies a response that is not a success (non-2xx, or any status
/// whose JSON body has an `"error"` object).
///
/// Order of precedence: a token error is permanent whatever the status (a
/// bad token must never be retried); then `is_transient: true`, code 4 and
/// HTTP 429 are retryable; then a query timeout (whatever the status and
/// `is_transient` say, see [`ErrorKind::QueryTimeout`]); then HTTP 5xx is
/// retryable; then code 100 / HTTP 404 is a missing object; then 403; any
/// other status is a bad request. The HTTP status alone never decides: the
/// Graph API sends its timeouts as 400.
pub fn classify_error(status: u16, body: &[u8]) -> ApiError {
    let json: Option<Json> = serde_json::from_slice(body).ok();
    let err = json
        .as_ref()
        .and_then(|j| j.get("error"))
        .filter(|e| e.is_object());
    let s = |k: &str| {
        err.and_then(|e| e.get(k))
            .and_then(Json::as_str)
            .map(str::to_owned)
    };
    let i = |k: &str| err.and_then(|e| e.get(k)).and_then(Json::as_i64);
    let message = s("message").unwrap_or_else(|| {
        let text = String::from_utf8_lossy(body);
        let text = text.trim();
        if text.is_empty() {
            "empty body".to_owned()
        } else {
            text.chars().take(200).collect()
        }
    });
    let error_type = s("type");
    let code = i("code");
    let is_transient = err
        .and_then(|e| e.get("is_transient"))
        .and_then(Json::as_bool);
    // Rate limits and transient errors first: Graph-style APIs also send
    // "Application request limit reached" (code 4) with type
    // OAuthException, and that must be retried, not read as a bad token.
    let kind = if code == Some(4) || status == 429 {
        ErrorKind::RateLimited
    } else if is_transient == Some(true) {
        ErrorKind::Transient
    } else if is_query_timeout(code, i("error_subcode"), &message) {
        ErrorKind::QueryTimeout
    } else if code == Some(190) || error_type.as_deref() == Some("OAuthException") || status == 401
    {
        ErrorKind::InvalidToken
    } else if (500..600).contains(&status) {
        ErrorKind::Server
    } else if code == Some(100) || status == 404 {
        ErrorKind::NotFound
    } else if status == 403 {
        ErrorKind::Forbidden
    } else {
        ErrorKind::BadRequest
    };
    ApiError {
        status,
        kind,
        message,
        error_type,
        code,
        error_subcode: i("error_subcode"),
        is_transient,
        fbtrace_id: s("fbtrace_id"),
    }
}

/// Subcode of the Graph API's "Query Timeout" (code -2).
const QUERY_TIMEOUT_SUBCODE: i64 = 3404014;

/// Whether an error reports that the server ran out of time for the
/// query: the documented-by-example code/subcode pair, or the wordings
/// seen without them ("Query Timeout", "The query timed out, please retry
/// the query").
fn is_query_timeout(code: Option<i64>, subcode: Option<i64>, message: &str) -> bool {
    if subcode == Some(QUERY_TIMEOUT_SUBCODE) {
        return true;
    }
    let m = message.to_ascii_lowercase();
    let worded = m.contains("query timeout") || m.contains("query timed out");
    worded && code.is_none_or(|c| c == -2 || c == 1 || c == 2)
}

fn malformed(status: u16, message: String) -> ApiError {
    ApiError {
        status,
        kind: ErrorKind::Malformed,
        message,
        error_type: None,
        code: None,
        error_subcode: None,
        is_transient: None,
        fbtrace_id: None,
    }
}

/// The JSON of a successful response, or the [`ApiError`] it is.
fn success_json(status: u16, body: &[u8]) -> Result<Json, ApiError> {
    if !(200..300).contains(&status) {
        return Err(classify_error(status, body));
    }
    let v: Json = serde_json::from_slice(body)
        .map_err(|e| malformed(status, format!("body is not JSON: {e}")))?;
    if v.get("error").is_some_and(Json::is_object) {
        return Err(classify_error(status, body));
    }
    Ok(v)
}

fn entity_from_json(status: u16, v: Json, index: Option<usize>) -> Result<ImageEntity, ApiError> {
    let where_ = || match index {
        Some(i) => format!("data[{i}]"),
        None => "entity".to_owned(),
    };
    let id = match v.get("id") {
        Some(Json::String(s)) => s.clone(),
        Some(Json::Number(n)) => n.to_string(),
        _ => return Err(malformed(status, format!("{} has no \"id\"", where_()))),
    };
    serde_json::from_value(v)
        .map_err(|e| malformed(status, format!("image {id} ({}): {e}", where_())))
}

/// Parses an image entity response. With `expected_id`, an entity whose id
/// differs is an error (a proxy or cache answering for the wrong image).
pub fn parse_image(
    status: u16,
    body: &[u8],
    expected_id: Option<&str>,
) -> Result<ImageEntity, ApiError> {
    let v = success_json(status, body)?;
    let e = entity_from_json(status, v, None)?;
    if let Some(want) = expected_id {
        if e.id != want {
            return Err(malformed(
                status,
                format!("asked for image {want} but the answer is for {}", e.id),
            ));
        }
    }
    Ok(e)
}

fn data_array(status: u16, body: &[u8]) -> Result<Vec<Json>, ApiError> {
    let v = success_json(status, body)?;
    match v {
        Json::Object(mut m) => match m.remove("data") {
            Some(Json::Array(a)) => Ok(a),
            _ => Err(malformed(
                status,
                "collection without a \"data\" array".into(),
            )),
        },
        _ => Err(malformed(status, "collection is not a JSON object".into())),
    }
}

/// Parses `{"data":[entity, …]}` (an `/images` search).
pub fn parse_image_list(status: u16, body: &[u8]) -> Result<Vec<ImageEntity>, ApiError> {
    data_array(status, body)?
        .into_iter()
        .enumerate()
        .map(|(i, v)| entity_from_json(status, v, Some(i)))
        .collect()
}

/// Parses `{"data":[{"id":…}, …]}` (`image_ids?sequence_id=`) into ids, in order.
pub fn parse_image_ids(status: u16, body: &[u8]) -> Result<Vec<String>, ApiError> {
    data_array(status, body)?
        .into_iter()
        .enumerate()
        .map(|(i, v)| match v.get("id") {
            Some(Json::String(s)) => Ok(s.clone()),
            Some(Json::Number(n)) => Ok(n.to_string()),
            _ => Err(malformed(status, format!("data[{i}] has no \"id\""))),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    #[test]
    fn rate_limits_typed_as_oauth_are_still_retried() {
        let body = br#"{"error":{"message":"Application request limit reached","type":"OAuthException","code":4,"is_transient":true}}"#;
        let e = super::classify_error(400, body);
        assert_eq!(e.kind, super::ErrorKind::RateLimited);
        assert_eq!(e.class(), super::ErrorClass::Retryable);
        let bad = br#"{"error":{"message":"Invalid OAuth access token.","type":"OAuthException","code":190}}"#;
        assert_eq!(
            super::classify_error(400, bad).kind,
            super::ErrorKind::InvalidToken
        );
    }

    use super::*;

    fn tok() -> Token {
        Token::new("MLY|1|abc").unwrap()
    }

    #[test]
    fn mia_field_list_is_verbatim() {
        let s = fields_param(&MIA_IMAGE_FIELDS).unwrap();
        assert_eq!(
            s,
            "id,height,width,camera_parameters,camera_type,captured_at,compass_angle,geometry,altitude,computed_compass_angle,computed_geometry,computed_altitude,computed_rotation,thumb_2048_url,thumb_original_url,sequence,sfm_cluster,creator,make,model,is_pano,quality_score,exif_orientation"
        );
        // OrienterNet's list is the first 17.
        assert_eq!(MIA_IMAGE_FIELDS[16], ImageField::SfmCluster);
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

    #[test]
    fn query_timeouts_are_not_bad_requests() {
        // As the Graph API answers a search over a dense box: HTTP 400,
        // `is_transient: false`, and still worth asking again (or smaller).
        let body = br#"{"error":{"message":"Query Timeout","type":"MLYApiException","code":-2,"error_subcode":3404014,"is_transient":false,"error_user_title":"Query Timeout","error_user_msg":"","fbtrace_id":"AbCdEf"}}"#;
        let e = classify_error(400, body);
        assert_eq!(e.kind, ErrorKind::QueryTimeout);
        assert!(e.is_retryable());
        assert_eq!(e.error_subcode, Some(3404014));
        // The other wording seen, without a subcode.
        let worded = br#"{"error":{"message":"The query timed out, please retry the query","type":"MLYApiException","code":-2}}"#;
        assert_eq!(classify_error(400, worded).kind, ErrorKind::QueryTimeout);
        // A plain bad request stays permanent.
        let bad = br#"{"error":{"message":"Invalid parameter","type":"MLYApiException","code":100,"error_subcode":2}}"#;
        assert_eq!(classify_error(400, bad).kind, ErrorKind::NotFound);
        let other =
            br#"{"error":{"message":"Unsupported field","type":"MLYApiException","code":2500}}"#;
        assert_eq!(classify_error(400, other).kind, ErrorKind::BadRequest);
        // A rate limit is still a rate limit, and a bad token still fatal.
        let limit =
            br#"{"error":{"message":"Query timeout; Application request limit reached","code":4}}"#;
        assert_eq!(classify_error(400, limit).kind, ErrorKind::RateLimited);
    }

    #[test]
    fn classification_without_a_json_body() {
        assert_eq!(
            classify_error(502, b"<html>Bad gateway</html>").kind,
            ErrorKind::Server
        );
        assert!(classify_error(503, b"").is_retryable());
        assert_eq!(classify_error(429, b"").kind, ErrorKind::RateLimited);
        assert_eq!(classify_error(401, b"").kind, ErrorKind::InvalidToken);
        assert_eq!(classify_error(404, b"").kind, ErrorKind::NotFound);
        assert_eq!(classify_error(403, b"").kind, ErrorKind::Forbidden);
        assert_eq!(classify_error(400, b"").class(), ErrorClass::Permanent);
        // A 200 with an error object is still an error.
        let e = parse_image(200, br#"{"error":{"message":"x","code":100}}"#, None).unwrap_err();
        assert_eq!(e.kind, ErrorKind::NotFound);
        assert_eq!(
            parse_image(200, b"not json", None).unwrap_err().kind,
            ErrorKind::Malformed
        );
        assert_eq!(
            parse_image(200, br#"{"height":1}"#, None).unwrap_err().kind,
            ErrorKind::Malformed
        );
        assert_eq!(
            parse_image_ids(200, br#"{"data":{}}"#).unwrap_err().kind,
            ErrorKind::Malformed
        );
    }
}
