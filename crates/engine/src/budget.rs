//! The daily budget of coverage tiles.
//!
//! Mapillary limits vector tiles per application and day (50,000), unlike
//! its per-minute Graph limits, so a spent budget is no window to wait
//! out in a run: the run stops cleanly before it would pass the budget,
//! saying when it can go on, and the next run resumes from the caches.
//!
//! The count is the application's, not the dataset's: it lives in a
//! state folder (`limits.state_dir`, else `$MAPIT_STATE_DIR`, else
//! `$XDG_STATE_HOME/mapit`, else `~/.local/state/mapit`) under the
//! application's client id — the public middle part of an `MLY|id|secret`
//! token, never the secret — so every job on the machine that uses the
//! same application counts against one budget, and no dataset holds
//! run-to-run state. Days are UTC calendar days. Runs that overlap in time
//! on one machine may undercount (each keeps its own count and the last
//! write wins); a shard of N takes 1/N of the budget, as of the rates.

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use serde::{Deserialize, Serialize};

use crate::error::EngineError;
use crate::fsio;

/// The saved count.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
struct Count {
    /// `YYYY-MM-DD`, UTC.
    day: String,
    /// Tiles requested that day.
    tiles: u64,
}

/// The tiles a run may still fetch today.
pub(crate) struct TileBudget {
    limit: u64,
    path: Option<PathBuf>,
    count: Mutex<Count>,
}

/// Milliseconds since 1970 now.
fn now_ms() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_millis() as i64)
}

fn day_of(ms: i64) -> String {
    mapit_core::time::iso8601_utc(ms)[..10].to_owned()
}

/// The state folder, when one can be named.
pub(crate) fn state_dir(configured: Option<&Path>) -> Option<PathBuf> {
    if let Some(p) = configured {
        return Some(p.to_path_buf());
    }
    let var = |k: &str| {
        std::env::var_os(k)
            .filter(|v| !v.is_empty())
            .map(PathBuf::from)
    };
    var("MAPIT_STATE_DIR")
        .or_else(|| var("XDG_STATE_HOME").map(|p| p.join("mapit")))
        .or_else(|| var("HOME").map(|p| p.join(".local/state/mapit")))
}

/// The application a token belongs to (`MLY|<client id>|<secret>`), as a
/// file name; `app` for tokens of another shape.
fn application(token: &str) -> String {
    let mut parts = token.split('|');
    match (parts.next(), parts.next(), parts.next()) {
        (Some("MLY"), Some(id), Some(_))
            if !id.is_empty() && id.bytes().all(|b| b.is_ascii_digit()) =>
        {
            id.to_owned()
        }
        _ => "app".to_owned(),
    }
}

impl TileBudget {
    /// The budget of `limit` tiles a day for the application of `token`,
    /// counted in `dir` (none: counted for this run only).
    pub(crate) fn open(limit: u64, dir: Option<&Path>, token: Option<&str>) -> TileBudget {
        let path = dir.map(|d| d.join(format!("tiles-{}.json", application(token.unwrap_or("")))));
        let count = path
            .as_deref()
            .and_then(|p| fsio::read_optional(p).ok().flatten())
            .and_then(|b| serde_json::from_slice::<Count>(&b).ok())
            .unwrap_or_default();
        TileBudget {
            limit,
            path,
            count: Mutex::new(count),
        }
    }

    /// Takes one tile of today's budget, or says when the run can go on.
    pub(crate) fn spend(&self) -> Result<(), EngineError> {
        self.spend_at(now_ms())
    }

    fn spend_at(&self, now: i64) -> Result<(), EngineError> {
        let today = day_of(now);
        let mut c = self.count.lock().unwrap_or_else(|p| p.into_inner());
        if c.day != today {
            *c = Count {
                day: today.clone(),
                tiles: 0,
            };
        }
        if c.tiles >= self.limit {
            let day_ms = 86_400_000;
            let next = (now.div_euclid(day_ms) + 1) * day_ms;
            let left_min = (next - now + 59_999) / 60_000;
            return Err(EngineError::Budget(format!(
                "today's budget of {} coverage tiles (limits.tiles_per_day, UTC {today}) is spent; \
                 run again after {} ({} h {:02} min from now): the run resumes where it stopped",
                self.limit,
                mapit_core::time::iso8601_utc(next),
                left_min / 60,
                left_min % 60
            )));
        }
        c.tiles += 1;
        if let Some(p) = &self.path {
            // Best effort: a count that cannot be saved still guards this run.
            if let Some(d) = p.parent() {
                let _ = fsio::create_dir(d);
            }
            if let Ok(json) = serde_json::to_vec(&*c) {
                let _ = fsio::write_atomic(p, &json);
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_budget_is_per_day_and_says_when_to_go_on() {
        let dir = std::env::temp_dir().join(format!("mapit-budget-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let day = 1_766_534_400_000; // 2025-12-24T00:00:00Z
        let b = TileBudget::open(2, Some(&dir), Some("MLY|4242|secret"));
        b.spend_at(day + 1000).unwrap();
        b.spend_at(day + 2000).unwrap();
        let e = b.spend_at(day + 22 * 3_600_000).unwrap_err().to_string();
        assert!(e.contains("budget of 2 coverage tiles"), "{e}");
        assert!(e.contains("2025-12-25T00:00:00"), "{e}");
        assert!(e.contains("2 h 00 min"), "{e}");
        // Saved under the client id, never the secret; a new run reads it.
        let saved = std::fs::read_to_string(dir.join("tiles-4242.json")).unwrap();
        assert!(!saved.contains("secret"));
        let again = TileBudget::open(2, Some(&dir), Some("MLY|4242|secret"));
        assert!(again.spend_at(day + 3000).is_err());
        // The next day starts afresh.
        again.spend_at(day + 86_400_000).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
    }
}
