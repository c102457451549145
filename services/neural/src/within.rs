//! Learning within a landing goal: which frames of which goals the learner retrains on while
//! the goal is still flown, and the controller waits for.

/// When a landing run also learns within its goals: on every `every`-th frame (after the
/// first) of each of its first `goals` goals, the learner retrains on what it has, the goal's
/// frames so far included, and the controller flies the rest of the goal on those weights.
/// The learner and the controller must be given the same.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Within {
    pub every: u32,
    pub goals: u32,
}

impl Within {
    /// Whether goal `goal` is learned within.
    pub fn applies(&self, goal: u32) -> bool {
        self.every > 0 && goal < self.goals
    }

    /// Whether frame `frame` of goal `goal` is one to retrain on.
    pub fn at(&self, goal: u32, frame: u32) -> bool {
        self.applies(goal) && frame > 0 && frame % self.every == 0
    }
}
