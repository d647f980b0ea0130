//! Why a config cannot be used, always naming the file and the key, so
//! a mistake is found without reading the reader's code.

use std::path::PathBuf;

use crate::yaml;

/// A config that cannot be used; every variant names the file and key.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read config {}: {error}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The OS error (said in the message, not chained, so a report
        /// with causes does not say it twice).
        error: std::io::Error,
    },
    /// TOML syntax or schema error.
    #[error("{}: {message}", path.display())]
    Toml {
        /// The file.
        path: PathBuf,
        /// The parser's message (it names the key and line).
        message: String,
    },
    /// YAML that cannot be read, or a MIA config value that is wrong: with
    /// line, column and key.
    #[error("{}: {error}", path.display())]
    Yaml {
        /// The file.
        path: PathBuf,
        /// Where and what (in the message, not chained: said once).
        error: yaml::YamlError,
    },
    /// A value that is present but wrong.
    #[error("{}: {key}: {message}", path.display())]
    Value {
        /// The file.
        path: PathBuf,
        /// The key, dotted (`places[2].bbox`).
        key: String,
        /// What is wrong.
        message: String,
    },
    /// The filter pipeline could not be loaded.
    #[error("filter pipeline {source_name}: {message}")]
    Pipeline {
        /// Built-in name or file.
        source_name: String,
        /// What is wrong.
        message: String,
    },
}
