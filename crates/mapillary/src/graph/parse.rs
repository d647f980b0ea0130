//! Responses to entities and ids: a success's JSON is checked (an
//! `"error"` object in a 200 is still an error), and every failure is an
//! [`ApiError`] naming what was wrong.

use serde_json::Value as Json;

use super::entity::ImageEntity;
use super::error::{classify_error, malformed, ApiError};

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
    use super::*;
    use crate::graph::error::{ErrorClass, ErrorKind};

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
