//! Reading a config file: its extension picks the reader (MIA's YAML or
//! mapit's TOML, each in its own module).

use std::path::Path;

use crate::config::Config;
use crate::error::ConfigError;

impl Config {
    /// Reads a config file: `.yaml`/`.yml` as MIA's format, anything else
    /// as mapit's TOML.
    pub fn load(path: &Path) -> Result<Config, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|error| ConfigError::Read {
            path: path.to_path_buf(),
            error,
        })?;
        let is_yaml = path
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| e.eq_ignore_ascii_case("yaml") || e.eq_ignore_ascii_case("yml"));
        if is_yaml {
            Config::from_mia_yaml(&text, path)
        } else {
            Config::from_toml(&text, path)
        }
    }
}
