//! OSM tags as a small ordered list.
//!
//! OSM elements carry few tags (typically under a dozen), so a `Vec` of
//! pairs is both smaller and faster than a hash map: a linear scan over a
//! handful of short strings beats hashing, and the original order of the
//! source file is kept, which makes output deterministic. Keys are unique:
//! [`Tags::insert`] replaces an existing value.

use std::borrow::Cow;
use std::fmt;

use serde::de::{MapAccess, Visitor};
use serde::ser::SerializeMap;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// The tags of an OSM element: an ordered list of unique `(key, value)` pairs.
///
/// All keys and values live in one string buffer, so an element's tags cost
/// two allocations however many there are (loading a city allocates far
/// less, and dropping it is faster).
#[derive(Clone, Default, PartialEq, Eq, Hash)]
pub struct Tags {
    /// Keys and values back to back.
    buf: String,
    /// Per tag, the end offsets in `buf` of its key and of its value; a key
    /// starts where the previous value ended.
    ends: Vec<(u32, u32)>,
}

impl Tags {
    /// An empty tag list (does not allocate).
    pub const fn new() -> Self {
        Tags {
            buf: String::new(),
            ends: Vec::new(),
        }
    }

    /// An empty tag list with room for `tags` tags of `bytes` total length.
    pub fn with_capacity(tags: usize, bytes: usize) -> Self {
        Tags {
            buf: String::with_capacity(bytes),
            ends: Vec::with_capacity(tags),
        }
    }

    fn pair(&self, i: usize) -> (&str, &str) {
        let start = if i == 0 {
            0
        } else {
            self.ends[i - 1].1 as usize
        };
        let (k, v) = self.ends[i];
        (
            &self.buf[start..k as usize],
            &self.buf[k as usize..v as usize],
        )
    }

    fn position(&self, key: &str) -> Option<usize> {
        (0..self.ends.len()).find(|&i| self.pair(i).0 == key)
    }

    /// The value of `key`, if present.
    pub fn get(&self, key: &str) -> Option<&str> {
        self.position(key).map(|i| self.pair(i).1)
    }

    /// Whether `key` is present (with any value).
    pub fn contains_key(&self, key: &str) -> bool {
        self.position(key).is_some()
    }

    /// The pairs in their original order.
    pub fn iter(&self) -> TagsIter<'_> {
        self.into_iter()
    }

    /// Whether there are no tags.
    pub fn is_empty(&self) -> bool {
        self.ends.is_empty()
    }

    /// The number of tags.
    pub fn len(&self) -> usize {
        self.ends.len()
    }

    /// Appends a pair without checking for an existing key.
    fn push(&mut self, key: &str, value: &str) {
        // Offsets are u32: an element's tags are far below 4 GiB (OSM caps
        // keys and values at 255 characters each).
        self.buf.push_str(key);
        let k = self.buf.len() as u32;
        self.buf.push_str(value);
        self.ends.push((k, self.buf.len() as u32));
    }

    /// Rebuilds the buffer with pair `i` replaced (`Some`) or removed (`None`).
    fn rebuild(&mut self, i: usize, value: Option<&str>) {
        let mut out = Tags::with_capacity(self.ends.len(), self.buf.len());
        for j in 0..self.ends.len() {
            let (k, v) = self.pair(j);
            if j != i {
                out.push(k, v);
            } else if let Some(value) = value {
                out.push(k, value);
            }
        }
        *self = out;
    }

    /// Sets `key` to `value`, replacing the value of an existing key in place
    /// (keeping its position) or appending a new pair.
    pub fn insert(&mut self, key: impl Into<String>, value: impl Into<String>) {
        self.set(&key.into(), &value.into());
    }

    /// [`Tags::insert`] for borrowed strings (no intermediate `String`s).
    pub fn set(&mut self, key: &str, value: &str) {
        match self.position(key) {
            Some(i) if i + 1 == self.ends.len() => {
                let (k, _) = self.ends[i];
                self.buf.truncate(k as usize);
                self.buf.push_str(value);
                self.ends[i].1 = self.buf.len() as u32;
            }
            Some(i) => self.rebuild(i, Some(value)),
            None => self.push(key, value),
        }
    }

    /// Removes `key`, returning its value if it was present.
    pub fn remove(&mut self, key: &str) -> Option<String> {
        let i = self.position(key)?;
        let value = self.pair(i).1.to_owned();
        self.rebuild(i, None);
        Some(value)
    }

    /// Whether `key` is present with exactly `value`.
    pub fn is(&self, key: &str, value: &str) -> bool {
        self.get(key) == Some(value)
    }
}

impl fmt::Debug for Tags {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_map().entries(self.iter()).finish()
    }
}

impl FromIterator<(String, String)> for Tags {
    fn from_iter<I: IntoIterator<Item = (String, String)>>(iter: I) -> Self {
        let mut tags = Tags::new();
        tags.extend(iter);
        tags
    }
}

impl<'a> FromIterator<(&'a str, &'a str)> for Tags {
    fn from_iter<I: IntoIterator<Item = (&'a str, &'a str)>>(iter: I) -> Self {
        let mut tags = Tags::new();
        for (k, v) in iter {
            tags.set(k, v);
        }
        tags
    }
}

impl Extend<(String, String)> for Tags {
    fn extend<I: IntoIterator<Item = (String, String)>>(&mut self, iter: I) {
        for (k, v) in iter {
            self.set(&k, &v);
        }
    }
}

/// Iterator over `(key, value)` pairs of [`Tags`], in order.
#[derive(Clone, Debug)]
pub struct TagsIter<'a> {
    tags: &'a Tags,
    next: usize,
}

impl<'a> Iterator for TagsIter<'a> {
    type Item = (&'a str, &'a str);

    fn next(&mut self) -> Option<Self::Item> {
        if self.next >= self.tags.ends.len() {
            return None;
        }
        self.next += 1;
        Some(self.tags.pair(self.next - 1))
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        let n = self.tags.ends.len() - self.next;
        (n, Some(n))
    }
}

impl ExactSizeIterator for TagsIter<'_> {}

impl<'a> IntoIterator for &'a Tags {
    type Item = (&'a str, &'a str);
    type IntoIter = TagsIter<'a>;

    fn into_iter(self) -> TagsIter<'a> {
        TagsIter {
            tags: self,
            next: 0,
        }
    }
}

/// Serialised as a JSON-style map `{"key": "value", ...}`, the shape used by
/// Overpass and OSM API JSON.
impl Serialize for Tags {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut map = serializer.serialize_map(Some(self.len()))?;
        for (k, v) in self {
            map.serialize_entry(k, v)?;
        }
        map.end()
    }
}

/// Read from a map of strings; a repeated key keeps its last value.
impl<'de> Deserialize<'de> for Tags {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct TagsVisitor;
        impl<'de> Visitor<'de> for TagsVisitor {
            type Value = Tags;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a map of string tag keys to string values")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Tags, A::Error> {
                let mut tags = Tags::with_capacity(map.size_hint().unwrap_or(0).min(64), 0);
                while let Some((k, v)) = map.next_entry::<StrRef<'de>, StrRef<'de>>()? {
                    tags.set(&k.0, &v.0);
                }
                Ok(tags)
            }
            fn visit_unit<E>(self) -> Result<Tags, E> {
                Ok(Tags::new())
            }
        }
        deserializer.deserialize_any(TagsVisitor)
    }
}

/// A string that borrows from the input when it can (no escapes), so tag
/// strings are copied straight into the [`Tags`] buffer.
struct StrRef<'de>(Cow<'de, str>);

impl<'de> Deserialize<'de> for StrRef<'de> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = StrRef<'de>;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a string")
            }
            fn visit_borrowed_str<E>(self, v: &'de str) -> Result<StrRef<'de>, E> {
                Ok(StrRef(Cow::Borrowed(v)))
            }
            fn visit_str<E>(self, v: &str) -> Result<StrRef<'de>, E> {
                Ok(StrRef(Cow::Owned(v.to_owned())))
            }
            fn visit_string<E>(self, v: String) -> Result<StrRef<'de>, E> {
                Ok(StrRef(Cow::Owned(v)))
            }
        }
        deserializer.deserialize_str(V)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn insert_replaces_and_keeps_order() {
        let mut t = Tags::new();
        t.insert("a", "1");
        t.insert("b", "2");
        t.insert("a", "3");
        assert_eq!(t.len(), 2);
        assert_eq!(t.get("a"), Some("3"));
        assert_eq!(t.iter().collect::<Vec<_>>(), vec![("a", "3"), ("b", "2")]);
        assert!(t.contains_key("b"));
        assert!(!t.contains_key("c"));
        assert_eq!(t.remove("a").as_deref(), Some("3"));
        assert_eq!(t.len(), 1);
    }

    #[test]
    fn replace_middle_and_last() {
        let mut t: Tags = [("a", "1"), ("b", "2"), ("c", "3")].into_iter().collect();
        t.insert("b", "two");
        t.insert("c", "three!");
        t.insert("a", "");
        assert_eq!(
            t.iter().collect::<Vec<_>>(),
            vec![("a", ""), ("b", "two"), ("c", "three!")]
        );
        assert_eq!(t.remove("b").as_deref(), Some("two"));
        assert_eq!(
            t.iter().collect::<Vec<_>>(),
            vec![("a", ""), ("c", "three!")]
        );
        assert_eq!(format!("{t:?}"), r#"{"a": "", "c": "three!"}"#);
        let same: Tags = [("a", ""), ("c", "three!")].into_iter().collect();
        assert_eq!(t, same);
        assert_eq!(t.iter().len(), 2);
    }

    #[test]
    fn from_iter_dedups() {
        let t: Tags = vec![("k".to_string(), "1".to_string()), ("k".into(), "2".into())]
            .into_iter()
            .collect();
        assert_eq!(t.len(), 1);
        assert_eq!(t.get("k"), Some("2"));
    }
}
