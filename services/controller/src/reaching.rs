//! Setup I's policy: on each settled frame of a reaching goal, the network's rotation toward
//! an intermediate visual setpoint no farther than the weights' setpoint limit, scaled to
//! their step limit; while the weights carry no network, the paper's step 1, a small random move.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::policy::{limit, reach_shape, Loaded, Policy, Shape};
use gannet_neural::Reach;
use gannet_schema::{CommandKind, Goal, Header, JointCommand, Observation};

#[derive(Debug, Clone)]
pub struct ReachPolicy {
    pub reach: Reach,
    /// Size of the random moves made while the weights carry no network (radians per joint).
    pub explore_rad: f64,
    /// The largest step per joint this controller takes, whatever step limit the weights
    /// carry (a foreign network's own limit cannot drive the arm from limit to limit).
    pub max_step_rad: f64,
    pub seed: u64,
}

impl ReachPolicy {
    /// The paper's step 1: a small random move.
    fn explore(&self, o: &Observation) -> Vec<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(
            self.seed ^ (u64::from(o.goal) << 20) ^ u64::from(o.step) ^ 0xc0_7e11e5,
        );
        let e = self.explore_rad;
        (0..self.reach.outputs())
            .map(|_| rng.random_range(-e..=e))
            .collect()
    }
}

/// Whether `o` is a frame of a reaching goal still under way (a Setup I policy commands
/// only then).
pub fn reaching_on(goal: &Goal, o: &Observation) -> bool {
    goal.landing.is_none() && goal.verdict(o).is_none()
}

/// A step command for the frame after `o`.
pub fn step_command(o: &Observation, values: Vec<f64>) -> JointCommand {
    JointCommand {
        header: Header::now(0),
        goal: o.goal,
        step: o.step + 1,
        kind: CommandKind::DeltaPosition,
        values,
    }
}

impl Policy for ReachPolicy {
    fn acts_on(&self, o: &Observation) -> bool {
        o.settled
    }

    fn shape(&self) -> Shape {
        reach_shape(&self.reach)
    }

    fn command(
        &mut self,
        goal: &Goal,
        o: &Observation,
        weights: Option<&Loaded>,
        _present: bool,
    ) -> Option<JointCommand> {
        if !reaching_on(goal, o) {
            return None;
        }
        let values = match weights {
            Some(Loaded {
                net: Some(net),
                step_limit,
                setpoint_limit,
                ..
            }) => {
                let setpoint = self.reach.toward(&o.xi, &goal.desired, setpoint_limit);
                let input = self.reach.input(&o.xi, &setpoint, &o.joints_rad);
                let mut d = net.eval(&input);
                let cap = self.max_step_rad;
                let step_limit: Vec<f64> = step_limit.iter().map(|l| l.min(cap)).collect();
                limit(&mut d, &step_limit);
                d
            }
            _ => self.explore(o),
        };
        Some(step_command(o, values))
    }
}
