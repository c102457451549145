//! Change detection: when the network's error on the samples of two goals in a row exceeds
//! `threshold` times its error on its training set, the world has changed (a camera turned)
//! and the samples of the goals before those two are forgotten. It is not asked within 50
//! goals of the last change (nor of the start), while the network is still young; one
//! surprising goal alone is taken for an outlier.

use serde::{Deserialize, Serialize};

/// Goals after a change (or the start) during which no change is detected.
pub const SETTLE_GOALS: u32 = 50;

/// What the detector remembers.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ChangeDetector {
    /// The first goal whose samples are kept (moves when a change is detected).
    pub since_goal: u32,
    /// Changes detected so far.
    pub changes: u32,
    /// Goals in a row whose samples surprised the network.
    pub surprised_in_a_row: u32,
}

impl ChangeDetector {
    /// Goal `goal` surprised the network by `surprise` (0: no network yet). Returns the goal
    /// from which samples are kept when this is a change, `None` otherwise.
    pub fn observe(&mut self, threshold: f64, goal: u32, surprise: f64) -> Option<u32> {
        let surprising =
            threshold > 0.0 && surprise > threshold && goal >= self.since_goal + SETTLE_GOALS;
        self.surprised_in_a_row = if surprising {
            self.surprised_in_a_row + 1
        } else {
            0
        };
        if self.surprised_in_a_row < 2 {
            return None;
        }
        let from = goal.saturating_sub(1);
        self.since_goal = from;
        self.surprised_in_a_row = 0;
        self.changes += 1;
        Some(from)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_surprising_goals_in_a_row_after_the_settling_goals_are_a_change() {
        let mut d = ChangeDetector::default();
        // Young network: never.
        assert_eq!(d.observe(30.0, 10, 1e6), None);
        assert_eq!(d.observe(30.0, 11, 1e6), None);
        // One surprising goal is an outlier.
        assert_eq!(d.observe(30.0, 60, 100.0), None);
        assert_eq!(d.observe(30.0, 61, 1.0), None);
        // Two in a row: forget before the first of them.
        assert_eq!(d.observe(30.0, 70, 100.0), None);
        assert_eq!(d.observe(30.0, 71, 100.0), Some(70));
        assert_eq!((d.since_goal, d.changes), (70, 1));
        // Off.
        let mut off = ChangeDetector::default();
        for g in 100..110 {
            assert_eq!(off.observe(0.0, g, 1e9), None);
        }
    }
}
