//! How a client behaves: retries, timeouts, rates, windows and the
//! `User-Agent`, with the values a run takes from its config
//! ([`ClientOptions::for_job`]) and the defaults when none says.

use std::collections::BTreeMap;
use std::time::Duration;

use mapit_config::Service;

/// Retry and timing settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RetryPolicy {
    /// Attempts in all, the first included.
    pub max_attempts: u32,
    /// Backoff before the second attempt; doubles each time.
    pub base_delay: Duration,
    /// Backoff cap.
    pub max_delay: Duration,
    /// Timeout of one whole request (connect to last body byte).
    pub timeout: Duration,
}

impl Default for RetryPolicy {
    fn default() -> Self {
        RetryPolicy {
            max_attempts: 6,
            base_delay: Duration::from_millis(500),
            max_delay: Duration::from_secs(60),
            timeout: Duration::from_secs(120),
        }
    }
}

/// The `User-Agent` mapit sends: the project and a working contact (the
/// repository, as Cargo.toml and README name it), which Overpass (406
/// without one) and Nominatim's usage policy ask for.
pub const USER_AGENT: &str = concat!(
    "mapit/",
    env!("CARGO_PKG_VERSION"),
    " (+",
    env!("CARGO_PKG_REPOSITORY"),
    ")"
);

/// Client settings.
#[derive(Debug, Clone)]
pub struct ClientOptions {
    /// `User-Agent` of every request (Nominatim's policy requires one that
    /// identifies the application).
    pub user_agent: String,
    /// Requests in flight at once, all services together.
    pub concurrency: usize,
    /// Requests per second per service (missing: unlimited).
    pub rates: BTreeMap<Service, f64>,
    /// Retries and timeout.
    pub retry: RetryPolicy,
    /// Seed of the jitter.
    pub seed: u64,
    /// Largest body accepted, bytes.
    pub max_body: u64,
    /// Per service: how long a spent rate-limit window stays closed when
    /// the server names no time of its own (missing: [`DEFAULT_WINDOW`]).
    pub windows: BTreeMap<Service, Duration>,
    /// Per service: a page that names when the next slot opens, asked
    /// after a 429 (Overpass's `/api/status`).
    pub slot_status: BTreeMap<Service, String>,
    /// Per service: the timeout of one request when it differs from
    /// `retry.timeout` (Overpass: longer than the query's own
    /// `[timeout:…]` plus the download).
    pub timeouts: BTreeMap<Service, Duration>,
    /// Windows one request may wait for before it counts as exhausted.
    pub max_waits: u32,
}

impl ClientOptions {
    /// The client of a run of `config`'s job, as one of `share` parts
    /// (each of N shards takes 1/N of the job's rates).
    pub fn for_job(config: &mapit_config::Config, share: f64) -> ClientOptions {
        let l = &config.limits;
        let overpass = config.services.overpass.trim_end_matches('/');
        let timeout = Duration::from_secs_f64(l.timeout_s);
        let overpass_timeout = Duration::from_secs_f64(l.overpass_timeout_s);
        ClientOptions {
            user_agent: config
                .user_agent
                .clone()
                .unwrap_or_else(|| USER_AGENT.to_owned()),
            concurrency: l.concurrency,
            rates: l.rates.iter().map(|(s, r)| (*s, r / share)).collect(),
            retry: RetryPolicy {
                max_attempts: l.max_attempts,
                base_delay: Duration::from_millis(l.backoff_base_ms),
                max_delay: Duration::from_millis(l.backoff_max_ms),
                timeout,
            },
            seed: l.seed,
            max_body: 1 << 30,
            windows: l
                .windows_s
                .iter()
                // Too long for a `Duration`: the longest (every window is
                // cut to that when it closes, `Windows::close`).
                .map(|(s, w)| {
                    (
                        *s,
                        Duration::try_from_secs_f64(*w).unwrap_or(LONGEST_WINDOW),
                    )
                })
                .collect(),
            slot_status: [(Service::Overpass, format!("{overpass}/status"))].into(),
            timeouts: [(Service::Overpass, overpass_timeout)].into(),
            max_waits: l.max_waits,
        }
    }
}

/// How long a spent window stays closed when neither the server nor the
/// configuration says: Mapillary's limits are per minute.
pub const DEFAULT_WINDOW: Duration = Duration::from_secs(60);

/// The longest a window is kept closed, whatever a server or the
/// configuration says: no service names more than a day, and an absurd
/// `Retry-After` must not overflow the clock arithmetic.
pub(super) const LONGEST_WINDOW: Duration = Duration::from_secs(7 * 86_400);

impl Default for ClientOptions {
    fn default() -> Self {
        ClientOptions {
            user_agent: USER_AGENT.to_owned(),
            concurrency: 8,
            rates: BTreeMap::new(),
            retry: RetryPolicy::default(),
            seed: 0,
            max_body: 1 << 30,
            windows: BTreeMap::new(),
            slot_status: BTreeMap::new(),
            timeouts: BTreeMap::new(),
            max_waits: 30,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_user_agent_names_the_project_and_its_contact() {
        // Overpass answers 406 and Nominatim 403 to anonymous clients; the
        // contact must be the one README publishes, not a placeholder.
        let readme = std::fs::read_to_string(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../README.md"),
        )
        .unwrap();
        let repo = env!("CARGO_PKG_REPOSITORY");
        assert!(repo.starts_with("https://"), "{repo}");
        assert!(readme.contains(repo), "README does not name {repo}");
        assert!(USER_AGENT.starts_with("mapit/"), "{USER_AGENT}");
        assert!(USER_AGENT.contains(repo), "{USER_AGENT}");
        assert_eq!(ClientOptions::default().user_agent, USER_AGENT);
    }

    #[test]
    fn overpass_gets_a_deadline_past_its_own_timeout() {
        let c = mapit_config::Config::new(vec![]);
        let o = ClientOptions::for_job(&c, 1.0);
        let t = o.timeouts[&Service::Overpass];
        assert!(t > Duration::from_secs(mapit_osm::overpass::QUERY_TIMEOUT_S.into()));
        assert!(o.slot_status[&Service::Overpass].ends_with("/api/status"));
        assert_eq!(o.windows[&Service::Overpass], Duration::from_secs(30));
        assert_eq!(o.windows[&Service::Graph], Duration::from_secs(60));
        // A shard of four takes a quarter of the job's rates.
        let shard = ClientOptions::for_job(&c, 4.0);
        assert_eq!(shard.rates[&Service::Graph] * 4.0, o.rates[&Service::Graph]);
    }
}
