//! Setup II's policy: every frame of a landing goal is flown by the [`Lander`]. A goal's
//! first frame starts the lander on it, with the weights trained through goal k − lag; a
//! goal learned within ([`Landing::learn_every`], which the goal brings) starts on the
//! network the goal before ended on, the newest trained within it (without a learner, on the
//! newest), and on each frame the learner retrains on it waits for, and takes, the weights
//! trained through that frame.

use crate::lander::{Lander, LanderConfig};
use crate::policy::{Loaded, Need, Policy, Shape, WHOLE};
use gannet_schema::{Goal, JointCommand, Landing, Observation};

#[derive(Debug)]
pub struct LandPolicy {
    lander: Lander,
}

impl LandPolicy {
    pub fn new(lander: LanderConfig) -> Self {
        Self {
            lander: Lander::new(lander),
        }
    }
}

/// Whether `goal` is learned within.
fn learned_within(goal: &Goal) -> bool {
    goal.landing.is_some_and(|l| l.learn_every > 0)
}

/// Whether frame `o` of `goal` is one the learner retrains on (and the lander flies on from);
/// not the goal's last, which gets no command.
fn takes_weights(goal: &Goal, o: &Observation) -> bool {
    goal.landing
        .is_some_and(|l| Landing::retrains_at(l.learn_every, o.frame))
        && goal.verdict(o).is_none()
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

    fn needs(&self, goal: &Goal, o: &Observation, lag: u32) -> Option<Need> {
        if learned_within(goal) {
            if o.frame == 0 {
                // A goal learned within starts on the network the last one ended on: the
                // newest trained within the goal before (named here, not left in the
                // lander, so that a restarted controller starts the goal on it too). The
                // controller waited for each of those as that goal flew (a restarted one
                // took them from the learner's cache): nothing to wait for.
                return o.goal.checked_sub(1).map(|prev| Need {
                    through: Some((prev, WHOLE - 1)),
                    wait: false,
                });
            }
            return takes_weights(goal, o).then_some(Need::wait(Some((o.goal, o.frame))));
        }
        crate::policy::lagged(o, lag)
    }

    fn command(
        &mut self,
        goal: &Goal,
        o: &Observation,
        weights: Option<&Loaded>,
        _present: bool,
    ) -> Option<JointCommand> {
        goal.landing.as_ref()?;
        let starts = self.lander.goal_index() != Some(o.goal);
        let within = learned_within(goal);
        let take = starts || (within && takes_weights(goal, o));
        if starts {
            self.lander.on_goal(goal.clone());
        }
        if take {
            self.lander.set_network(weights.and_then(|l| l.net.clone()));
        }
        self.lander.on_observation(o).map(|(c, _)| c)
    }
}
