//! Goals: a seeded random start pose the arm can hold with the camera looking down, and a
//! target disc on the table somewhere in the camera's view whose grasp point the arm reaches.

use crate::TaskError;
use nalgebra::{Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use gannet_schema::{Disc, Goal, Header, Scene, Tolerance, Xi};
use gannet_sim::oracle::grasp_point;
use gannet_sim::{Profile, RobotModel};

/// What the experiment asks of every goal.
#[derive(Debug, Clone)]
pub struct GoalSpec {
    pub target_radius_m: f64,
    /// Camera height above the disc at which ξA = ξd,A.
    pub grasp_height_m: f64,
    pub tolerance: Tolerance,
    pub max_steps: u32,
    /// Targets are placed within this fraction of the half-image around the centre.
    pub view_fraction: f64,
    pub noise_centroid_px: f64,
    pub noise_area_frac: f64,
}

impl Default for GoalSpec {
    fn default() -> Self {
        Self {
            target_radius_m: 0.02,
            grasp_height_m: 0.15,
            tolerance: Tolerance {
                centroid_px: 0.25,
                area_frac: 0.0025,
            },
            max_steps: 5,
            view_fraction: 0.6,
            noise_centroid_px: 0.0,
            noise_area_frac: 0.0,
        }
    }
}

/// A seeded random pose with the hand joints in the profile's start box and the camera
/// looking straight down, or `None` when the wrist cannot hold the camera down there.
pub fn random_start_pose(
    model: &RobotModel,
    p: &Profile,
    rng: &mut ChaCha8Rng,
) -> Option<Vec<f64>> {
    let mut seed = vec![0.0; model.chain.dof()];
    for (&wj, &s) in model.wrist.iter().zip(&p.start.wrist_seed_rad) {
        seed[wj] = s;
    }
    let hand: Vec<f64> = (0..3)
        .map(|i| rng.random_range(p.start.hand_min_rad[i]..=p.start.hand_max_rad[i]))
        .collect();
    let (q, tilt) = model.pose_with_hand(&seed, &hand);
    let moved = model
        .hand
        .iter()
        .zip(&hand)
        .any(|(&i, &v)| (q[i] - v).abs() > 1e-9);
    (tilt <= 1e-6 && !moved).then_some(q)
}

/// Makes the goals of one run.
#[derive(Debug)]
pub struct GoalMaker {
    pub model: RobotModel,
    pub profile: Profile,
    pub spec: GoalSpec,
    rng: ChaCha8Rng,
}

impl GoalMaker {
    pub fn new(model: RobotModel, profile: Profile, spec: GoalSpec, seed: u64) -> Self {
        Self {
            model,
            profile,
            spec,
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x6e_7e_a1),
        }
    }

    /// ξd: centred, at the area the disc shows from the grasp height.
    pub fn desired(&self) -> Xi {
        let f = self.profile.camera.focal_px;
        let r = self.spec.target_radius_m;
        Xi {
            x_px: 0.0,
            y_px: 0.0,
            area_px: std::f64::consts::PI * (r * f / self.spec.grasp_height_m).powi(2),
        }
    }

    /// The next goal; `camera_rotation_rad` is the mount's rotation for it.
    pub fn next(&mut self, index: u32, camera_rotation_rad: f64) -> Result<Goal, TaskError> {
        let p = &self.profile;
        let (w, h, f) = (
            p.camera.width_px as f64,
            p.camera.height_px as f64,
            p.camera.focal_px,
        );
        let desired = self.desired();
        for _ in 0..10_000 {
            let Some(q) = random_start_pose(&self.model, p, &mut self.rng) else {
                continue;
            };
            let cam = self.model.world_from_camera(&q, camera_rotation_rad);
            let height = cam.translation.vector.z - p.table_z_m;
            if height < p.start.height_min_m || height > p.start.height_max_m {
                continue;
            }
            // A point in view: an image point near the centre, cast onto the table.
            let k = self.spec.view_fraction;
            let u = self.rng.random_range(-k..=k) * w / 2.0;
            let v = self.rng.random_range(-k..=k) * h / 2.0;
            let dir = cam.rotation * Vector3::new(u / f, v / f, 1.0);
            if dir.z >= -1e-6 {
                continue;
            }
            let s = (p.table_z_m - cam.translation.vector.z) / dir.z;
            let c = Point3::from(cam.translation.vector) + dir * s;
            let target = Disc {
                centre_in_world_m: [c.x, c.y, p.table_z_m],
                radius_m: self.spec.target_radius_m,
            };
            // The grasp point must be reachable with the camera down.
            let grasp = grasp_point(&target, f, desired.area_px);
            let (qg, err) = self.model.inverse_kinematics(&q, &grasp);
            if err > 1e-5 || self.model.tilt(&qg) > 1e-6 {
                continue;
            }
            return Ok(Goal {
                header: Header::now(0),
                index,
                desired,
                tolerance: self.spec.tolerance,
                max_steps: self.spec.max_steps,
                scene: Some(Scene {
                    start_joints_rad: q,
                    target,
                    camera_rotation_rad,
                    noise_centroid_px: self.spec.noise_centroid_px,
                    noise_area_frac: self.spec.noise_area_frac,
                    noise_seed: self.rng.random(),
                }),
                landing: None,
            });
        }
        Err(TaskError::NoScene {
            index,
            why: format!(
                "no start pose in the profile's start box puts the camera between {} and {} m above the table with a reachable target; check [start] of the robot profile",
                p.start.height_min_m, p.start.height_max_m
            ),
        })
    }
}
