//! The whole simulated plant: arm, joint dynamics, wrist lock, camera, target and noise.
//!
//! Step mode: [`Simulator::execute_delta`] moves the hand joints by a commanded amount and runs
//! until every joint has settled, grabbing a frame every camera period on the way and a last,
//! settled one at the end.

use nalgebra::Point3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use gannet_schema::{Disc, Scene};

use crate::camera::{Camera, RenderNoise};
use crate::dynamics::{JointGains, JointState, Limits, SUBSTEP_S};
use crate::error::SimError;
use crate::profile::Profile;
use crate::robot::RobotModel;

/// One grabbed image and what was true when it was grabbed.
#[derive(Debug, Clone)]
pub struct Frame {
    pub time_s: f64,
    pub settled: bool,
    pub joints_rad: Vec<f64>,
    pub velocities_rad_s: Vec<f64>,
    pub accelerations_rad_s2: Vec<f64>,
    pub bits: Vec<u8>,
    pub hand_in_world_m: [f64; 3],
    pub tilt_rad: f64,
}

/// Above this share of its velocity limit asked of a wrist joint, a move of the hand is slowed
/// so the wrist can follow; below it, the wrist's own limit leaves a tilt too small to see.
pub const PACE_ABOVE: f64 = 1.001;

/// The wrist speed the orientation lock asked for, in units of a wrist joint's velocity limit.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct WristDemand {
    /// Asked for over allowed: above 1, the wrist could not follow at the hand's speed.
    pub ratio: f64,
    /// The joint (index in the chain) that asked the most.
    pub joint: usize,
}

/// When a move counts as finished.
#[derive(Debug, Clone, Copy)]
pub struct Settle {
    pub position_rad: f64,
    pub velocity_rad_s: f64,
    /// A move is cut off after this long.
    pub max_move_s: f64,
}

impl Default for Settle {
    fn default() -> Self {
        Self {
            position_rad: 5e-5,
            velocity_rad_s: 5e-4,
            max_move_s: 6.0,
        }
    }
}

#[derive(Debug)]
struct Active {
    target: Disc,
    rotation_rad: f64,
    noise_centroid_px: f64,
    noise_area_frac: f64,
    rng: ChaCha8Rng,
}

/// Everything of a [`Simulator`] that changes as it runs: the arm, its references, the
/// clock and the scene with its noise generator's place. Restored into a simulator of the same
/// arm and profile, it goes on exactly as the one it was taken from would have.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SimState {
    joints: Vec<JointState>,
    setpoint: Vec<f64>,
    reference: Vec<(f64, f64)>,
    lock: Vec<f64>,
    time_s: f64,
    scene: Option<SceneState>,
}

#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
struct SceneState {
    target: Disc,
    rotation_rad: f64,
    noise_centroid_px: f64,
    noise_area_frac: f64,
    rng_seed: [u8; 32],
    rng_stream: u64,
    rng_word_pos: u128,
}

#[derive(Debug)]
pub struct Simulator {
    pub model: RobotModel,
    pub camera: Camera,
    pub gains: JointGains,
    pub period_s: f64,
    pub settle: Settle,
    /// Step mode slows the hand where the wrist could not follow it (on unless a check turns
    /// it off to see what the wrist would be asked for).
    pub pace_wrist: bool,
    limits: Vec<Limits>,
    joints: Vec<JointState>,
    setpoint: Vec<f64>,
    /// Stream mode's reference trajectory per joint: (position, velocity).
    reference: Vec<(f64, f64)>,
    lock: Vec<f64>,
    time_s: f64,
    scene: Option<Active>,
    /// See [`Simulator::take_wrist_demand`], and the lock of the substep before.
    peak_demand: WristDemand,
    lock_before: Vec<f64>,
}

impl Simulator {
    pub fn new(model: RobotModel, profile: &Profile) -> Self {
        let camera = Camera::new(
            profile.camera.width_px,
            profile.camera.height_px,
            profile.camera.focal_px,
        );
        let limits = model
            .chain
            .joints
            .iter()
            .map(|j| Limits {
                lower: j.lower,
                upper: j.upper,
                velocity: j.velocity_limit,
            })
            .collect();
        let n = model.chain.dof();
        Self {
            model,
            camera,
            gains: profile.gains,
            period_s: profile.camera.period_s,
            settle: Settle::default(),
            pace_wrist: true,
            limits,
            joints: vec![JointState::default(); n],
            setpoint: vec![0.0; n],
            reference: vec![(0.0, 0.0); n],
            lock: vec![0.0; n],
            time_s: 0.0,
            scene: None,
            peak_demand: WristDemand::default(),
            lock_before: vec![0.0; n],
        }
    }

    /// What changes as the simulator runs, to be restored with [`Simulator::restore`].
    pub fn snapshot(&self) -> SimState {
        SimState {
            joints: self.joints.clone(),
            setpoint: self.setpoint.clone(),
            reference: self.reference.clone(),
            lock: self.lock.clone(),
            time_s: self.time_s,
            scene: self.scene.as_ref().map(|s| SceneState {
                target: s.target,
                rotation_rad: s.rotation_rad,
                noise_centroid_px: s.noise_centroid_px,
                noise_area_frac: s.noise_area_frac,
                rng_seed: s.rng.get_seed(),
                rng_stream: s.rng.get_stream(),
                rng_word_pos: s.rng.get_word_pos(),
            }),
        }
    }

    /// Puts the simulator where `s` was taken; refused when `s` is of an arm with another
    /// number of joints.
    pub fn restore(&mut self, s: &SimState) -> Result<(), SimError> {
        let n = self.model.chain.dof();
        let lens = [
            s.joints.len(),
            s.setpoint.len(),
            s.reference.len(),
            s.lock.len(),
        ];
        if lens.iter().any(|&l| l != n) {
            return Err(SimError::Scene(format!(
                "a saved state of {lens:?} joint values, the arm has {n} joints"
            )));
        }
        self.joints = s.joints.clone();
        self.setpoint = s.setpoint.clone();
        self.reference = s.reference.clone();
        self.lock = s.lock.clone();
        self.lock_before = self.joints.iter().map(|j| j.q).collect();
        self.time_s = s.time_s;
        self.scene = s.scene.as_ref().map(|a| {
            let mut rng = ChaCha8Rng::from_seed(a.rng_seed);
            rng.set_stream(a.rng_stream);
            rng.set_word_pos(a.rng_word_pos);
            Active {
                target: a.target,
                rotation_rad: a.rotation_rad,
                noise_centroid_px: a.noise_centroid_px,
                noise_area_frac: a.noise_area_frac,
                rng,
            }
        });
        Ok(())
    }

    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    pub fn joints(&self) -> Vec<f64> {
        self.joints.iter().map(|j| j.q).collect()
    }

    /// Places the arm at the scene's start pose, at rest, and the target on the table.
    pub fn reset(&mut self, scene: &Scene) -> Result<(), SimError> {
        let n = self.model.chain.dof();
        if scene.start_joints_rad.len() != n {
            return Err(SimError::Scene(format!(
                "start_joints_rad has {} values, the arm has {n} joints",
                scene.start_joints_rad.len()
            )));
        }
        let mut q = scene.start_joints_rad.clone();
        self.model.chain.clamp(&mut q);
        self.joints = q.iter().map(|&v| JointState::at(v)).collect();
        self.setpoint = q.clone();
        self.reference = q.iter().map(|&v| (v, 0.0)).collect();
        self.lock_before = q.clone();
        self.lock = q;
        self.scene = Some(Active {
            target: scene.target,
            rotation_rad: scene.camera_rotation_rad,
            noise_centroid_px: scene.noise_centroid_px,
            noise_area_frac: scene.noise_area_frac,
            rng: ChaCha8Rng::seed_from_u64(scene.noise_seed),
        });
        Ok(())
    }

    /// The camera's optical centre in the world.
    pub fn hand_in_world(&self) -> Point3<f64> {
        let rot = self.scene.as_ref().map_or(0.0, |s| s.rotation_rad);
        Point3::from(
            self.model
                .world_from_camera(&self.joints(), rot)
                .translation
                .vector,
        )
    }

    pub fn target(&self) -> Option<Disc> {
        self.scene.as_ref().map(|s| s.target)
    }

    /// Grabs a frame now.
    pub fn grab(&mut self, settled: bool) -> Frame {
        let q = self.joints();
        let hand = self.hand_in_world();
        let tilt_rad = self.model.tilt(&q);
        let bits = match self.scene.as_mut() {
            Some(s) => {
                let noise = if s.noise_centroid_px > 0.0 || s.noise_area_frac > 0.0 {
                    let mut g = || -> f64 { StandardNormal.sample(&mut s.rng) };
                    let (a, b, c) = (g(), g(), g());
                    RenderNoise {
                        du_px: s.noise_centroid_px * a,
                        dv_px: s.noise_centroid_px * b,
                        radius_scale: (1.0 + s.noise_area_frac * c).max(0.0).sqrt(),
                    }
                } else {
                    RenderNoise::default()
                };
                let pose = self.model.world_from_camera(&q, s.rotation_rad);
                self.camera.render(&pose, &s.target, &noise)
            }
            None => {
                vec![
                    0;
                    gannet_schema::CameraFrame::packed_len(self.camera.width, self.camera.height)
                ]
            }
        };
        Frame {
            time_s: self.time_s,
            settled,
            joints_rad: q,
            velocities_rad_s: self.joints.iter().map(|j| j.qd).collect(),
            accelerations_rad_s2: self.joints.iter().map(|j| j.qdd).collect(),
            bits,
            hand_in_world_m: hand.coords.into(),
            tilt_rad,
        }
    }

    fn substep(&mut self) {
        let before: Vec<JointState> = self.model.hand.iter().map(|&h| self.joints[h]).collect();
        for &h in &self.model.hand {
            let (j, sp, lim) = (&mut self.joints[h], self.setpoint[h], &self.limits[h]);
            j.step(&self.gains, sp, lim);
        }
        self.lock_to_hand();
        let demand = self.wrist_demand();
        if demand > PACE_ABOVE && self.pace_wrist {
            // The wrist cannot turn as fast as this substep of the hand needs to keep the
            // camera's axis down: the hand moves only as far as the wrist can follow, as an
            // industrial controller paces a coordinated move by its slowest joint.
            let k = 1.0 / demand;
            for (&h, b) in self.model.hand.iter().zip(&before) {
                let j = &mut self.joints[h];
                let q = b.q + k * (j.q - b.q);
                j.qd = (q - b.q) / SUBSTEP_S;
                j.qdd = (j.qd - b.qd) / SUBSTEP_S;
                j.q = q;
            }
            self.lock_to_hand();
        }
        self.wrist_follow();
    }

    /// One substep of stream mode: the reference of each hand joint advances with its
    /// commanded acceleration, and the joint tracks it.
    fn stream_substep(&mut self, accel: &[f64]) {
        for (&h, &a) in self.model.hand.iter().zip(accel) {
            let lim = self.limits[h];
            let (q, qd) = &mut self.reference[h];
            *qd = (*qd + a * SUBSTEP_S).clamp(-lim.velocity, lim.velocity);
            *q += *qd * SUBSTEP_S;
            let mut a_ref = a;
            if *q < lim.lower || *q > lim.upper {
                *q = q.clamp(lim.lower, lim.upper);
                *qd = 0.0;
                a_ref = 0.0;
            }
            let (q_ref, qd_ref) = (*q, *qd);
            self.joints[h].track(&self.gains, q_ref, qd_ref, a_ref, &lim);
            self.setpoint[h] = q_ref;
        }
        self.wrist_substep();
    }

    /// The wrist follows the hand, and time advances.
    fn wrist_substep(&mut self) {
        self.lock_to_hand();
        self.wrist_demand();
        self.wrist_follow();
    }

    /// Orientation lock, as an industrial controller's: the wrist joints' references follow
    /// the hand joints kinematically so the optical axis stays down.
    fn lock_to_hand(&mut self) {
        for &h in &self.model.hand {
            self.lock[h] = self.joints[h].q;
        }
        for _ in 0..2 {
            if self.model.wrist_lock_step(&mut self.lock) < 1e-12 {
                break;
            }
        }
    }

    /// How many times its velocity limit the fastest wrist joint must turn this substep to
    /// reach the lock. What is kept for [`Simulator::take_wrist_demand`] is how fast the lock
    /// itself moves, which is what the wrist is asked for even when it lags behind.
    fn wrist_demand(&mut self) -> f64 {
        let mut most = 0.0f64;
        for &w in &self.model.wrist {
            let lim = &self.limits[w];
            let target = self.lock[w].clamp(lim.lower, lim.upper);
            let step = lim.velocity * SUBSTEP_S;
            most = most.max((target - self.joints[w].q).abs() / step);
            let asked = (target - self.lock_before[w]).abs() / step;
            if asked > self.peak_demand.ratio {
                self.peak_demand = WristDemand {
                    ratio: asked,
                    joint: w,
                };
            }
            self.lock_before[w] = target;
        }
        most
    }

    /// The wrist joints move to the lock within their velocity limits, and time advances.
    fn wrist_follow(&mut self) {
        for &w in &self.model.wrist {
            let lim = &self.limits[w];
            let j = &mut self.joints[w];
            let max = lim.velocity * SUBSTEP_S;
            let q = (self.lock[w].clamp(lim.lower, lim.upper) - j.q).clamp(-max, max) + j.q;
            let qd = (q - j.q) / SUBSTEP_S;
            j.qdd = (qd - j.qd) / SUBSTEP_S;
            j.qd = qd;
            j.q = q;
            self.lock[w] = q;
            self.setpoint[w] = q;
        }
        self.time_s += SUBSTEP_S;
    }

    /// The largest wrist speed the hand's moves asked for since the last call (above 1: step
    /// mode slowed the hand so the wrist could follow; stream mode let the camera tilt).
    pub fn take_wrist_demand(&mut self) -> WristDemand {
        std::mem::take(&mut self.peak_demand)
    }

    fn settled(&self) -> bool {
        self.model.hand.iter().all(|&h| {
            let (j, sp) = (&self.joints[h], self.setpoint[h]);
            (j.q - sp).abs() < self.settle.position_rad && j.qd.abs() < self.settle.velocity_rad_s
        }) && self
            .model
            .wrist
            .iter()
            .all(|&w| self.joints[w].qd.abs() < self.settle.velocity_rad_s)
    }

    /// Moves the hand joints by `delta` (profile order) and runs until the arm settles,
    /// handing every frame to `on_frame`; the last one is the settled frame. Returns how many
    /// frames were grabbed.
    pub fn execute_delta(&mut self, delta: &[f64], mut on_frame: impl FnMut(Frame)) -> u32 {
        for (&h, &d) in self.model.hand.iter().zip(delta) {
            let l = &self.limits[h];
            self.setpoint[h] = (self.joints[h].q + d).clamp(l.lower, l.upper);
        }
        let per_frame = ((self.period_s / SUBSTEP_S).round() as u64).max(1);
        let max_steps = (self.settle.max_move_s / SUBSTEP_S) as u64;
        let mut frames = 0;
        let mut k = 0u64;
        loop {
            self.substep();
            k += 1;
            if self.settled() || k >= max_steps {
                break;
            }
            if k % per_frame == 0 {
                on_frame(self.grab(false));
                frames += 1;
            }
        }
        on_frame(self.grab(true));
        // A stream that follows starts from rest where the move ended.
        for (r, j) in self.reference.iter_mut().zip(&self.joints) {
            *r = (j.q, 0.0);
        }
        frames + 1
    }

    /// Stream mode: holds the joint accelerations `accel` (rad/s², profile order of the hand
    /// joints) over one control period, the camera's, while the joints track the reference
    /// they integrate to, and returns the frame grabbed at the period's end with θ, θ̇ and θ̈.
    pub fn execute_acceleration(&mut self, accel: &[f64]) -> Frame {
        let per_frame = ((self.period_s / SUBSTEP_S).round() as u64).max(1);
        for _ in 0..per_frame {
            self.stream_substep(accel);
        }
        self.grab(false)
    }
}
