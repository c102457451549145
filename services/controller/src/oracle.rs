//! The oracle's policy (Setup I): the true kinematics and camera model on the measured
//! observation — the floor of what perception allows. It needs no weights.

use crate::policy::{reach_shape, Loaded, Policy, Shape};
use crate::reaching::{reaching_on, step_command};
use gannet_neural::Reach;
use gannet_schema::{Goal, JointCommand, Observation};
use gannet_sim::oracle::Oracle;
use gannet_sim::RobotModel;

#[derive(Debug, Clone)]
pub struct OraclePolicy {
    /// The reaching layout, for the shape of the weights it is sent (and ignores).
    pub reach: Reach,
    pub model: Box<RobotModel>,
    pub focal_px: f64,
}

impl Policy for OraclePolicy {
    fn acts_on(&self, o: &Observation) -> bool {
        o.settled
    }

    fn shape(&self) -> Shape {
        reach_shape(&self.reach)
    }

    fn waits(&self) -> bool {
        false
    }

    fn command(
        &mut self,
        goal: &Goal,
        o: &Observation,
        _weights: Option<&Loaded>,
        _present: bool,
    ) -> Option<JointCommand> {
        if !reaching_on(goal, o) {
            return None;
        }
        let scene = goal.scene.as_ref()?;
        let oracle = Oracle {
            model: (*self.model).clone(),
            focal_px: self.focal_px,
            camera_rotation_rad: scene.camera_rotation_rad,
            target_radius_m: scene.target.radius_m,
        };
        Some(step_command(
            o,
            oracle.command(&o.joints_rad, &o.xi, &goal.desired),
        ))
    }
}
