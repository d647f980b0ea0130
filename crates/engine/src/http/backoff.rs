//! How long to wait before trying again: full jitter on an exponential
//! ceiling, from a seeded generator so that two runs with the same seed
//! wait the same amounts.

use std::sync::Mutex;
use std::time::Duration;

use super::options::RetryPolicy;

/// SplitMix64: a tiny seeded generator for backoff jitter, so two runs with
/// the same seed wait the same amounts (no dependency for ten lines).
struct SplitMix(u64);

impl SplitMix {
    fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The backoff of one client: its policy and its jitter, shared by every
/// worker (one sequence per client, so the seed fixes the whole run).
pub(super) struct Backoff {
    policy: RetryPolicy,
    rng: Mutex<SplitMix>,
}

impl Backoff {
    pub(super) fn new(policy: RetryPolicy, seed: u64) -> Backoff {
        Backoff {
            policy,
            rng: Mutex::new(SplitMix(seed)),
        }
    }

    /// Full jitter on an exponential ceiling, at least the server's
    /// `Retry-After` (capped by `max_delay`).
    pub(super) fn delay(&self, attempt: u32, retry_after_s: Option<f64>) -> Duration {
        let p = self.policy;
        let ceiling = p
            .base_delay
            .as_secs_f64()
            .mul_add(2f64.powi(attempt.saturating_sub(1).min(30) as i32), 0.0)
            .min(p.max_delay.as_secs_f64());
        let u = self
            .rng
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .next_f64();
        // Half fixed, half random: never hammer at once, never all in step.
        let d = ceiling * (0.5 + 0.5 * u);
        let d = d.max(retry_after_s.unwrap_or(0.0).min(p.max_delay.as_secs_f64()));
        Duration::from_secs_f64(d)
    }
}
