//! The state-dict description ([`ModelSpec`]) against the released
//! model's listing, and the sizes read back from shapes.

use std::collections::BTreeMap;

use mapit_mapper::{MapperConfig, ModelSpec};

/// The spec's state-dict listing (276 keys, ViT-B/14) must be exactly
/// what the derived ViT-B configuration expects.
#[test]
fn vit_b_matches_spec_listing() {
    let spec = ModelSpec::new(&MapperConfig::vit_b14());
    let expected = spec.tensors();
    assert_eq!(expected.len(), 276);
    let listing = include_str!("data/mapper-state-dict-vitb14.txt");
    let mut shapes = BTreeMap::new();
    for line in listing.lines().filter(|l| !l.is_empty()) {
        let mut cols = line.split('\t');
        let name = cols
            .next()
            .unwrap()
            .strip_prefix("model.")
            .unwrap()
            .to_string();
        let shape: Vec<usize> = cols
            .next()
            .unwrap()
            .trim_matches(|c| c == '(' || c == ')')
            .split(',')
            .filter_map(|s| s.trim().parse().ok())
            .collect();
        shapes.insert(name, shape);
    }
    assert_eq!(shapes.len(), 276);
    for t in &expected {
        assert_eq!(shapes.get(&t.name), Some(&t.shape), "{}", t.name);
    }
    assert_eq!(
        ModelSpec::from_shapes(&shapes).config(),
        &MapperConfig::vit_b14()
    );
    let params: usize = expected
        .iter()
        .filter(|t| !t.name.ends_with("num_batches_tracked"))
        .map(|t| t.shape.iter().product::<usize>())
        .sum();
    // 90,058,278 parameters plus 4,480 BatchNorm running-stat elements.
    assert_eq!(params, 90_058_278 + 4_480);
}

/// A ViT-S/14 retrain: 384-wide, 6 heads, projection 384→128.
#[test]
fn vit_s_is_derived_from_shapes() {
    let mut c = MapperConfig::vit_b14();
    c.vit.embed_dim = 384;
    c.vit.mlp_hidden = 1536;
    // Shapes as a ViT-S checkpoint would hold them (heads unknown here).
    let shapes: BTreeMap<String, Vec<usize>> = ModelSpec::new(&c)
        .tensors()
        .into_iter()
        .map(|t| (t.name.clone(), t.shape.clone()))
        .collect();
    let derived = ModelSpec::from_shapes(&shapes).config().clone();
    assert_eq!(derived.vit.num_heads, 6);
    assert_eq!(derived.vit.embed_dim, 384);
    assert_eq!(derived.vit.mlp_hidden, 1536);
    assert_eq!(derived.vit.depth, 12);
    assert!(derived.check().is_ok());
    let mut bad = derived;
    bad.vit.embed_dim = 385;
    assert!(bad.check().is_err());
}

/// 71 matrices for ViT-B: the patch embedding, four per block, the two
/// projections and the decoder's 20 convolutions; 16 unused tensors.
#[test]
fn roles_count_the_matrices() {
    let spec = ModelSpec::new(&MapperConfig::vit_b14());
    assert_eq!(spec.matrices().count(), 71);
    let unused = spec.tensors().iter().filter(|t| !t.role.is_read()).count();
    assert_eq!(unused, 16);
}
