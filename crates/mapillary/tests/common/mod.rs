//! Helpers shared by the Mapillary crate's integration tests.
#![allow(dead_code)]

use mapit_mapillary::graph::{parse_image, parse_image_ids, ImageEntity};

/// The eight recorded Graph entities of sequence 7nfcwfvjdtphz7yj6zat6a, in
/// the order of the recorded `image_ids` listing.
pub fn entities() -> Vec<ImageEntity> {
    let dir = mapit_fixtures::path("mapillary/graph");
    let ids = parse_image_ids(
        200,
        &std::fs::read(dir.join("image_ids/7nfcwfvjdtphz7yj6zat6a.json")).unwrap(),
    )
    .unwrap();
    ids.iter()
        .map(|id| {
            parse_image(
                200,
                &std::fs::read(dir.join(format!("{id}.json"))).unwrap(),
                Some(id),
            )
            .unwrap()
        })
        .collect()
}
