//! Every key expression of gannet, built in one place.
//!
//! Layout: `gannet/<robot>/<publisher>/<topic>`. A service publishes only under its own name,
//! so access control is one rule per service.

use thiserror::Error;

/// The services of the loop, in the order they appear in DESIGN.md.
pub const SERVICES: [&str; 5] = ["plant", "vision", "controller", "learner", "experiment"];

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

    /// Goal: experiment → plant, controller, learner.
    pub fn goal(&self) -> String {
        self.key("experiment", "goal")
    }
    /// GoalResult: experiment → monitors.
    pub fn result(&self) -> String {
        self.key("experiment", "result")
    }
    /// JointState: plant → monitors.
    pub fn state(&self) -> String {
        self.key("plant", "state")
    }
    /// CameraFrame: plant → vision.
    pub fn frame(&self) -> String {
        self.key("plant", "frame")
    }
    /// GroundTruth: plant → experiment (simulation only).
    pub fn truth(&self) -> String {
        self.key("plant", "truth")
    }
    /// Observation: vision → controller, learner, experiment.
    pub fn observation(&self) -> String {
        self.key("vision", "observation")
    }
    /// JointCommand: controller → plant.
    pub fn command(&self) -> String {
        self.key("controller", "command")
    }
    /// Weights: learner → controller.
    pub fn weights(&self) -> String {
        self.key("learner", "weights")
    }
    /// Liveliness token of one service.
    pub fn alive(&self, service: &str) -> String {
        self.key("alive", service)
    }
    /// Every data key of this robot, for tests and monitors.
    pub fn all_topics(&self) -> Vec<String> {
        vec![
            self.goal(),
            self.result(),
            self.state(),
            self.frame(),
            self.truth(),
            self.observation(),
            self.command(),
            self.weights(),
        ]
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
