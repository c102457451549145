//! What a setup's part of the learner does: a [`Retrainer`] turns a finished goal's frames
//! into samples in the bins and retrains the network on them. The learner shell
//! ([`crate::Learner`]) owns everything else — the observation stream, goal boundaries,
//! replays and gaps, versions, the saved state — and asks its retrainer for the rest.

use serde::{Deserialize, Serialize};

use crate::change::Surprise;
use gannet_neural::{Bins, Mlp};
use gannet_schema::{NetParams, Observation, World};

/// What the learner keeps of its learning, saved with its state: the samples and the newest
/// network.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Kept {
    pub bins: Bins,
    pub net: Option<NetParams>,
    /// The training cost of the newest network (NaN before any).
    pub last_cost: f64,
}

/// One retraining, for the logs and the bench.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Retrain {
    pub goal: u32,
    /// How much this goal's samples surprised the network (zero: not judged).
    pub surprise: Surprise,
    /// This goal's samples showed that the world changed: earlier samples were forgotten.
    pub changed: bool,
    pub frames: usize,
    pub pairs: usize,
    pub samples: usize,
    pub cost: f64,
    pub iterations: u64,
}

/// The limits a setup's weights carry for its controller.
#[derive(Debug, Clone, PartialEq)]
pub struct Limits {
    /// Largest step per hand joint, radians (empty where the controller has its own).
    pub step_limit_rad: Vec<f64>,
    /// Largest move of the visual setpoint per feature (empty where it does not apply).
    pub setpoint_limit: Vec<f64>,
}

/// One setup's way of learning.
pub trait Retrainer: Send + std::fmt::Debug {
    /// The setup whose samples and network these are; a saved state names it, and a learner
    /// refuses the state of another.
    fn setup(&self) -> &'static str;
    /// Empty bins of this retrainer's layout.
    fn new_bins(&self) -> Bins;
    /// Goes on from a saved state: its network and what this retrainer wrote with
    /// [`Retrainer::memory`].
    fn resume(&mut self, net: Option<&NetParams>, memory: &[u8]) -> Result<(), String>;
    /// What this retrainer must remember across a restart, beside the samples and network.
    fn memory(&self) -> Vec<u8>;
    /// A finished goal: its samples into `kept.bins`, and a retrain into `kept.net`.
    fn learn(&mut self, kept: &mut Kept, goal: u32, frames: &[Observation]) -> Retrain;
    /// Learning within a goal still being flown: whether its frames so far end on one to
    /// retrain on, and then the goal's landing time. None by default.
    fn within_due(&self, _goal: u32, _frames: &[Observation]) -> Option<f64> {
        None
    }
    /// Retrains within goal `goal` on the samples kept and its frames so far; `kept` is left
    /// as it is (the goal's samples are kept when it is over).
    fn learn_within(
        &mut self,
        _kept: &Kept,
        _goal: u32,
        _frames: &[Observation],
        _tau_d: f64,
    ) -> Option<Mlp> {
        None
    }
    /// The limits the weights carry now.
    fn limits(&self, kept: &Kept) -> Limits;
    /// Whether the weights carry no network for now, so that the controller explores (the
    /// network is kept and trained on). Never, by default.
    fn withholds(&self, _kept: &Kept) -> bool {
        false
    }
    /// What change detection has found (nothing, by default: a setup that looks for no
    /// change).
    fn world(&self) -> World {
        World::default()
    }
}
