//! A mapping's entries as PyYAML and OmegaConf leave them: `<<` merge
//! keys applied in PyYAML's order, duplicate keys refused as OmegaConf
//! refuses them.

use super::error::YamlError;
use super::tree::{Entry, Node, Pos, Value};

/// A mapping key on its way to its value.
pub(super) struct Key {
    pub(super) name: String,
    pub(super) pos: Pos,
    /// A plain `<<`.
    pub(super) merge: bool,
}

/// Applies `<<` merge keys and refuses duplicate keys (OmegaConf refuses
/// them; PyYAML would keep the last).
///
/// PyYAML's order: the merged mappings' keys first — of `<<: [a, b]`, `a`
/// wins over `b` — and the mapping's own keys win over every merged one.
pub(super) fn merge(entries: Vec<(Key, Node)>) -> Result<Vec<Entry>, YamlError> {
    let mut merged: Vec<Entry> = Vec::new();
    let mut own: Vec<Entry> = Vec::new();
    for (k, v) in entries {
        if k.merge {
            let sources: Vec<&Node> = match &v.value {
                Value::Map(_) => vec![&v],
                Value::Seq(items) => items.iter().collect(),
                _ => {
                    return Err(YamlError::at(
                        v.pos,
                        "<<",
                        format!(
                            "a merge key takes a mapping or a list of them, not {}",
                            v.value.type_name()
                        ),
                    ))
                }
            };
            // Later sources first, so earlier ones overwrite them.
            for src in sources.into_iter().rev() {
                let Value::Map(m) = &src.value else {
                    return Err(YamlError::at(
                        src.pos,
                        "<<",
                        format!("a merge key takes mappings, not {}", src.value.type_name()),
                    ));
                };
                for e in m {
                    match merged.iter_mut().find(|x| x.key == e.key) {
                        Some(x) => x.value = e.value.clone(),
                        None => merged.push(e.clone()),
                    }
                }
            }
            continue;
        }
        if own.iter().any(|e| e.key == k.name) {
            return Err(YamlError::at(
                k.pos,
                &k.name,
                "duplicate key (OmegaConf refuses it)",
            ));
        }
        own.push(Entry {
            key: k.name,
            key_pos: k.pos,
            value: v,
        });
    }
    for e in own {
        match merged.iter_mut().find(|x| x.key == e.key) {
            Some(x) => *x = e,
            None => merged.push(e),
        }
    }
    Ok(merged)
}
