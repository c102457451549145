//! Where a reader is in a stream of one goal's frames after another: each (goal, frame) is
//! taken once, in order, and none lies further ahead than a loop can run.

use crate::MAX_FRAMES_AHEAD;

/// What a reader makes of a message at (goal, frame).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// New and within the window: take it.
    Take,
    /// At or before the last taken: a replay (after a restart or a re-ask), dropped.
    Taken,
    /// Beyond the window: refused.
    Ahead,
}

/// The last (goal, frame) a reader took, and how many goals past it may come next (`None`:
/// any; the reader has its own rule for goals). Within a goal, and into a goal not yet seen,
/// frames may come at most [`MAX_FRAMES_AHEAD`] on.
#[derive(Debug, Clone, Default)]
pub struct Window {
    last: Option<(u32, u32)>,
    goals_ahead: Option<u32>,
}

impl Window {
    pub fn new(goals_ahead: Option<u32>) -> Self {
        Self {
            last: None,
            goals_ahead,
        }
    }

    /// What to make of (goal, frame), without moving.
    pub fn check(&self, goal: u32, frame: u32) -> Verdict {
        let within = match self.last {
            Some(last) if (goal, frame) <= last => return Verdict::Taken,
            Some((g, f)) if goal == g => frame - f <= MAX_FRAMES_AHEAD,
            Some((g, _)) => {
                frame <= MAX_FRAMES_AHEAD && self.goals_ahead.is_none_or(|n| goal - g <= n)
            }
            None => frame <= MAX_FRAMES_AHEAD,
        };
        if within {
            Verdict::Take
        } else {
            Verdict::Ahead
        }
    }

    /// Moves to (goal, frame), taken.
    pub fn take(&mut self, goal: u32, frame: u32) {
        self.last = Some((goal, frame));
    }

    /// The last (goal, frame) taken.
    pub fn last(&self) -> Option<(u32, u32)> {
        self.last
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_frame_once_in_order_and_none_too_far_ahead() {
        let mut w = Window::new(Some(1));
        assert_eq!(
            w.check(3, 7),
            Verdict::Take,
            "a fresh reader takes what comes first"
        );
        assert_eq!(w.check(3, MAX_FRAMES_AHEAD + 1), Verdict::Ahead);
        w.take(3, 7);
        assert_eq!(w.check(3, 7), Verdict::Taken);
        assert_eq!(w.check(2, 99), Verdict::Taken);
        assert_eq!(w.check(3, 7 + MAX_FRAMES_AHEAD), Verdict::Take);
        assert_eq!(w.check(3, 8 + MAX_FRAMES_AHEAD), Verdict::Ahead);
        assert_eq!(w.check(4, 0), Verdict::Take);
        assert_eq!(w.check(5, 0), Verdict::Ahead, "a goal beyond the next");
        let any = Window {
            last: Some((3, 7)),
            goals_ahead: None,
        };
        assert_eq!(any.check(5, 0), Verdict::Take, "the reader rules on goals");
        assert_eq!(any.check(5, MAX_FRAMES_AHEAD + 1), Verdict::Ahead);
    }
}
