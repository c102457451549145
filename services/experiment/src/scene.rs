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

/// Why one try at a goal's scene was turned down.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Rejection {
    /// The wrist cannot hold the camera's axis straight down at the drawn hand joints.
    Tilt,
    /// Holding the axis down needs a joint beyond its limit.
    JointLimit,
    /// The camera is below `start.height_min_m` above the table.
    TooLow,
    /// The camera is above `start.height_max_m` above the table.
    TooHigh,
    /// The drawn image point does not look down onto the table.
    OutOfView,
    /// The grasp point above the target cannot be reached with the camera down.
    Unreachable,
}

impl Rejection {
    pub const ALL: [Rejection; 6] = [
        Rejection::Tilt,
        Rejection::JointLimit,
        Rejection::TooLow,
        Rejection::TooHigh,
        Rejection::OutOfView,
        Rejection::Unreachable,
    ];

    /// A short name, for tables.
    pub fn name(self) -> &'static str {
        match self {
            Rejection::Tilt => "camera cannot look down",
            Rejection::JointLimit => "a joint beyond its limit",
            Rejection::TooLow => "camera below height_min_m",
            Rejection::TooHigh => "camera above height_max_m",
            Rejection::OutOfView => "table not in view",
            Rejection::Unreachable => "grasp point unreachable",
        }
    }

    /// What to change in the profile when this cause turns most tries down.
    pub fn advice(self, p: &Profile) -> String {
        let s = &p.start;
        match self {
            Rejection::Tilt => format!(
                "the wrist joints {:?} cannot turn the camera's axis straight down in the start \
                 box: check camera_link and [camera] mount_rpy_rad (the optical axis is the \
                 mount's +z), start.wrist_seed_rad, and that the box [start] hand_min_rad..\
                 hand_max_rad holds poses where the flange can point down",
                p.wrist_joints
            ),
            Rejection::JointLimit => "holding the camera down needs a joint beyond its URDF \
                 limit: move [start] hand_min_rad..hand_max_rad, or start.wrist_seed_rad, \
                 towards the middle of the joints' ranges"
                .to_string(),
            Rejection::TooLow => format!(
                "the camera starts less than height_min_m = {} m above the table \
                 (table_z_m = {} m in the URDF's world frame): lower table_z_m, or move \
                 [start] hand_min_rad..hand_max_rad to where the arm holds the camera higher",
                s.height_min_m, p.table_z_m
            ),
            Rejection::TooHigh => format!(
                "the camera starts more than height_max_m = {} m above the table \
                 (table_z_m = {} m in the URDF's world frame): raise table_z_m, or move \
                 [start] hand_min_rad..hand_max_rad to where the arm holds the camera lower",
                s.height_max_m, p.table_z_m
            ),
            Rejection::OutOfView => "the camera does not look down at the table: check \
                 [camera] mount_rpy_rad (the optical axis is the mount's +z)"
                .to_string(),
            Rejection::Unreachable => format!(
                "the arm cannot bring the camera down to the grasp height above targets in \
                 view with its axis down: lower the table (table_z_m = {} m) if the arm \
                 cannot reach down to it, raise it if the arm must fold too far, or narrow \
                 [start] hand_min_rad..hand_max_rad",
                p.table_z_m
            ),
        }
    }
}

/// Tries turned down, counted by cause.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Rejections([u32; 6]);

impl Rejections {
    pub fn add(&mut self, r: Rejection) {
        self.0[r as usize] += 1;
    }

    pub fn count(&self, r: Rejection) -> u32 {
        self.0[r as usize]
    }

    pub fn total(&self) -> u32 {
        self.0.iter().sum()
    }

    /// The cause that turned down the most tries, if any was.
    pub fn most(&self) -> Option<Rejection> {
        Rejection::ALL
            .into_iter()
            .filter(|&r| self.count(r) > 0)
            .max_by_key(|&r| (self.count(r), std::cmp::Reverse(r)))
    }

    /// "3 camera below height_min_m, 1 table not in view", the causes seen, most first.
    pub fn summary(&self) -> String {
        let mut seen: Vec<_> = Rejection::ALL
            .into_iter()
            .filter(|&r| self.count(r) > 0)
            .collect();
        seen.sort_by_key(|&r| std::cmp::Reverse(self.count(r)));
        seen.iter()
            .map(|&r| format!("{} {}", self.count(r), r.name()))
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// Why no scene was found in `tries`, and what to change.
    pub fn explain(&self, tries: u32, p: &Profile) -> String {
        match self.most() {
            Some(r) => format!(
                "no start pose found in {tries} tries ({}); most often {}",
                self.summary(),
                r.advice(p)
            ),
            None => format!("no start pose found in {tries} tries"),
        }
    }
}

/// Tries at a goal's scene before giving up.
pub const TRIES: u32 = 10_000;

/// A seeded random pose with the hand joints in the profile's start box and the camera
/// looking straight down, or why there is none at the drawn hand joints.
pub fn random_start_pose(
    model: &RobotModel,
    p: &Profile,
    rng: &mut ChaCha8Rng,
) -> Result<Vec<f64>, Rejection> {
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
    if moved {
        Err(Rejection::JointLimit)
    } else if tilt > 1e-6 {
        Err(Rejection::Tilt)
    } else {
        Ok(q)
    }
}

/// One goal's scene as drawn, with what the robot check reports of it.
#[derive(Debug, Clone)]
pub struct Drawn {
    pub scene: Scene,
    /// The camera's height above the table at the start.
    pub height_m: f64,
    /// From the camera's start to the grasp point.
    pub grasp_distance_m: f64,
    /// The joints at the grasp point.
    pub grasp_joints_rad: Vec<f64>,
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
        let mut rejected = Rejections::default();
        for _ in 0..TRIES {
            match self.draw(camera_rotation_rad) {
                Ok(d) => {
                    return Ok(Goal {
                        header: Header::now(0),
                        index,
                        desired: self.desired(),
                        tolerance: self.spec.tolerance,
                        max_steps: self.spec.max_steps,
                        scene: Some(d.scene),
                        landing: None,
                    })
                }
                Err(r) => rejected.add(r),
            }
        }
        Err(TaskError::NoScene {
            index,
            why: rejected.explain(TRIES, &self.profile),
        })
    }

    /// One try at a goal's scene: a start pose, a target in view and its grasp point.
    pub fn draw(&mut self, camera_rotation_rad: f64) -> Result<Drawn, Rejection> {
        let p = &self.profile;
        let (w, h, f) = (
            p.camera.width_px as f64,
            p.camera.height_px as f64,
            p.camera.focal_px,
        );
        let desired = self.desired();
        let q = random_start_pose(&self.model, p, &mut self.rng)?;
        let cam = self.model.world_from_camera(&q, camera_rotation_rad);
        let height = cam.translation.vector.z - p.table_z_m;
        if height < p.start.height_min_m {
            return Err(Rejection::TooLow);
        }
        if height > p.start.height_max_m {
            return Err(Rejection::TooHigh);
        }
        // A point in view: an image point near the centre, cast onto the table.
        let k = self.spec.view_fraction;
        let u = self.rng.random_range(-k..=k) * w / 2.0;
        let v = self.rng.random_range(-k..=k) * h / 2.0;
        let dir = cam.rotation * Vector3::new(u / f, v / f, 1.0);
        if dir.z >= -1e-6 {
            return Err(Rejection::OutOfView);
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
            return Err(Rejection::Unreachable);
        }
        let grasp_distance_m = (grasp - Point3::from(cam.translation.vector)).norm();
        Ok(Drawn {
            scene: Scene {
                start_joints_rad: q,
                target,
                camera_rotation_rad,
                noise_centroid_px: self.spec.noise_centroid_px,
                noise_area_frac: self.spec.noise_area_frac,
                noise_seed: self.rng.random(),
            },
            height_m: height,
            grasp_distance_m,
            grasp_joints_rad: qg,
        })
    }
}
