//! Setup I's part of the experiment: goals from a [`GoalMaker`] (the camera turned from a
//! chosen goal on), each scored step by step by a [`Scoring`].

use gannet_schema::{Goal, GoalResult, Header, World};

use crate::scene::GoalMaker;
use crate::score::{GoalRecord, Scoring};
use crate::task::{Indexed, Learnt, Part};
use crate::TaskError;

#[derive(Debug)]
pub struct ReachTask {
    pub maker: GoalMaker,
    /// From this goal (0-based) on, the camera is turned about its optical axis by
    /// `rotate_camera_deg`.
    pub rotate_camera_at: u32,
    pub rotate_camera_deg: f64,
}

impl Part for ReachTask {
    type Record = GoalRecord;
    type Scoring = Scoring;
    const STREAM: bool = false;

    fn goal(&mut self, index: u32) -> Result<(Goal, Scoring), TaskError> {
        let rot = if index >= self.rotate_camera_at {
            self.rotate_camera_deg.to_radians()
        } else {
            0.0
        };
        let g = self.maker.next(index, rot)?;
        let scoring = Scoring::new(g.clone(), self.maker.profile.camera.focal_px);
        Ok((g, scoring))
    }

    fn result(&self, rec: &GoalRecord) -> GoalResult {
        GoalResult {
            header: Header::now(0),
            index: rec.index,
            steps: rec.steps,
            errors_m: rec.errors_m.clone(),
            end: rec.end,
        }
    }
}

impl Indexed for GoalRecord {
    fn index(&self) -> u32 {
        self.index
    }
}

impl Learnt for GoalRecord {
    fn world(&self) -> World {
        self.learner_world
    }
    fn set_world(&mut self, w: World) {
        self.learner_world = w;
    }
}
