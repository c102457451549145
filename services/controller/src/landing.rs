//! Setup II's policy: every frame of a landing goal is flown by the [`Lander`]. A goal's
//! first frame starts the lander on it, with the weights trained through goal k − lag;
//! learning within goals ([`Within`]), the lander keeps the network it has (without a
//! learner, it takes the newest), and on frame f it waits for, and takes, the weights
//! trained through frame f.

use crate::lander::{Lander, LanderConfig};
use crate::policy::{Loaded, Policy, Shape, Through};
use gannet_neural::Within;
use gannet_schema::{Goal, JointCommand, Observation};

#[derive(Debug)]
pub struct LandPolicy {
    lander: Lander,
    within: Within,
}

impl LandPolicy {
    pub fn new(lander: LanderConfig, within: Within) -> Self {
        Self {
            lander: Lander::new(lander),
            within,
        }
    }

    /// Whether frame `o` of `goal` is one the learner retrains on (and the lander flies on
    /// from).
    fn takes_weights(&self, goal: &Goal, o: &Observation) -> bool {
        goal.landing.is_some() && self.within.at(o.goal, o.frame) && goal.verdict(o).is_none()
    }
}

impl Policy for LandPolicy {
    fn acts_on(&self, _o: &Observation) -> bool {
        true
    }

    fn shape(&self) -> Shape {
        let land = &self.lander.cfg.land;
        Shape {
            inputs: land.inputs(),
            outputs: land.outputs(),
            step_limits: 0,
        }
    }

    fn needs(&self, goal: &Goal, o: &Observation, lag: u32) -> Option<Through> {
        if goal.landing.is_some() && self.within.applies(o.goal) {
            return self
                .takes_weights(goal, o)
                .then_some(Some((o.goal, o.frame)));
        }
        Some(Some((o.goal.checked_sub(lag)?, crate::policy::WHOLE)))
    }

    fn command(
        &mut self,
        goal: &Goal,
        o: &Observation,
        weights: Option<&Loaded>,
        present: bool,
    ) -> Option<JointCommand> {
        goal.landing.as_ref()?;
        let starts = self.lander.goal_index() != Some(o.goal);
        let within = self.within.applies(o.goal);
        let take = (starts && (!within || !present)) || (within && self.takes_weights(goal, o));
        if starts {
            self.lander.on_goal(goal.clone());
        }
        if take {
            self.lander.set_network(weights.and_then(|l| l.net.clone()));
        }
        self.lander.on_observation(o).map(|(c, _)| c)
    }
}
