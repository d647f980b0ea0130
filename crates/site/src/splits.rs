//! How the site shows splits: their order in legends and galleries, and
//! their colours (used by the stylesheet's swatches, the map's points and
//! the position plots alike).

use std::collections::BTreeSet;

use crate::dataset::UNASSIGNED;

/// The colour of a split on the map and in legends: MIA's three stages
/// get fixed colours, unlisted samples grey, others a colour by position.
pub fn split_color(name: &str, index: usize) -> &'static str {
    const OTHERS: [&str; 6] = [
        "#9467bd", "#d62728", "#17becf", "#bcbd22", "#e377c2", "#8c564b",
    ];
    match name {
        "train" => "#1f77b4",
        "val" => "#ff7f0e",
        "test" => "#2ca02c",
        UNASSIGNED => "#8c8c8c",
        _ => OTHERS[index % OTHERS.len()],
    }
}

/// Split names in display order: train, val, test, the others by name,
/// unassigned last.
pub fn order_splits<'a>(names: impl IntoIterator<Item = &'a str>) -> Vec<String> {
    let set: BTreeSet<&str> = names.into_iter().collect();
    let rank = |s: &str| match s {
        "train" => 0,
        "val" => 1,
        "test" => 2,
        UNASSIGNED => 4,
        _ => 3,
    };
    let mut v: Vec<&str> = set.into_iter().collect();
    v.sort_by(|a, b| rank(a).cmp(&rank(b)).then(a.cmp(b)));
    v.into_iter().map(str::to_string).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_order_and_colours() {
        assert_eq!(
            order_splits(["zeta", UNASSIGNED, "test", "train", "alpha", "val", "train"]),
            vec!["train", "val", "test", "alpha", "zeta", UNASSIGNED]
        );
        assert_ne!(split_color("train", 0), split_color("val", 1));
    }
}
