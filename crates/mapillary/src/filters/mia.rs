//! MIA's default urban pipeline, in code.

use super::columns::Column;
use super::functions::{FilterFn, Scalar};
use super::pipeline::{Filter, Pipeline};

/// MIA's urban pipeline (`mia`), built without its YAML so that the
/// browser app, which carries no YAML reader, judges images as `mapit
/// curate` does by default. `mapit-config` ships the same pipeline as
/// YAML for users to read and edit; a test there holds the two equal.
pub fn mia_pipeline() -> Pipeline {
    let named = |name: &str, function| Filter {
        function,
        name: Some(name.to_owned()),
    };
    let unnamed = |function| Filter {
        function,
        name: None,
    };
    let strings = |names: &[&str]| names.iter().map(|s| Scalar::Str((*s).to_owned())).collect();
    Pipeline {
        name: "mia".into(),
        sequential: true,
        filters: vec![
            named(
                "required_fields_filter",
                FilterFn::ValueMissing {
                    keys: vec![
                        Column::Thumb2048Url,
                        Column::ComputedGeometryCoordinates,
                        Column::SfmClusterId,
                    ],
                },
            ),
            unnamed(FilterFn::Date {
                from_year: Some(2017),
                to_year: None,
            }),
            named(
                "camera_model_filter",
                FilterFn::ValueInList {
                    key: Column::Model,
                    list: strings(&[
                        "hdr-as200v",
                        "hdr-as300",
                        "fdr-x3000",
                        "fdr-x1000v",
                        "gopromax",
                        "goprofusionfs1.04.01.80.00",
                        "goprofusion",
                        "goprofusionfs1.04.01.70.00",
                        "iphone11",
                        "iphone11pro",
                        "iphone11promax",
                        "iphone12",
                        "iphone12pro",
                        "iphone12promax",
                        "iphone13",
                        "iphone13pro",
                        "iphone13promax",
                        "sm-g930v",
                        "sm-g970u",
                        "lm-v405",
                    ]),
                    exclude: false,
                },
            ),
            named(
                "camera_type_filter",
                FilterFn::ValueInList {
                    key: Column::CameraType,
                    list: strings(&["perspective", "fisheye"]),
                    exclude: false,
                },
            ),
            unnamed(FilterFn::AngleDiscrepancy {
                thresh: 20.0,
                less_than: true,
            }),
            unnamed(FilterFn::LocationDiscrepancy {
                thresh: 3.0,
                less_than: true,
            }),
            named(
                "exif_filter",
                FilterFn::ValueRange {
                    key: Column::ExifOrientation,
                    from: Some(1.0),
                    to: Some(1.0),
                },
            ),
        ],
    }
}
