//! The messages of the loop. Field order and variant order are the protocol: append only.

use serde::{Deserialize, Serialize};

use crate::SCHEMA_VERSION;

/// Opens every message: schema version, the publisher's sequence number, and a wall-clock
/// stamp (nanoseconds since the Unix epoch) taken when the message was built.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Header {
    pub version: u16,
    pub seq: u64,
    pub stamp_ns: u64,
}

impl Header {
    /// A header of the current version stamped now.
    pub fn now(seq: u64) -> Self {
        let stamp_ns = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos() as u64)
            .unwrap_or(0);
        Self {
            version: SCHEMA_VERSION,
            seq,
            stamp_ns,
        }
    }
}

/// A visual observation ξ = (ξx, ξy, ξA): blob centroid relative to the image centre (pixels,
/// x to the right, y down) and blob area (pixels).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct Xi {
    pub x_px: f64,
    pub y_px: f64,
    pub area_px: f64,
}

impl Xi {
    pub fn to_array(self) -> [f64; 3] {
        [self.x_px, self.y_px, self.area_px]
    }
}

/// How close ξ must come to ξd for a goal to count as reached.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Tolerance {
    /// Largest allowed |ξx − ξd,x| and |ξy − ξd,y|, pixels.
    pub centroid_px: f64,
    /// Largest allowed |ξA − ξd,A| / ξd,A.
    pub area_frac: f64,
}

/// A flat disc lying on the table (simulation only).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Disc {
    pub centre_in_world_m: [f64; 3],
    pub radius_m: f64,
}

/// What the simulated plant sets up for a goal; a real robot's goal carries none.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    /// Every joint of the arm at the start of the goal, radians, in URDF order.
    pub start_joints_rad: Vec<f64>,
    pub target: Disc,
    /// Rotation of the camera mount about its optical axis, radians.
    pub camera_rotation_rad: f64,
    /// Standard deviation of the Gaussian noise on the observed centroid, pixels.
    pub noise_centroid_px: f64,
    /// Standard deviation of the relative Gaussian noise on the observed area.
    pub noise_area_frac: f64,
    /// Seed of the plant's noise for this goal.
    pub noise_seed: u64,
}

/// experiment → plant, controller, learner: a new goal starts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Goal {
    pub header: Header,
    pub index: u32,
    /// ξd, the observation the controller must bring about.
    pub desired: Xi,
    pub tolerance: Tolerance,
    /// The goal ends after this many commands at the latest.
    pub max_steps: u32,
    pub scene: Option<Scene>,
    /// A landing goal (Setup II): arrive on the object, at rest, `max_steps` control periods
    /// after the goal's first frame; `desired` and `tolerance` do not apply.
    pub landing: Option<Landing>,
}

/// What a landing goal asks beyond its duration.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Landing {
    /// τd − t[0]: the time from the goal's first frame to the moment of contact, seconds.
    pub duration_s: f64,
    /// Learning within the goal: on every `learn_every`-th frame (after the first) the
    /// learner retrains on the goal's frames so far, and the controller flies the rest of the
    /// goal on those weights; 0: the goal is learned only when it is over. The plant stamps
    /// it on the goal's frames, so the learner and the controller cannot disagree.
    pub learn_every: u32,
}

impl Landing {
    /// Whether frame `frame` of a goal learned within every `every` frames is one the
    /// learner retrains on.
    pub fn retrains_at(every: u32, frame: u32) -> bool {
        every > 0 && frame > 0 && frame % every == 0
    }
}

/// Why a goal ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum EndReason {
    /// ξ came within tolerance of ξd.
    Reached,
    /// `max_steps` commands were spent.
    MaxSteps,
    /// The object is no longer in view.
    Lost,
    /// A landing goal's moment of contact, τd, came.
    Time,
}

impl Goal {
    /// A landing goal (Setup II): arrive on the scene's object at rest `ticks` control periods
    /// (`duration_s`) after the first frame. It has no ξd and no tolerance; they stay zero.
    pub fn landing(index: u32, ticks: u32, landing: Landing, scene: Scene) -> Self {
        Self {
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
            max_steps: ticks,
            scene: Some(scene),
            landing: Some(landing),
        }
    }

    /// Whether the goal is over once `obs` (a settled observation; in a landing goal, any) is
    /// seen. The controller and
    /// the experiment both ask this, so the plant never gets a command for a goal that ended.
    pub fn verdict(&self, obs: &Observation) -> Option<EndReason> {
        if self.landing.is_some() {
            // The last part of an approach is flown blind (the object fills the image, or
            // passes out of it): a landing goal ends at τd, and only then.
            return (obs.step >= self.max_steps).then_some(EndReason::Time);
        }
        if !obs.visible {
            return Some(EndReason::Lost);
        }
        let d = &self.desired;
        let t = &self.tolerance;
        let reached = (obs.xi.x_px - d.x_px).abs() <= t.centroid_px
            && (obs.xi.y_px - d.y_px).abs() <= t.centroid_px
            && (obs.xi.area_px - d.area_px).abs() <= t.area_frac * d.area_px
            && !obs.touches_border;
        if reached {
            Some(EndReason::Reached)
        } else if obs.step >= self.max_steps {
            Some(EndReason::MaxSteps)
        } else {
            None
        }
    }
}

/// plant → monitors: the joints, published with every frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    pub header: Header,
    pub goal: u32,
    pub step: u32,
    pub sim_time_s: f64,
    pub position_rad: Vec<f64>,
    pub velocity_rad_s: Vec<f64>,
    /// What the plant has refused so far (replays of what it did are not counted).
    pub refused: Refused,
}

/// Inputs a plant refused, by reason, since it started (or since the state it resumed).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Refused {
    /// Not the next goal, nor the next step of the current goal.
    pub not_next: u64,
    /// A command not of the kind the goal's mode takes.
    pub wrong_kind: u64,
    /// A command without one value per hand joint.
    pub wrong_length: u64,
    /// A value not finite, or beyond what the joint can do in one command.
    pub envelope: u64,
}

impl Refused {
    pub fn total(&self) -> u64 {
        self.not_next + self.wrong_kind + self.wrong_length + self.envelope
    }
}

/// plant → vision: one binary camera image.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CameraFrame {
    pub header: Header,
    pub goal: u32,
    /// Commands executed so far in this goal.
    pub step: u32,
    /// Frame number within the goal.
    pub frame: u32,
    /// The arm had settled when this frame was grabbed: the controller acts on it.
    pub settled: bool,
    pub sim_time_s: f64,
    /// Every joint, radians, read when the frame was grabbed.
    pub joints_rad: Vec<f64>,
    pub width: u32,
    pub height: u32,
    /// Row-major pixels, one bit each, least significant bit first; 1 = object.
    pub bits: Vec<u8>,
    /// Every joint's velocity, rad/s, when the frame was grabbed.
    pub velocities_rad_s: Vec<f64>,
    /// Every joint's acceleration, rad/s², when the frame was grabbed (over the last substep).
    pub accelerations_rad_s2: Vec<f64>,
    /// Setup II: the simulation time at which the goal asks to land, τd (its first frame's
    /// time plus its duration); `None` for a reaching goal.
    pub land_at_s: Option<f64>,
    /// Setup II: the goal's [`Landing::learn_every`] (0 for a reaching goal).
    pub learn_every: u32,
}

impl CameraFrame {
    /// The value of pixel (u, v).
    pub fn pixel(&self, u: u32, v: u32) -> bool {
        let i = (v * self.width + u) as usize;
        self.bits[i / 8] & (1 << (i % 8)) != 0
    }
    /// Bytes needed for `width * height` bits.
    pub fn packed_len(width: u32, height: u32) -> usize {
        (width as usize * height as usize).div_ceil(8)
    }
}

/// plant → experiment: where things really are (simulation only).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroundTruth {
    pub header: Header,
    pub goal: u32,
    pub step: u32,
    pub sim_time_s: f64,
    /// The camera's optical centre, the point that must reach the grasp point.
    pub hand_in_world_m: [f64; 3],
    pub target: Disc,
    /// Angle between the optical axis and straight down, radians: at this frame, or in step
    /// mode's settled frame the largest over the frames of the move that ended here.
    pub camera_tilt_rad: f64,
}

/// vision → controller, learner, experiment: what the camera saw.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Observation {
    pub header: Header,
    pub goal: u32,
    pub step: u32,
    pub frame: u32,
    pub settled: bool,
    pub sim_time_s: f64,
    pub joints_rad: Vec<f64>,
    /// An object was found.
    pub visible: bool,
    /// The object touches the image border: its area and centroid are cut.
    pub touches_border: bool,
    pub xi: Xi,
    /// The frame's joint velocities and accelerations, as the plant reported them.
    pub velocities_rad_s: Vec<f64>,
    pub accelerations_rad_s2: Vec<f64>,
    /// When the object touches the border: the whole disc it is part of, from the circle
    /// through its visible edge (centre relative to the image centre, area πR², pixels).
    /// `None` when it does not touch the border, or too little of its edge shows.
    pub edge: Option<Xi>,
    /// Setup II: the time the goal asks to land, τd, as the plant stamped it on the frame.
    pub land_at_s: Option<f64>,
    /// Setup II: the goal's [`Landing::learn_every`], as the plant stamped it on the frame.
    pub learn_every: u32,
}

/// What a command's values mean.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum CommandKind {
    /// Move the hand joints by these amounts (radians) and settle (step mode).
    DeltaPosition,
    /// Hold these accelerations of the hand joints (rad/s²) over one control period and grab
    /// a frame at its end (stream mode, Setup II).
    Acceleration,
}

/// controller → plant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointCommand {
    pub header: Header,
    pub goal: u32,
    /// The step this command makes: the command given on the observation of step s has s + 1.
    pub step: u32,
    pub kind: CommandKind,
    /// One value per hand joint, in the robot profile's order.
    pub values: Vec<f64>,
}

/// A feed-forward network as it crosses the wire.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NetParams {
    /// Units per layer, input first.
    pub layer_sizes: Vec<u32>,
    /// Inputs of a difference network: it computes N(x) − N(x with these raw inputs zero).
    pub difference_inputs: Vec<u32>,
    pub input_mean: Vec<f64>,
    pub input_scale: Vec<f64>,
    pub output_mean: Vec<f64>,
    pub output_scale: Vec<f64>,
    /// Weights and biases, layer by layer: for each layer the row-major weight matrix
    /// (outputs × inputs) and then the bias vector.
    pub params: Vec<f64>,
}

/// learner → controller.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Weights {
    pub header: Header,
    pub version: u64,
    /// The last goal whose samples were in the training set; `None` before any training.
    pub trained_through_goal: Option<u32>,
    /// Setup II, learning within a goal: only the frames up to this one of
    /// `trained_through_goal` were in the training set (the goals before it whole); `None`:
    /// all of that goal.
    pub trained_through_frame: Option<u32>,
    pub samples: u32,
    pub net: Option<NetParams>,
    /// Largest step per hand joint the controller may take with these weights, radians.
    pub step_limit_rad: Vec<f64>,
    /// Largest change of each observation feature (ξx px, ξy px, area feature) the controller
    /// may ask for in one step: when ξd is farther, it asks for the point this far towards ξd
    /// (an intermediate visual setpoint ξd[i+1]).
    pub setpoint_limit: Vec<f64>,
    /// Training cost (mean squared normalised error) when training stopped.
    pub cost: f64,
    /// Observations of the goals learned so far, each counted once.
    pub observations: u64,
    /// Observations of those goals the learner knows it never got (gaps in the goal and
    /// frame numbers: frames, and whole goals).
    pub missed_frames: u64,
    pub missed_goals: u64,
    /// The learner incarnation that made these weights: chosen when a learner starts
    /// afresh, kept when it resumes its state. Versions count within an epoch; a controller
    /// follows a new epoch only when a learner has (re)appeared.
    pub epoch: u64,
    /// What the learner's change detection has found.
    pub world: World,
}

/// What a learner's change detection has found of the world: it forgets the samples of the
/// world before each change it finds (Setup I; a learner that looks for none keeps the
/// default).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct World {
    /// Changes found so far.
    pub changes: u32,
    /// The first goal whose samples are kept, where the world now learnt began (0 until a
    /// change is found).
    pub from_goal: u32,
    /// Surprises not taken for a change so far: pairs of surprising goals in a row that no
    /// turned camera explained, learnt as new ground.
    #[serde(default)]
    pub new_ground: u32,
}

/// experiment → monitors: how a goal went.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GoalResult {
    pub header: Header,
    pub index: u32,
    pub steps: u32,
    /// True distance between hand and grasp point after each step, metres, first step first.
    pub errors_m: Vec<f64>,
    pub end: EndReason,
}
