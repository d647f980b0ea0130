//! A read-only view of an element's tags, so rules can see a road's tags with
//! an inferred `sidewalk` without copying or mutating the OSM data (MIA
//! mutates the shared tag dicts, which leaks inferred tags between images).

/// Something tags can be looked up in.
pub trait TagView {
    /// The value of `key`, if present.
    fn get(&self, key: &str) -> Option<&str>;
}

impl TagView for mapit_osm::Tags {
    fn get(&self, key: &str) -> Option<&str> {
        mapit_osm::Tags::get(self, key)
    }
}

/// Tags of `base` with some keys replaced (`Some`) or removed (`None`).
pub struct Overlay<'a, T: TagView + ?Sized> {
    /// The element's own tags.
    pub base: &'a T,
    /// Replacements, looked up first.
    pub replaced: &'a [(&'a str, Option<&'a str>)],
}

impl<T: TagView + ?Sized> TagView for Overlay<'_, T> {
    fn get(&self, key: &str) -> Option<&str> {
        match self.replaced.iter().find(|(k, _)| *k == key) {
            Some((_, v)) => *v,
            None => self.base.get(key),
        }
    }
}

/// A plain list of tags, for tests and examples.
#[derive(Clone, Debug, Default)]
pub struct TagList(pub Vec<(String, String)>);

impl TagView for TagList {
    fn get(&self, key: &str) -> Option<&str> {
        self.0
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }
}

/// Builds a [`TagList`] from string pairs.
pub fn tags(pairs: &[(&str, &str)]) -> TagList {
    TagList(
        pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect(),
    )
}
