//! Change detection: the world has changed (a camera turned) when the network is surprised by
//! the samples of two goals in a row, each more than `threshold` times as much as it usually
//! is by a new goal's samples; the samples of the goals before those two are then forgotten.
//!
//! A goal's surprise is the network's error on its samples over its error on its training
//! set. How surprised the network usually is, is the median over the last [`USUAL_GOALS`]
//! goals. A young network is surprised by much: it has not yet seen most of what a goal
//! brings. So the measure is relative, and needs no settling time: a change can be told from
//! the moment [`USUAL_MIN`] goals have been judged, and after a change the count starts
//! again. One surprising goal alone is taken for an outlier.

use serde::{Deserialize, Serialize};

/// Goals over which the usual surprise is the median.
pub const USUAL_GOALS: usize = 10;

/// Goals judged (since the start or the last change) before a change can be told.
pub const USUAL_MIN: usize = 5;

/// What the detector remembers.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ChangeDetector {
    /// The first goal whose samples are kept (moves when a change is detected).
    pub since_goal: u32,
    /// Changes detected so far.
    pub changes: u32,
    /// Goals in a row whose samples surprised the network.
    pub surprised_in_a_row: u32,
    /// The surprise of the last goals judged, oldest first, at most [`USUAL_GOALS`].
    pub recent: Vec<f64>,
}

impl ChangeDetector {
    /// How surprised the network usually is by a new goal: the median of the recent goals;
    /// `None` while fewer than [`USUAL_MIN`] have been judged.
    pub fn usual(&self) -> Option<f64> {
        if self.recent.len() < USUAL_MIN {
            return None;
        }
        let mut v = self.recent.clone();
        v.sort_by(f64::total_cmp);
        let n = v.len();
        Some(if n % 2 == 1 {
            v[n / 2]
        } else {
            (v[n / 2 - 1] + v[n / 2]) / 2.0
        })
    }

    /// Goal `goal` surprised the network by `surprise` (0: no network yet, not judged).
    /// Returns the goal from which samples are kept when this is a change, `None` otherwise.
    pub fn observe(&mut self, threshold: f64, goal: u32, surprise: f64) -> Option<u32> {
        if !(surprise > 0.0 && surprise.is_finite()) {
            self.surprised_in_a_row = 0;
            return None;
        }
        let surprising = threshold > 0.0
            && self
                .usual()
                .is_some_and(|u| surprise > threshold * u.max(f64::MIN_POSITIVE));
        self.recent.push(surprise);
        if self.recent.len() > USUAL_GOALS {
            self.recent.remove(0);
        }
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
        self.recent.clear();
        self.changes += 1;
        Some(from)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A detector that has judged `goals` goals from goal 0 on, each surprising by `s`.
    fn judged(goals: u32, s: f64) -> ChangeDetector {
        let mut d = ChangeDetector::default();
        for g in 0..goals {
            assert_eq!(d.observe(50.0, g, s), None);
        }
        d
    }

    #[test]
    fn two_goals_in_a_row_far_above_the_usual_surprise_are_a_change() {
        let mut d = judged(10, 0.2);
        assert_eq!(d.usual(), Some(0.2));
        // One surprising goal is an outlier.
        assert_eq!(d.observe(50.0, 10, 100.0), None);
        assert_eq!(d.observe(50.0, 11, 0.3), None);
        // Two in a row: forget before the first of them.
        assert_eq!(d.observe(50.0, 12, 100.0), None);
        assert_eq!(d.observe(50.0, 13, 100.0), Some(12));
        assert_eq!((d.since_goal, d.changes), (12, 1));
        // The count starts again: the network of the new world is judged afresh.
        assert_eq!(d.usual(), None);
    }

    #[test]
    fn the_measure_is_relative_to_how_surprised_the_network_usually_is() {
        // A young network, usually surprised 20-fold: 100 is not a change...
        let mut young = judged(6, 20.0);
        assert_eq!(young.observe(50.0, 6, 100.0), None);
        assert_eq!(young.observe(50.0, 7, 100.0), None);
        // ...but for one that has learnt (usually 0.5), far smaller surprises are.
        let mut learnt = judged(6, 0.5);
        assert_eq!(learnt.observe(50.0, 6, 30.0), None);
        assert_eq!(learnt.observe(50.0, 7, 30.0), Some(6));
    }

    #[test]
    fn a_change_can_be_told_early_but_not_before_the_usual_is_known() {
        // Fewer than USUAL_MIN goals judged: never.
        let mut d = judged(USUAL_MIN as u32 - 2, 0.1);
        assert_eq!(d.observe(50.0, 3, 1e6), None);
        assert_eq!(d.observe(50.0, 4, 1e6), None);
        // Goals without a network are not judged and break a run.
        let mut d = judged(USUAL_MIN as u32, 0.1);
        assert_eq!(d.observe(50.0, 5, 1e6), None);
        assert_eq!(d.observe(50.0, 6, 0.0), None);
        assert_eq!(d.observe(50.0, 7, 1e6), None);
        assert_eq!(d.observe(50.0, 8, 1e6), Some(7));
        // Off.
        let mut off = judged(10, 0.1);
        for g in 10..20 {
            assert_eq!(off.observe(0.0, g, 1e9), None);
        }
    }
}
