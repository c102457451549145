//! Rate-limited warnings: a warning that repeats prints once, then at most once a period with
//! how many were held back since, so a flood of bad messages cannot flood the log.

use std::sync::Mutex;
use std::time::{Duration, Instant};

/// How often a repeated warning prints at most.
pub const PERIOD: Duration = Duration::from_secs(5);

#[derive(Debug)]
pub struct Throttle {
    period: Duration,
    /// When the last line printed, and how many were held back since.
    state: Mutex<(Option<Instant>, u64)>,
}

impl Throttle {
    pub fn new(period: Duration) -> Self {
        Self {
            period,
            state: Mutex::new((None, 0)),
        }
    }

    /// Whether one more occurrence at `now` prints: `Some(held back since the last line)`,
    /// or `None` to hold it back.
    pub fn check(&self, now: Instant) -> Option<u64> {
        let mut s = self.state.lock().unwrap_or_else(|p| p.into_inner());
        let due =
            s.0.is_none_or(|last| now.duration_since(last) >= self.period);
        if due {
            let held = s.1;
            *s = (Some(now), 0);
            Some(held)
        } else {
            s.1 += 1;
            None
        }
    }
}

impl Default for Throttle {
    fn default() -> Self {
        Self::new(PERIOD)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_prints_then_one_a_period_with_the_count_held_back() {
        let t = Throttle::new(Duration::from_secs(5));
        let t0 = Instant::now();
        assert_eq!(t.check(t0), Some(0));
        for k in 1..=999 {
            assert_eq!(t.check(t0 + Duration::from_millis(k)), None);
        }
        assert_eq!(t.check(t0 + Duration::from_secs(5)), Some(999));
        assert_eq!(t.check(t0 + Duration::from_secs(6)), None);
        assert_eq!(t.check(t0 + Duration::from_secs(11)), Some(1));
    }
}
