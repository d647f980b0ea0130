//! The fields of an image entity by the names the API uses, and the list
//! MIA asks for: the Graph API returns only the fields a request names.

use crate::request::RequestError;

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

/// The `fields=` value naming `fields`; none is an error, as the API
/// would answer with the id alone.
pub(super) fn fields_param(fields: &[ImageField]) -> Result<String, RequestError> {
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
