//! Scoring: joins each settled observation with the ground truth of the same step, records
//! the true distance between hand and grasp point, and decides when a goal ends.

use std::collections::BTreeMap;

use nalgebra::Point3;
use serde::{Deserialize, Serialize};

use gannet_schema::{EndReason, Goal, GroundTruth, Observation, World};
use gannet_sim::oracle::grasp_point;

/// How one goal went.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GoalRecord {
    pub index: u32,
    /// Distance between hand and grasp point after each step, metres, first step first.
    pub errors_m: Vec<f64>,
    pub steps: u32,
    pub end: EndReason,
    /// Distance at the start of the goal.
    pub start_error_m: f64,
    pub camera_rotation_deg: f64,
    /// Camera frames of the goal, the settled ones and those grabbed during its moves.
    #[serde(default)]
    pub frames: u32,
    /// The largest angle between the optical axis and straight down in the goal's frames,
    /// degrees.
    #[serde(default)]
    pub max_tilt_deg: f64,
    /// What the learner's change detection had found when the goal ended, as its newest
    /// weights said.
    #[serde(default)]
    pub learner_world: World,
}

impl GoalRecord {
    /// Error after step `n` (1-based); a goal that ended earlier rests where it ended.
    pub fn error_after(&self, n: usize) -> f64 {
        match self.errors_m.get(n.saturating_sub(1)) {
            Some(&e) => e,
            None => self.errors_m.last().copied().unwrap_or(self.start_error_m),
        }
    }

    /// First step after which the error is below `tol_m`, if any.
    pub fn steps_to(&self, tol_m: f64) -> Option<usize> {
        self.errors_m.iter().position(|&e| e < tol_m).map(|i| i + 1)
    }
}

/// The goal under way.
#[derive(Debug)]
pub struct Scoring {
    pub goal: Goal,
    grasp: Point3<f64>,
    obs: BTreeMap<u32, Observation>,
    truth: BTreeMap<u32, GroundTruth>,
    next_step: u32,
    errors: Vec<f64>,
    start_error: f64,
    max_tilt_rad: f64,
}

impl Scoring {
    pub fn new(goal: Goal, focal_px: f64) -> Self {
        let grasp = goal
            .scene
            .as_ref()
            .map(|s| grasp_point(&s.target, focal_px, goal.desired.area_px))
            .unwrap_or_else(Point3::origin);
        Self {
            goal,
            grasp,
            obs: BTreeMap::new(),
            truth: BTreeMap::new(),
            next_step: 0,
            errors: Vec::new(),
            start_error: f64::NAN,
            max_tilt_rad: 0.0,
        }
    }
}

impl crate::task::Score<GoalRecord> for Scoring {
    fn on_observation(&mut self, o: Observation) -> Option<GoalRecord> {
        if o.goal == self.goal.index && o.settled {
            self.obs.insert(o.step, o);
        }
        self.advance()
    }

    fn on_truth(&mut self, t: GroundTruth) -> Option<GoalRecord> {
        if t.goal == self.goal.index {
            self.truth.insert(t.step, t);
        }
        self.advance()
    }
}

impl Scoring {
    fn advance(&mut self) -> Option<GoalRecord> {
        while let (Some(o), Some(t)) = (
            self.obs.get(&self.next_step),
            self.truth.get(&self.next_step),
        ) {
            let hand = Point3::from(t.hand_in_world_m);
            let e = (hand - self.grasp).norm();
            self.max_tilt_rad = self.max_tilt_rad.max(t.camera_tilt_rad);
            if self.next_step == 0 {
                self.start_error = e;
            } else {
                self.errors.push(e);
            }
            if let Some(end) = self.goal.verdict(o) {
                let rot = self
                    .goal
                    .scene
                    .as_ref()
                    .map_or(0.0, |s| s.camera_rotation_rad);
                return Some(GoalRecord {
                    index: self.goal.index,
                    errors_m: std::mem::take(&mut self.errors),
                    steps: self.next_step,
                    end,
                    start_error_m: self.start_error,
                    camera_rotation_deg: rot.to_degrees(),
                    frames: o.frame + 1,
                    max_tilt_deg: self.max_tilt_rad.to_degrees(),
                    learner_world: World::default(),
                });
            }
            self.next_step += 1;
        }
        None
    }
}
