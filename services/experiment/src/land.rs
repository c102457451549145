//! Setup II's goals and score: a disc of random radius somewhere below the camera, to be
//! landed on — the camera arriving at the disc's centre, at rest, at τd — and the distance and
//! speed between hand and object at τd, from the truth.

use nalgebra::{Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use gannet_schema::{
    Disc, EndReason, Goal, GroundTruth, Header, Landing, Observation, Scene, Tolerance, Xi,
};
use gannet_sim::{Profile, RobotModel};

use crate::scene::random_start_pose;

/// What a landing run asks of every goal.
#[derive(Debug, Clone)]
pub struct LandSpec {
    /// Disc radii are drawn uniformly from this range, metres.
    pub radius_m: (f64, f64),
    /// The camera starts this high above the disc, metres.
    pub height_m: (f64, f64),
    /// Control periods from the first frame to contact (τd − t[0]).
    pub ticks: u32,
    /// The disc's centre is placed within this fraction of the half-image around the centre.
    pub view_fraction: f64,
    pub noise_centroid_px: f64,
    pub noise_area_frac: f64,
}

impl Default for LandSpec {
    fn default() -> Self {
        Self {
            radius_m: (0.01, 0.05),
            height_m: (0.15, 0.3),
            ticks: 50,
            view_fraction: 0.3,
            noise_centroid_px: 0.0,
            noise_area_frac: 0.0,
        }
    }
}

/// Makes the landing goals of one run.
#[derive(Debug)]
pub struct LandMaker {
    pub model: RobotModel,
    pub profile: Profile,
    pub spec: LandSpec,
    rng: ChaCha8Rng,
}

impl LandMaker {
    pub fn new(model: RobotModel, profile: Profile, spec: LandSpec, seed: u64) -> Self {
        Self {
            model,
            profile,
            spec,
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x1a_4d),
        }
    }

    /// The next goal: a start pose with the camera down, and a disc in view below it whose
    /// centre the camera can reach with its axis still down.
    pub fn next(&mut self, index: u32) -> Result<Goal, String> {
        let p = &self.profile;
        let (w, f) = (p.camera.width_px as f64, p.camera.focal_px);
        let s = &self.spec;
        for _ in 0..10_000 {
            let Some(q) = random_start_pose(&self.model, p, &mut self.rng) else {
                continue;
            };
            let cam = self.model.world_from_camera(&q, 0.0);
            let height = self.rng.random_range(s.height_m.0..=s.height_m.1);
            let k = s.view_fraction;
            let (u, v) = (
                self.rng.random_range(-k..=k) * w / 2.0,
                self.rng.random_range(-k..=k) * w / 2.0,
            );
            let c = Point3::from(cam.translation.vector)
                + cam.rotation * Vector3::new(u / f * height, v / f * height, height);
            let (ql, err) = self.model.inverse_kinematics(&q, &c);
            if err > 1e-5 || self.model.tilt(&ql) > 1e-6 {
                continue;
            }
            let radius_m = self.rng.random_range(s.radius_m.0..=s.radius_m.1);
            let duration_s = f64::from(s.ticks) * p.camera.period_s;
            return Ok(Goal {
                header: Header::now(0),
                index,
                desired: Xi {
                    x_px: 0.0,
                    y_px: 0.0,
                    area_px: 0.0,
                },
                tolerance: Tolerance {
                    centroid_px: 0.0,
                    area_frac: 0.0,
                },
                max_steps: s.ticks,
                scene: Some(Scene {
                    start_joints_rad: q,
                    target: Disc {
                        centre_in_world_m: [c.x, c.y, c.z],
                        radius_m,
                    },
                    camera_rotation_rad: 0.0,
                    noise_centroid_px: s.noise_centroid_px,
                    noise_area_frac: s.noise_area_frac,
                    noise_seed: self.rng.random(),
                }),
                landing: Some(Landing { duration_s }),
            });
        }
        Err(format!(
            "no landing goal found for goal {index} in 10000 tries"
        ))
    }
}

/// One landing goal's result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LandRecord {
    pub index: u32,
    /// Hand (camera) to the disc's centre at τd, metres.
    pub distance_at_tau_m: f64,
    /// Hand minus disc centre at τd, world frame (z up), metres.
    pub offset_at_tau_m: [f64; 3],
    /// How far the hand moved over the last tick before τd, metres.
    pub speed_at_tau_m_per_tick: f64,
    pub radius_m: f64,
    pub end: EndReason,
}

/// The landing goal under way: the truth of every tick, and the end.
#[derive(Debug)]
pub struct LandScoring {
    pub goal: Goal,
    hands: Vec<(u32, [f64; 3])>,
}

impl LandScoring {
    pub fn new(goal: Goal) -> Self {
        Self {
            goal,
            hands: Vec::new(),
        }
    }

    pub fn on_truth(&mut self, t: &GroundTruth) {
        if t.goal == self.goal.index {
            self.hands.push((t.step, t.hand_in_world_m));
        }
    }

    /// The record, once `o` ends the goal (its truth must have come first, as the plant
    /// publishes it).
    pub fn on_observation(&mut self, o: &Observation) -> Option<LandRecord> {
        if o.goal != self.goal.index {
            return None;
        }
        let end = self.goal.verdict(o)?;
        let target = self.goal.scene.as_ref()?.target;
        let c = Point3::from(target.centre_in_world_m);
        let at = |step: u32| {
            self.hands
                .iter()
                .rev()
                .find(|(s, _)| *s == step)
                .map(|(_, h)| Point3::from(*h))
        };
        let now = at(o.step)?;
        let before = o.step.checked_sub(1).and_then(at).unwrap_or(now);
        Some(LandRecord {
            index: self.goal.index,
            distance_at_tau_m: (now - c).norm(),
            offset_at_tau_m: (now - c).into(),
            speed_at_tau_m_per_tick: (now - before).norm(),
            radius_m: target.radius_m,
            end,
        })
    }
}
