//! YAML as MIA's Python reads it.
//!
//! MIA reads its configs with OmegaConf and its filter pipelines with
//! PyYAML, and both give a plain scalar its YAML 1.1 meaning (`yes`, `off`,
//! `True` are booleans, `017` is octal, `1e3` is a string). The syntax —
//! block and flow collections, anchors and aliases, block scalars, quoting —
//! is parsed by `saphyr-parser`; this module builds the tree from its events
//! and applies PyYAML's `safe_load` rules on top (docs/curate.md, "YAML"):
//! implicit resolution of plain scalars, the core tags (`!!str`, `!!int`…),
//! `<<` merge keys, one document per file. Dates stay strings, as OmegaConf
//! has them.
//!
//! Every node keeps its line and column, so a caller can say where a bad
//! value is; an alias costs as many nodes as it copies, and the whole tree
//! is bounded ([`MAX_NODES`], [`MAX_DEPTH`]), so no input can make it grow
//! past a budget.
//!
//! One module per job, each using only those listed after it: `build`
//! (the parser's events to a tree, within the bounds), `merge` (`<<` merge
//! keys and duplicate keys), `resolve` (what a scalar means, by PyYAML's
//! rules), `error` ([`YamlError`]) and `tree` (the [`Node`]s a document
//! becomes).

mod build;
mod error;
mod merge;
mod resolve;
mod tree;

pub use build::{parse, MAX_DEPTH, MAX_NODES};
pub use error::YamlError;
pub use resolve::resolve_plain;
pub use tree::{join, Entry, Node, Pos, Value};
