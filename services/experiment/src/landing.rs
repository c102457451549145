//! Setup II's goals and score: a disc of random radius somewhere below the camera, to be
//! landed on — the camera arriving at the disc's centre, at rest, at τd — and the distance and
//! speed between hand and object at τd, from the truth.

use nalgebra::{Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use gannet_schema::{
    Disc, EndReason, Goal, GoalResult, GroundTruth, Header, Landing, Observation, Scene,
};

use crate::task::{Indexed, Learnt, Part, Score};
use crate::TaskError;
use gannet_sim::{Profile, RobotModel};

use crate::scene::{random_start_pose, Rejection, Rejections, TRIES};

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
    /// Learning within goals: every this many frames of each of the first `learn_within`
    /// goals the learner retrains and the controller flies on from those weights (0: not).
    /// It goes out with each goal ([`gannet_schema::Landing::learn_every`]).
    pub learn_every: u32,
    pub learn_within: u32,
}

impl LandSpec {
    /// How goal `index` is learned within ([`gannet_schema::Landing::learn_every`]).
    pub fn learn_every(&self, index: u32) -> u32 {
        if index < self.learn_within {
            self.learn_every
        } else {
            0
        }
    }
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
            learn_every: 0,
            learn_within: 0,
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
    pub fn next(&mut self, index: u32) -> Result<Goal, TaskError> {
        let p = &self.profile;
        let (w, f) = (p.camera.width_px as f64, p.camera.focal_px);
        let s = &self.spec;
        let mut rejected = Rejections::default();
        for _ in 0..TRIES {
            let q = match random_start_pose(&self.model, p, &mut self.rng) {
                Ok(q) => q,
                Err(r) => {
                    rejected.add(r);
                    continue;
                }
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
                rejected.add(Rejection::Unreachable);
                continue;
            }
            let radius_m = self.rng.random_range(s.radius_m.0..=s.radius_m.1);
            let duration_s = f64::from(s.ticks) * p.camera.period_s;
            let landing = Landing {
                duration_s,
                learn_every: s.learn_every(index),
            };
            return Ok(Goal::landing(
                index,
                s.ticks,
                landing,
                Scene {
                    start_joints_rad: q,
                    target: Disc {
                        centre_in_world_m: [c.x, c.y, c.z],
                        radius_m,
                    },
                    camera_rotation_rad: 0.0,
                    noise_centroid_px: s.noise_centroid_px,
                    noise_area_frac: s.noise_area_frac,
                    noise_seed: self.rng.random(),
                },
            ));
        }
        Err(TaskError::NoScene {
            index,
            why: format!(
                "landing: {} (a start pose with the camera down, and a disc in view below \
                 it whose centre the camera reaches)",
                rejected.explain(TRIES, p)
            ),
        })
    }
}

/// Setup II's part of the experiment: goals from a [`LandMaker`], each scored at τd by a
/// [`LandScoring`].
#[derive(Debug)]
pub struct LandTask {
    pub maker: LandMaker,
}

impl Part for LandTask {
    type Record = LandRecord;
    type Scoring = LandScoring;
    const STREAM: bool = true;

    fn goal(&mut self, index: u32) -> Result<(Goal, LandScoring), TaskError> {
        let g = self.maker.next(index)?;
        Ok((g.clone(), LandScoring::new(g)))
    }

    /// The distance at τd as the one error, over the goal's ticks.
    fn result(&self, rec: &LandRecord) -> GoalResult {
        GoalResult {
            header: Header::now(0),
            index: rec.index,
            steps: self.maker.spec.ticks,
            errors_m: vec![rec.distance_at_tau_m],
            end: rec.end,
        }
    }
}

impl Indexed for LandRecord {
    fn index(&self) -> u32 {
        self.index
    }
}

/// Setup II's learner looks for no change of the world.
impl Learnt for LandRecord {}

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

/// The landing goal under way: the truth of every tick, and the end. The end observation and
/// its truth may arrive in either order (they come on different keys); the record is made
/// when both are in.
#[derive(Debug)]
pub struct LandScoring {
    pub goal: Goal,
    hands: Vec<(u32, [f64; 3])>,
    /// The step and reason of the observation that ended the goal.
    ended: Option<(u32, EndReason)>,
    done: bool,
}

impl LandScoring {
    pub fn new(goal: Goal) -> Self {
        Self {
            goal,
            hands: Vec::new(),
            ended: None,
            done: false,
        }
    }
}

impl Score<LandRecord> for LandScoring {
    fn on_truth(&mut self, t: GroundTruth) -> Option<LandRecord> {
        if t.goal == self.goal.index {
            self.hands.push((t.step, t.hand_in_world_m));
        }
        self.record()
    }

    fn on_observation(&mut self, o: Observation) -> Option<LandRecord> {
        if o.goal == self.goal.index && self.ended.is_none() {
            self.ended = self.goal.verdict(&o).map(|end| (o.step, end));
        }
        self.record()
    }
}

impl LandScoring {
    fn record(&mut self) -> Option<LandRecord> {
        if self.done {
            return None;
        }
        let (step, end) = self.ended?;
        let target = self.goal.scene.as_ref()?.target;
        let c = Point3::from(target.centre_in_world_m);
        let at = |step: u32| {
            self.hands
                .iter()
                .rev()
                .find(|(s, _)| *s == step)
                .map(|(_, h)| Point3::from(*h))
        };
        let now = at(step)?;
        let before = step.checked_sub(1).and_then(at).unwrap_or(now);
        self.done = true;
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

#[cfg(test)]
mod tests {
    use super::*;
    use gannet_schema::{Header, Xi, SCHEMA_VERSION};

    fn goal() -> Goal {
        Goal::landing(
            3,
            2,
            Landing {
                duration_s: 0.08,
                learn_every: 0,
            },
            Scene {
                start_joints_rad: vec![],
                target: Disc {
                    centre_in_world_m: [0.5, 0.0, 0.1],
                    radius_m: 0.02,
                },
                camera_rotation_rad: 0.0,
                noise_centroid_px: 0.0,
                noise_area_frac: 0.0,
                noise_seed: 0,
            },
        )
    }

    fn truth(step: u32, z: f64) -> GroundTruth {
        GroundTruth {
            header: Header {
                version: SCHEMA_VERSION,
                seq: 0,
                stamp_ns: 0,
            },
            goal: 3,
            step,
            sim_time_s: 0.04 * f64::from(step),
            hand_in_world_m: [0.5, 0.0, z],
            target: goal().scene.unwrap().target,
            camera_tilt_rad: 0.0,
        }
    }

    fn obs(step: u32) -> Observation {
        Observation {
            header: Header::now(0),
            goal: 3,
            step,
            frame: step,
            settled: false,
            sim_time_s: 0.04 * f64::from(step),
            joints_rad: vec![],
            visible: false,
            touches_border: false,
            xi: Xi {
                x_px: 0.0,
                y_px: 0.0,
                area_px: 0.0,
            },
            velocities_rad_s: vec![],
            accelerations_rad_s2: vec![],
            edge: None,
            land_at_s: None,
            learn_every: 0,
        }
    }

    #[test]
    fn the_score_at_tau_d_does_not_depend_on_arrival_order() {
        let mut a = LandScoring::new(goal());
        assert_eq!(a.on_truth(truth(1, 0.104)), None);
        assert_eq!(a.on_observation(obs(1)), None, "not yet τd");
        assert_eq!(a.on_truth(truth(2, 0.101)), None);
        let ra = a.on_observation(obs(2)).unwrap();
        // The end observation first, its truth after.
        let mut b = LandScoring::new(goal());
        b.on_truth(truth(1, 0.104));
        assert_eq!(b.on_observation(obs(2)), None);
        let rb = b.on_truth(truth(2, 0.101)).unwrap();
        assert_eq!(ra, rb);
        assert!((ra.distance_at_tau_m - 0.001).abs() < 1e-12);
        assert!((ra.speed_at_tau_m_per_tick - 0.003).abs() < 1e-12);
        assert_eq!(ra.end, EndReason::Time);
        assert_eq!(b.on_truth(truth(2, 0.0)), None, "one record a goal");
    }
}
