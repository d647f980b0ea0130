//! Sorting a file's tensors (or views of them, before their bytes are read)
//! out by the architecture their shapes describe: those it reads, and the
//! names of those it drops that a caller should warn about.

use std::collections::{BTreeMap, HashSet};

use crate::spec::{ModelSpec, LEGACY_TENSORS};

/// A file's tensors sorted out by their [`ModelSpec`].
#[derive(Debug)]
pub(crate) struct Used<T> {
    /// The spec of the configuration the shapes describe.
    pub(crate) spec: ModelSpec,
    /// The tensors the spec names, by name without `model.`.
    pub(crate) tensors: BTreeMap<String, T>,
    /// The others, less [`LEGACY_TENSORS`], sorted.
    pub(crate) ignored: Vec<String>,
}

impl<T> Used<T> {
    /// Sorts `items` (names with or without `model.`) out by the spec that
    /// their shapes describe.
    pub(crate) fn sort_out(
        items: impl IntoIterator<Item = (String, T)>,
        shape: impl Fn(&T) -> Vec<usize>,
    ) -> Self {
        let items: BTreeMap<String, T> = items
            .into_iter()
            .map(|(k, v)| (k.strip_prefix("model.").map(str::to_string).unwrap_or(k), v))
            .collect();
        let shapes = items.iter().map(|(k, v)| (k.clone(), shape(v))).collect();
        let spec = ModelSpec::from_shapes(&shapes);
        let known: HashSet<&str> = spec.tensors().iter().map(|t| t.name.as_str()).collect();
        let (tensors, unused): (BTreeMap<_, _>, BTreeMap<_, _>) = items
            .into_iter()
            .partition(|(k, _)| known.contains(k.as_str()));
        let ignored = unused
            .into_keys()
            .filter(|k| !LEGACY_TENSORS.contains(&k.as_str()))
            .collect();
        Self {
            spec,
            tensors,
            ignored,
        }
    }

    /// The same sorting with each kept item turned into another (a view
    /// into the tensor it describes); the first error stops it.
    pub(crate) fn try_map<U, E>(
        self,
        mut f: impl FnMut(&str, T) -> Result<U, E>,
    ) -> Result<Used<U>, E> {
        let mut tensors = BTreeMap::new();
        for (name, item) in self.tensors {
            let u = f(&name, item)?;
            tensors.insert(name, u);
        }
        Ok(Used {
            spec: self.spec,
            tensors,
            ignored: self.ignored,
        })
    }
}
