//! Scrubbing the token from text: every message and file the engine
//! writes goes through a [`Redactor`], so a secret that slipped into an
//! error (a URL with `?access_token=`, a server echoing a header) is never
//! printed or stored.

/// Scrubs secrets from text before it is printed or written.
#[derive(Clone, Default)]
pub struct Redactor {
    secrets: Vec<String>,
}

impl Redactor {
    /// A redactor for these secrets (empty ones are ignored), as written
    /// and as percent-encoded in a URL query.
    pub fn new(secrets: impl IntoIterator<Item = String>) -> Redactor {
        let mut all: Vec<String> = Vec::new();
        for s in secrets.into_iter().filter(|s| s.len() >= 4) {
            let encoded = mapit_core::url::encode_query_value(&s);
            if encoded != s {
                all.push(encoded);
            }
            all.push(s);
        }
        Redactor { secrets: all }
    }

    /// `text` with every secret replaced by `…redacted`.
    pub fn apply(&self, text: &str) -> String {
        let mut out = text.to_owned();
        for s in &self.secrets {
            if out.contains(s.as_str()) {
                out = out.replace(s.as_str(), "…redacted");
            }
        }
        out
    }
}

impl std::fmt::Debug for Redactor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Redactor({} secrets)", self.secrets.len())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn redactor() {
        let r = Redactor::new(["MLY|123|secret".to_string(), String::new()]);
        assert_eq!(r.apply("token MLY|123|secret here"), "token …redacted here");
        assert_eq!(
            r.apply("GET /t?access_token=MLY%7C123%7Csecret failed"),
            "GET /t?access_token=…redacted failed"
        );
    }
}
