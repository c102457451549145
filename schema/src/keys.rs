//! Every key expression of gannet, built in one place from one table of topics ([`TOPICS`]:
//! key, message type, publisher, readers), which keys, `gannet echo`, the monitor and
//! liveliness all use.
//!
//! Layout: `gannet/<robot>/<publisher>/<topic>`. A service publishes only under its own name,
//! so access control is one rule per service.

use thiserror::Error;

/// The services of the loop, in the order they appear in DESIGN.md.
pub const SERVICES: [&str; 5] = ["plant", "vision", "controller", "learner", "experiment"];

/// One topic of the loop: published by `publisher` under `gannet/<robot>/<publisher>/<name>`,
/// carrying messages of type `ty` ([`crate::Message::TYPE`]), read by `readers`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Topic {
    pub publisher: &'static str,
    pub name: &'static str,
    pub ty: &'static str,
    pub readers: &'static [&'static str],
}

pub const GOAL: Topic = Topic {
    publisher: "experiment",
    name: "goal",
    ty: "Goal",
    readers: &["plant", "controller", "learner"],
};
pub const RESULT: Topic = Topic {
    publisher: "experiment",
    name: "result",
    ty: "GoalResult",
    readers: &["monitor"],
};
pub const STATE: Topic = Topic {
    publisher: "plant",
    name: "state",
    ty: "JointState",
    // The experiment watches it for a stalled loop.
    readers: &["experiment", "monitor"],
};
pub const FRAME: Topic = Topic {
    publisher: "plant",
    name: "frame",
    ty: "CameraFrame",
    readers: &["vision"],
};
pub const TRUTH: Topic = Topic {
    publisher: "plant",
    name: "truth",
    ty: "GroundTruth",
    readers: &["experiment", "monitor"],
};
pub const OBSERVATION: Topic = Topic {
    publisher: "vision",
    name: "observation",
    ty: "Observation",
    // The controller and the experiment read it in stream mode (Setup II) only.
    readers: &["controller", "learner", "experiment"],
};
/// The settled observations again, for those that act on a step's settled frame only (step
/// mode, Setup I): one message a step instead of one a frame.
pub const SETTLED: Topic = Topic {
    publisher: "vision",
    name: "settled",
    ty: "Observation",
    readers: &["controller", "experiment"],
};
pub const COMMAND: Topic = Topic {
    publisher: "controller",
    name: "command",
    ty: "JointCommand",
    // The experiment watches it for a stalled loop.
    readers: &["plant", "experiment"],
};
pub const WEIGHTS: Topic = Topic {
    publisher: "learner",
    name: "weights",
    ty: "Weights",
    // The experiment notes in each goal's record what the learner's change detection found.
    readers: &["controller", "experiment"],
};

/// Every data topic of the loop.
pub const TOPICS: [Topic; 9] = [
    GOAL,
    RESULT,
    STATE,
    FRAME,
    TRUTH,
    OBSERVATION,
    SETTLED,
    COMMAND,
    WEIGHTS,
];

/// The topic a key names (`gannet/<robot>/<publisher>/<name>`), if any.
pub fn topic_of(key: &str) -> Option<&'static Topic> {
    let mut parts = key.rsplit('/');
    let (name, publisher) = (parts.next()?, parts.next()?);
    TOPICS
        .iter()
        .find(|t| t.name == name && t.publisher == publisher)
}

/// Why a robot name cannot be used in a key expression.
#[derive(Debug, Error, PartialEq, Eq)]
pub enum KeyError {
    #[error("robot name is empty")]
    Empty,
    #[error("robot name {name:?} contains {ch:?}; use letters, digits, '-' and '_' only")]
    BadChar { name: String, ch: char },
}

/// The keys of one robot.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Keys {
    robot: String,
}

impl Keys {
    /// Keys for `robot`, which must be a single non-empty chunk of `[A-Za-z0-9_-]`.
    pub fn new(robot: &str) -> Result<Self, KeyError> {
        if robot.is_empty() {
            return Err(KeyError::Empty);
        }
        if let Some(ch) = robot
            .chars()
            .find(|c| !(c.is_ascii_alphanumeric() || *c == '-' || *c == '_'))
        {
            return Err(KeyError::BadChar {
                name: robot.to_string(),
                ch,
            });
        }
        Ok(Self {
            robot: robot.to_string(),
        })
    }

    pub fn robot(&self) -> &str {
        &self.robot
    }

    fn key(&self, publisher: &str, topic: &str) -> String {
        format!("gannet/{}/{}/{}", self.robot, publisher, topic)
    }

    /// The key of `topic` for this robot.
    pub fn of(&self, topic: &Topic) -> String {
        self.key(topic.publisher, topic.name)
    }

    /// Goal: experiment → plant, controller, learner.
    pub fn goal(&self) -> String {
        self.of(&GOAL)
    }
    /// GoalResult: experiment → monitors.
    pub fn result(&self) -> String {
        self.of(&RESULT)
    }
    /// JointState: plant → monitors.
    pub fn state(&self) -> String {
        self.of(&STATE)
    }
    /// CameraFrame: plant → vision.
    pub fn frame(&self) -> String {
        self.of(&FRAME)
    }
    /// GroundTruth: plant → experiment (simulation only).
    pub fn truth(&self) -> String {
        self.of(&TRUTH)
    }
    /// Observation: vision → controller, learner, experiment.
    pub fn observation(&self) -> String {
        self.of(&OBSERVATION)
    }
    /// Observation, the settled ones: vision → controller, experiment (step mode).
    pub fn settled(&self) -> String {
        self.of(&SETTLED)
    }
    /// The observations a reader that acts on a goal's steps reads: every one in stream mode
    /// (Setup II acts on each tick), the settled ones in step mode.
    pub fn acted_on(&self, stream: bool) -> String {
        if stream {
            self.observation()
        } else {
            self.settled()
        }
    }
    /// JointCommand: controller → plant.
    pub fn command(&self) -> String {
        self.of(&COMMAND)
    }
    /// Weights: learner → controller.
    pub fn weights(&self) -> String {
        self.of(&WEIGHTS)
    }
    /// Liveliness token of one service.
    pub fn alive(&self, service: &str) -> String {
        self.key("alive", service)
    }
    /// Every data key of this robot, for tests and monitors.
    pub fn all_topics(&self) -> Vec<String> {
        TOPICS.iter().map(|t| self.of(t)).collect()
    }
    /// Every key of one robot: `gannet/<robot>/**`.
    pub fn everything(&self) -> String {
        format!("gannet/{}/**", self.robot)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    #[test]
    fn no_two_keys_collide() {
        let k = Keys::new("oscar").unwrap();
        let mut all = k.all_topics();
        all.extend(SERVICES.iter().map(|s| k.alive(s)));
        let set: HashSet<_> = all.iter().collect();
        assert_eq!(set.len(), all.len(), "{all:?}");
        for key in &all {
            assert!(key.starts_with("gannet/oscar/"), "{key}");
            assert_eq!(key.split('/').count(), 4, "{key}");
        }
    }

    #[test]
    fn each_topic_lives_under_its_publisher() {
        let k = Keys::new("r1").unwrap();
        assert_eq!(k.observation(), "gannet/r1/vision/observation");
        assert_eq!(k.weights(), "gannet/r1/learner/weights");
        assert_eq!(k.alive("plant"), "gannet/r1/alive/plant");
    }

    #[test]
    fn the_table_names_real_types_and_services() {
        use crate::messages::*;
        use crate::Message;
        let types = [
            Goal::TYPE,
            GoalResult::TYPE,
            JointState::TYPE,
            CameraFrame::TYPE,
            GroundTruth::TYPE,
            Observation::TYPE,
            JointCommand::TYPE,
            Weights::TYPE,
        ];
        let k = Keys::new("r1").unwrap();
        for t in TOPICS {
            assert!(types.contains(&t.ty), "{t:?}");
            assert!(SERVICES.contains(&t.publisher), "{t:?}");
            for r in t.readers {
                assert!(SERVICES.contains(r) || *r == "monitor", "{t:?}");
            }
            assert_eq!(topic_of(&k.of(&t)), Some(&t));
        }
        assert_eq!(topic_of("gannet/r1/alive/plant"), None);
    }

    #[test]
    fn bad_robot_names_are_rejected() {
        assert_eq!(Keys::new(""), Err(KeyError::Empty));
        for bad in ["a/b", "a*", "x y", "$r", "r#1", "q?"] {
            assert!(
                matches!(Keys::new(bad), Err(KeyError::BadChar { .. })),
                "{bad}"
            );
        }
    }
}
