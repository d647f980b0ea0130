//! The dataset statistics the site shows: what `mapit stats` computes
//! (`stats_cmd::DatasetStats` in the CLI), in the site's terms. The
//! overview's tables and its charts both read them.

use mapit_stats::classes::MapperWeights;
use mapit_stats::histogram::Histogram;

/// One place's numbers, as `mapit stats` reports them.
#[derive(Clone, Debug, PartialEq)]
pub struct PlaceSummary {
    /// Place name.
    pub name: String,
    /// FPV/BEV pairs.
    pub pairs: usize,
    /// km² within 112 m of an image.
    pub area_km2: f64,
    /// The engine's `yields.json`, if any.
    pub yields: Option<serde_json::Value>,
}

/// The dataset statistics the overview shows: what `mapit stats`
/// computes (`stats_cmd::DatasetStats` in the CLI), in the site's terms.
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    /// Table 1: places.
    pub locations: usize,
    /// Table 1: km² within 112 m of an image.
    pub area_km2: f64,
    /// Table 1: FPV/BEV pairs.
    pub pairs: usize,
    /// Table 1: distinct camera models.
    pub camera_models: usize,
    /// Images per camera type.
    pub camera_types: Histogram,
    /// Per place.
    pub places: Vec<PlaceSummary>,
    /// Pixel frequency of each class over the observable area, MIA's
    /// channel order.
    pub class_frequency: [f64; 9],
    /// Mapper's class weights.
    pub weights: MapperWeights,
    /// Images per camera model.
    pub camera_model_histogram: Histogram,
    /// Images per capture year.
    pub capture_year_histogram: Histogram,
}

/// The numeric entries of a yields value (an object of stage → count), in
/// decreasing order, which for a funnel is stage order.
pub(crate) fn yield_entries(v: &serde_json::Value) -> Vec<(String, f64)> {
    let mut out: Vec<(String, f64)> = v
        .as_object()
        .into_iter()
        .flatten()
        .filter_map(|(k, v)| v.as_f64().map(|x| (k.clone(), x)))
        .collect();
    out.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
    out
}
