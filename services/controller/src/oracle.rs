//! The oracle's policy (Setup I): the true kinematics and camera model on the measured
//! observation — the floor of what perception allows. It needs no weights.

use crate::servo::Servo;
use gannet_neural::Reach;
use gannet_schema::{Goal, Observation};
use gannet_sim::oracle::Oracle;
use gannet_sim::RobotModel;

#[derive(Debug, Clone)]
pub struct OraclePolicy {
    /// The reaching layout, for the shape of the weights it is sent (and ignores).
    pub reach: Reach,
    pub model: Box<RobotModel>,
    pub focal_px: f64,
}

impl Servo for OraclePolicy {
    fn reach(&self) -> &Reach {
        &self.reach
    }

    fn hand_step(&mut self, goal: &Goal, o: &Observation) -> Option<Vec<f64>> {
        let scene = goal.scene.as_ref()?;
        let oracle = Oracle {
            model: (*self.model).clone(),
            focal_px: self.focal_px,
            camera_rotation_rad: scene.camera_rotation_rad,
            target_radius_m: scene.target.radius_m,
        };
        Some(oracle.command(&o.joints_rad, &o.xi, &goal.desired))
    }
}
