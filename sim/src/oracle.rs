//! The oracle controller: the true kinematics and camera model applied to the *measured*
//! observation. Its error is the floor that perception allows, reported beside the learner's.

use nalgebra::Point3;

use gannet_schema::{Disc, Xi};

use crate::robot::RobotModel;

/// What the oracle knows that the learner does not.
#[derive(Debug, Clone)]
pub struct Oracle {
    pub model: RobotModel,
    pub focal_px: f64,
    pub camera_rotation_rad: f64,
    pub target_radius_m: f64,
}

impl Oracle {
    /// Distance from the camera at which the disc shows `area_px`.
    pub fn depth_for_area(&self, area_px: f64) -> f64 {
        self.focal_px * self.target_radius_m * (std::f64::consts::PI / area_px.max(1e-9)).sqrt()
    }

    /// Where the measured observation puts the target, in the world.
    pub fn locate(&self, joints: &[f64], xi: &Xi) -> Point3<f64> {
        let d = self.depth_for_area(xi.area_px);
        let cam = self
            .model
            .world_from_camera(joints, self.camera_rotation_rad);
        let p = Point3::new(xi.x_px * d / self.focal_px, xi.y_px * d / self.focal_px, d);
        cam * p
    }

    /// Hand-joint rotation that brings the observation to `desired`.
    pub fn command(&self, joints: &[f64], xi: &Xi, desired: &Xi) -> Vec<f64> {
        let target = self.locate(joints, xi);
        let h = self.depth_for_area(desired.area_px);
        // Where the camera must be so the target shows at `desired` (straight down).
        let off = Point3::new(
            desired.x_px * h / self.focal_px,
            desired.y_px * h / self.focal_px,
            h,
        );
        let cam = self
            .model
            .world_from_camera(joints, self.camera_rotation_rad);
        let off_world = cam.rotation * off.coords;
        let want = target - off_world;
        let (q, _) = self.model.inverse_kinematics(joints, &want);
        self.model.hand.iter().map(|&i| q[i] - joints[i]).collect()
    }
}

/// The grasp point for a disc and a desired area: straight above its centre at the height
/// where it shows that area.
pub fn grasp_point(disc: &Disc, focal_px: f64, desired_area_px: f64) -> Point3<f64> {
    let h = focal_px * disc.radius_m * (std::f64::consts::PI / desired_area_px).sqrt();
    let c = disc.centre_in_world_m;
    Point3::new(c[0], c[1], c[2] + h)
}
