//! What a setup's part of the controller does: a [`Policy`] says which observations it acts
//! on, which weights an observation must wait for, and which command it makes. The shell
//! ([`crate::Controller`]) owns the rest — goals, accepted weights, the queue of
//! observations waiting, whether a learner is there to wait for.

use gannet_neural::Mlp;
use gannet_schema::{Goal, JointCommand, Observation};

/// Where in the run weights were trained through: (goal, frame), [`WHOLE`] for all of the
/// goal; `None`, before any training, sorts first.
pub type Through = Option<(u32, u32)>;

/// The frame of [`Through`] that stands for a whole goal.
pub const WHOLE: u32 = u32::MAX;

/// The weights an observation flies on: the newest held trained no further than `through`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Need {
    pub through: Through,
    /// Whether the observation waits until they are surely held (the learner makes them
    /// after the goal's start); `false` for weights taken already as an earlier goal flew.
    pub wait: bool,
}

impl Need {
    /// Weights to wait for.
    pub fn wait(through: Through) -> Self {
        Self {
            through,
            wait: true,
        }
    }
}

/// Weights the controller accepted.
#[derive(Debug, Clone)]
pub struct Loaded {
    /// The learner's version of these weights.
    pub version: u64,
    pub net: Option<Mlp>,
    pub step_limit: Vec<f64>,
    pub setpoint_limit: Vec<f64>,
}

/// The shape a policy's weights must have.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shape {
    pub inputs: usize,
    pub outputs: usize,
    /// Step limits the weights carry (0: none).
    pub step_limits: usize,
}

/// One setup's way of commanding.
pub trait Policy: Send + std::fmt::Debug {
    /// Whether it acts on `o` at all (step mode: only settled frames).
    fn acts_on(&self, o: &Observation) -> bool;
    /// The shape of the weights it takes.
    fn shape(&self) -> Shape;
    /// Whether it waits for weights (the oracle needs none).
    fn waits(&self) -> bool {
        true
    }
    /// The weights observation `o` of `goal` flies on, `lag` goals back by default: `None`
    /// when it needs none.
    fn needs(&self, goal: &Goal, o: &Observation, lag: u32) -> Option<Need> {
        let _ = goal;
        lagged(o, lag)
    }
    /// The command for `o` of `goal`, with `weights` the newest it may fly on (`None` before
    /// any); `present`: whether a learner is there to wait for.
    fn command(
        &mut self,
        goal: &Goal,
        o: &Observation,
        weights: Option<&Loaded>,
        present: bool,
    ) -> Option<JointCommand>;
}

/// The lag rule: goal k flies on the weights trained through the whole of goal k − `lag`
/// (none before goal `lag`).
pub fn lagged(o: &Observation, lag: u32) -> Option<Need> {
    Some(Need::wait(Some((o.goal.checked_sub(lag)?, WHOLE))))
}

/// The shape of a Setup I policy's weights.
pub fn reach_shape(reach: &gannet_neural::Reach) -> Shape {
    Shape {
        inputs: reach.inputs(),
        outputs: reach.outputs(),
        step_limits: reach.outputs(),
    }
}

/// Scales `d` down as a whole so that no component exceeds its limit in `lim`.
pub fn limit(d: &mut [f64], lim: &[f64]) {
    let s = d
        .iter()
        .zip(lim)
        .map(|(v, l)| if v.abs() > *l { l / v.abs() } else { 1.0 })
        .fold(1.0, f64::min);
    d.iter_mut().for_each(|v| *v *= s);
}
