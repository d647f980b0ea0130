//! Graph API parsing on the recorded responses in fixtures/mapillary.

#![allow(clippy::needless_range_loop)]

use std::path::PathBuf;

use mapit_mapillary::graph::{
    classify_error, parse_image, parse_image_ids, parse_image_list, ErrorClass, ErrorKind,
};

fn dir() -> PathBuf {
    mapit_fixtures::path("mapillary")
}

fn read(rel: &str) -> Vec<u8> {
    std::fs::read(dir().join(rel)).unwrap()
}

const SEQUENCE: &str = "7nfcwfvjdtphz7yj6zat6a";

fn image_ids() -> Vec<String> {
    parse_image_ids(200, &read(&format!("graph/image_ids/{SEQUENCE}.json"))).unwrap()
}

#[test]
fn sequence_listing() {
    let ids = image_ids();
    assert_eq!(
        ids,
        [
            "148137757289079",
            "311799370533334",
            "338231874314914",
            "4235112816526838",
            "464249047982277",
            "308609047601518",
            "135511895288847",
            "311681117131457"
        ]
    );
}

#[test]
fn every_recorded_image_entity_parses() {
    for id in image_ids() {
        let e = parse_image(200, &read(&format!("graph/{id}.json")), Some(&id)).unwrap();
        assert_eq!(e.id, id);
        assert_eq!(e.sequence.as_deref(), Some(SEQUENCE));
        assert_eq!(e.camera_type.as_deref(), Some("perspective"));
        assert_eq!(e.camera_parameters.as_ref().map(Vec::len), Some(3), "{id}");
        assert_eq!(e.computed_rotation.as_ref().map(Vec::len), Some(3), "{id}");
        assert_eq!((e.width, e.height), (Some(4160), Some(3120)), "{id}");
        assert_eq!(e.exif_orientation, Some(1));
        assert_eq!(e.thumb_2048_url.as_deref(), Some("thumb_2048_filler_url"));
        assert!(e.geometry.as_ref().and_then(|g| g.lon_lat()).is_some());
        assert!(e
            .computed_geometry
            .as_ref()
            .and_then(|g| g.lon_lat())
            .is_some());
        assert!(
            e.make.is_none() && e.model.is_none(),
            "recordings lack make/model"
        );
        // Not modelled fields survive in `extra`.
        assert!(e.extra.contains_key("detections"), "{id}");
    }
}

#[test]
fn one_entity_in_detail() {
    let e = parse_image(200, &read("graph/135511895288847.json"), None).unwrap();
    assert_eq!(e.altitude, Some(1364.617));
    assert_eq!(e.atomic_scale, Some(0.97891115347587));
    assert_eq!(
        e.camera_parameters.as_deref(),
        Some(&[0.85136388143343, -6.6499673206348e-05, -3.8067681992196e-05][..])
    );
    assert_eq!(e.captured_at, Some(1563721072184));
    assert_eq!(e.compass_angle, Some(336.74));
    assert_eq!(e.computed_altitude, Some(1399.5043095825));
    assert_eq!(e.computed_compass_angle, Some(1.2865829255371));
    assert_eq!(
        e.computed_geometry.unwrap().lon_lat(),
        Some((-108.57081597085, 39.068354912098))
    );
    assert_eq!(
        e.computed_rotation.as_deref(),
        Some(&[1.3642214091955, -0.0019509766093401, 0.035317244081076][..])
    );
    assert_eq!(
        e.geometry.unwrap().lon_lat(),
        Some((-108.57081597222, 39.068354972222))
    );
    assert_eq!(e.merge_cc, Some(4.546427159383e18));
    assert_eq!(e.mesh.unwrap().id, "903987176835273");
    assert_eq!(e.quality_score, Some(0.7561310782241));
    let c = e.sfm_cluster.unwrap();
    assert_eq!(
        (c.id.as_str(), c.url.as_deref()),
        ("306951457725231", Some("sfm_cluster_filler_url"))
    );
    assert_eq!(
        e.thumb_original_url.as_deref(),
        Some("thumb_original_filler_url")
    );
}

#[test]
fn wrong_entity_is_detected() {
    // 104214208486350.json is a user entity whose body says id …349.
    let e = parse_image(
        200,
        &read("graph/104214208486350.json"),
        Some("104214208486350"),
    )
    .unwrap_err();
    assert_eq!(e.kind, ErrorKind::Malformed);
    assert!(e.message.contains("104214208486349"), "{}", e.message);
    // Without an expected id it parses (all image fields are optional).
    let u = parse_image(200, &read("graph/104214208486349.json"), None).unwrap();
    assert_eq!(
        u.extra.get("username").and_then(|v| v.as_str()),
        Some("vorpalblade")
    );
}

#[test]
fn collections() {
    let mut body = b"{\"data\":[".to_vec();
    body.extend(read("graph/148137757289079.json"));
    body.push(b',');
    body.extend(read("graph/311681117131457.json"));
    body.extend(b"]}");
    let list = parse_image_list(200, &body).unwrap();
    assert_eq!(list.len(), 2);
    assert_eq!(list[1].id, "311681117131457");
    assert_eq!(parse_image_list(200, br#"{"data":[]}"#).unwrap().len(), 0);
    let e = parse_image_list(200, br#"{"data":[{"id":"1"},{"x":1}]}"#).unwrap_err();
    assert!(e.message.contains("data[1]"), "{}", e.message);
    let e = parse_image_list(200, br#"{"data":[{"id":"7","height":"tall"}]}"#).unwrap_err();
    assert!(e.message.contains("image 7"), "{}", e.message);
}

#[test]
fn recorded_errors_are_classified() {
    // The rate-limit body (code 4, is_transient) is retryable whatever the status.
    for status in [400, 429, 500] {
        let e = classify_error(
            status,
            &read("errors/application_request_limit_reached.json"),
        );
        assert_eq!(e.kind, ErrorKind::RateLimited);
        assert_eq!(e.class(), ErrorClass::Retryable);
        assert_eq!(e.code, Some(4));
        assert_eq!(e.is_transient, Some(true));
        assert_eq!(e.fbtrace_id.as_deref(), Some("AFJKU45YcZHFgmaRmycfmQ3"));
        assert_eq!(e.message, "Application request limit reached");
    }
    // internal_server_error.json actually holds an "Invalid OAuth 2.0 Access
    // Token" (code 190) body: even under a 500 it must not be retried.
    let e = classify_error(500, &read("errors/internal_server_error.json"));
    assert_eq!(e.kind, ErrorKind::InvalidToken);
    assert_eq!(e.class(), ErrorClass::Permanent);
    assert_eq!(e.error_type.as_deref(), Some("MLYApiException"));
    // The error body Mapillary returns for a deleted image (OrienterNet issue #64).
    let gone = br#"{"error":{"message":"Unsupported get request. Object with ID '1573320226205115' does not exist, cannot be loaded due to missing permissions, or does not support this operation","type":"MLYApiException","code":100,"error_subcode":33,"fbtrace_id":"x"}}"#;
    let e = parse_image(400, gone, Some("1573320226205115")).unwrap_err();
    assert_eq!((e.kind, e.error_subcode), (ErrorKind::NotFound, Some(33)));
    assert!(!e.is_retryable());
    assert!(e.to_string().contains("code 100"), "{e}");
}
