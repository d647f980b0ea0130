//! YAML that cannot be read, or a value that is not what a reader needs:
//! always with the place in the text and the dotted key.

use super::tree::Pos;

/// YAML that cannot be read, or a value that is not what the reader needs.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("line {}, column {}: {}{message}", pos.line, pos.column, key_prefix(key))]
pub struct YamlError {
    /// Where.
    pub pos: Pos,
    /// The dotted key of the value (`cities[2].bound_type`), empty for the
    /// document itself or a syntax error.
    pub key: String,
    /// What is wrong.
    pub message: String,
}

fn key_prefix(key: &str) -> String {
    if key.is_empty() {
        String::new()
    } else {
        format!("{key}: ")
    }
}

impl YamlError {
    /// An error about the value at `pos` under `key`.
    pub fn at(pos: Pos, key: &str, message: impl Into<String>) -> YamlError {
        YamlError {
            pos,
            key: key.to_owned(),
            message: message.into(),
        }
    }
}
