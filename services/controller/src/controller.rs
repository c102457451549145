//! The controller's shell, pure: goals, the weights accepted (refusing those of the wrong
//! shape, with non-finite values or older than the newest), and the observations waiting
//! for the weights their goal flies on, over one [`Policy`] per setup that makes the
//! commands.

use std::collections::{BTreeMap, VecDeque};

use crate::broyden::BroydenPolicy;
use crate::ibvs::IbvsPolicy;
use crate::lander::LanderConfig;
use crate::landing::LandPolicy;
use crate::oracle::OraclePolicy;
use crate::policy::{Loaded, Need, Policy, Shape, Through, WHOLE};
use crate::reaching::ReachPolicy;
use gannet_neural::Mlp;
use gannet_schema::{Goal, JointCommand, Observation, Verdict, Weights, Window};

/// Which setup's policy commands, with its configuration.
#[derive(Debug, Clone)]
pub enum PolicyConfig {
    /// Setup I, the learned network.
    Reach(ReachPolicy),
    /// Setup I, the true kinematics and camera: the floor.
    Oracle(OraclePolicy),
    /// Setup I, a peer: the image Jacobian estimated by Broyden's update.
    Broyden(BroydenPolicy),
    /// Setup I, a peer: image-based visual servoing with the calibrated model.
    Ibvs(IbvsPolicy),
    /// Setup II: landing goals flown by a [`crate::Lander`] (learning within goals as each
    /// goal says).
    Land(LanderConfig),
}

impl PolicyConfig {
    /// Whether the policy acts on every frame (stream mode, Setup II) rather than on each
    /// step's settled one.
    pub fn stream(&self) -> bool {
        matches!(self, Self::Land(_))
    }

    /// The policy this configuration describes.
    pub fn policy(self) -> Box<dyn Policy> {
        match self {
            Self::Reach(p) => Box::new(p),
            Self::Oracle(p) => Box::new(p),
            Self::Broyden(p) => Box::new(p),
            Self::Ibvs(p) => Box::new(p),
            Self::Land(lander) => Box::new(LandPolicy::new(lander)),
        }
    }
}

#[derive(Debug, Clone)]
pub struct ControllerConfig {
    pub policy: PolicyConfig,
    /// Lockstep: goal k runs on the weights trained on goals up to k − lag.
    pub weights_lag: u32,
    /// The service's patience: with no learner alive for this long (at the start, or after
    /// it went), the controller stops waiting for the weights of goal k − lag and goes on with
    /// the newest it holds.
    pub learner_grace_s: f64,
    /// The service's patience with a learner that is alive but sends no weights an
    /// observation waits for: after this long it warns and goes on with the newest weights
    /// held (as without a learner), so a learner given other settings cannot hang the loop.
    pub learner_stall_s: f64,
}

fn through(w: &Weights) -> Through {
    w.trained_through_goal
        .map(|g| (g, w.trained_through_frame.unwrap_or(WHOLE)))
}

/// Why weights were refused.
#[derive(Debug, Clone, PartialEq)]
pub enum Rejected {
    Shape(String),
    Older {
        have: u64,
        got: u64,
    },
    /// Further ahead of the newest version taken than any learner gets between two weights it
    /// sends (a replayed or forged version would freeze learning for the rest of the run).
    FarAhead {
        have: u64,
        got: u64,
    },
    /// Of another learner incarnation than the one followed, while no learner has
    /// (re)appeared since.
    OtherEpoch {
        have: u64,
        got: u64,
    },
}

/// Versions a learner may move on between two weights a controller takes: a version a
/// retrain, a few retrains a goal, and a controller that missed a while of them.
pub const MAX_VERSION_JUMP: u64 = 100_000;

#[derive(Debug)]
pub struct Controller {
    weights_lag: u32,
    /// Its policy acts on every frame (stream mode), not a step's settled one.
    stream: bool,
    policy: Box<dyn Policy>,
    goals: BTreeMap<u32, Goal>,
    /// Accepted weights by where they were trained through.
    weights: BTreeMap<Through, Loaded>,
    pending: VecDeque<Observation>,
    newest_version: Option<u64>,
    /// Wait for the weights of goal k − lag (a learner is there to make them).
    wait_for_learner: bool,
    /// Goals beyond the next, and observations whose goal lies beyond the next one or whose
    /// frame lies more than `MAX_FRAMES_AHEAD` past the last taken (no loop runs that far
    /// ahead): counted, never queued.
    pub refused_ahead: u64,
    /// Commands that were not finite and were sent as holding still instead.
    pub held_still: u64,
    /// The observations taken: each once, in order (goals by the controller's own rule).
    taken: Window,
    /// Goals and observations dropped as already taken (replays after a restart or a
    /// re-ask): expected, counted, not warned of.
    pub stale: u64,
    /// The learner incarnation followed ([`Weights::epoch`]), once weights came.
    epoch: Option<u64>,
    /// A learner (re)appeared: the next weights of another epoch are its, and followed.
    learner_appeared: bool,
}

impl Controller {
    pub fn new(cfg: ControllerConfig) -> Self {
        Self {
            goals: BTreeMap::new(),
            weights: BTreeMap::new(),
            pending: VecDeque::new(),
            newest_version: None,
            wait_for_learner: true,
            refused_ahead: 0,
            held_still: 0,
            taken: Window::new(None),
            stale: 0,
            epoch: None,
            learner_appeared: false,
            weights_lag: cfg.weights_lag,
            stream: cfg.policy.stream(),
            policy: cfg.policy.policy(),
        }
    }

    /// Whether its policy acts on every frame (stream mode), not on a step's settled one.
    pub fn stream(&self) -> bool {
        self.stream
    }

    /// Whether a learner is there to wait for. Without one, every goal runs on the newest
    /// weights held (or explores, before any); with one, goal k waits for the weights trained
    /// through k − lag. Returns the commands that became possible.
    pub fn set_learner_present(&mut self, present: bool) -> Vec<JointCommand> {
        self.wait_for_learner = present;
        self.drain()
    }

    /// A learner's liveliness token appeared (at the start, or after a restart): weights of a
    /// new epoch that come next are that learner's, and the controller follows them.
    pub fn learner_appeared(&mut self) {
        self.learner_appeared = true;
    }

    /// The weights the oldest waiting observation waits for, if it waits for weights (not
    /// for its goal): trained through (goal, frame), the frame `None` for a whole goal.
    pub fn awaited(&self) -> Option<(u32, Option<u32>)> {
        let o = self.pending.front()?;
        if !self.goals.contains_key(&o.goal) || !matches!(self.ready(o), Readiness::Wait) {
            return None;
        }
        let (goal, frame) = self.needs(o)?.through?;
        Some((goal, (frame != WHOLE).then_some(frame)))
    }

    /// Version of the newest weights accepted.
    pub fn weights_version(&self) -> Option<u64> {
        self.newest_version
    }

    /// The newest goal known.
    pub fn newest_goal(&self) -> Option<u32> {
        self.goals.keys().next_back().copied()
    }

    pub fn on_goal(&mut self, g: Goal) -> Vec<JointCommand> {
        let idx = g.index;
        match self.newest_goal() {
            Some(n) if idx <= n => {
                self.stale += 1;
                return Vec::new();
            }
            // Goals come one after another; one further ahead is no experiment's.
            Some(n) if idx - n > 1 => {
                self.refused_ahead += 1;
                return Vec::new();
            }
            _ => {}
        }
        // Goals before this one are over.
        self.goals.retain(|&k, _| k >= idx);
        self.goals.insert(idx, g);
        self.drain()
    }

    /// Takes new weights unless they are of the wrong shape, hold non-finite values or are
    /// older than ones already held; the old weights stay in use then.
    pub fn on_weights(&mut self, w: Weights) -> Result<Vec<JointCommand>, Rejected> {
        match self.epoch {
            Some(e) if e == w.epoch => self.learner_appeared = false,
            Some(e) if !self.learner_appeared => {
                return Err(Rejected::OtherEpoch {
                    have: e,
                    got: w.epoch,
                })
            }
            // A new learner (or the first): follow it from its own versions and weights.
            Some(_) => {
                self.newest_version = None;
                self.weights.clear();
                self.learner_appeared = false;
            }
            None => {}
        }
        if let Some(have) = self.newest_version {
            if w.version == have {
                return Ok(Vec::new()); // the same weights again (a query and a put crossed)
            }
            if w.version < have && !self.fills_gap(&w) {
                return Err(Rejected::Older {
                    have,
                    got: w.version,
                });
            }
            if w.version.saturating_sub(have) > MAX_VERSION_JUMP {
                return Err(Rejected::FarAhead {
                    have,
                    got: w.version,
                });
            }
        }
        let Shape {
            inputs,
            outputs,
            step_limits: steps,
        } = self.policy.shape();
        let net = match &w.net {
            None => None,
            Some(p) => {
                let net = Mlp::from_wire(p).map_err(|e| Rejected::Shape(e.to_string()))?;
                if net.inputs() != inputs || net.outputs() != outputs {
                    return Err(Rejected::Shape(format!(
                        "network has {} inputs and {} outputs, this controller needs {inputs} and {outputs}",
                        net.inputs(),
                        net.outputs(),
                    )));
                }
                Some(net)
            }
        };
        if w.step_limit_rad.len() != steps || w.step_limit_rad.iter().any(|&l| !(l > 0.0)) {
            return Err(Rejected::Shape(format!(
                "step_limit_rad {:?}: want {steps} positive values",
                w.step_limit_rad,
            )));
        }
        self.newest_version = self.newest_version.max(Some(w.version));
        self.epoch = Some(w.epoch);
        self.weights.insert(
            through(&w),
            Loaded {
                version: w.version,
                net,
                step_limit: w.step_limit_rad.clone(),
                setpoint_limit: w.setpoint_limit.clone(),
            },
        );
        // Keep what goals still to come may need (a goal's retrains within it and the
        // lagged goals').
        while self.weights.len() > 16 {
            let first = *self.weights.keys().next().unwrap_or(&None);
            self.weights.remove(&first);
        }
        Ok(self.drain())
    }

    /// Observations the policy acts on (settled ones in step mode, every one in stream mode)
    /// get a command once their goal and weights are known; others are ignored. Returns the
    /// commands that became possible.
    pub fn on_observation(&mut self, o: Observation) -> Vec<JointCommand> {
        if !self.policy.acts_on(&o) {
            return Vec::new();
        }
        // The next goal's first frames may come before the goal does (other keys); a goal
        // beyond that is no goal this loop can be at.
        let newest = self.newest_goal();
        match self.taken.check(o.goal, o.frame) {
            Verdict::Taken => {
                self.stale += 1;
                return Vec::new();
            }
            Verdict::Ahead => {
                self.refused_ahead += 1;
                return Vec::new();
            }
            Verdict::Take if newest.is_some_and(|g| o.goal > g.saturating_add(1)) => {
                self.refused_ahead += 1;
                return Vec::new();
            }
            Verdict::Take => self.taken.take(o.goal, o.frame),
        }
        self.pending.push_back(o);
        self.drain()
    }

    fn drain(&mut self) -> Vec<JointCommand> {
        let mut out = Vec::new();
        while let Some(o) = self.pending.front() {
            match self.ready(o) {
                Readiness::Wait => break,
                Readiness::Drop => {
                    self.pending.pop_front();
                }
                Readiness::Go => {
                    let o = self.pending.pop_front().expect("front exists");
                    if let Some(c) = self.command(&o) {
                        out.push(c);
                    }
                }
            }
        }
        out
    }

    fn ready(&self, o: &Observation) -> Readiness {
        let Some(last_goal) = self.goals.keys().next_back() else {
            return Readiness::Wait;
        };
        if o.goal < *self.goals.keys().next().unwrap_or(&0) {
            return Readiness::Drop;
        }
        if !self.goals.contains_key(&o.goal) {
            return if o.goal > *last_goal {
                Readiness::Wait
            } else {
                Readiness::Drop
            };
        }
        if !self.policy.waits() || !self.wait_for_learner {
            return Readiness::Go;
        }
        match self.needs(o) {
            Some(need) if need.wait && !self.covers(need.through) => Readiness::Wait,
            _ => Readiness::Go,
        }
    }

    /// The weights held trained just before and just after `at` (not at it).
    fn around(&self, at: Through) -> (Option<&Loaded>, Option<&Loaded>) {
        use std::ops::Bound::{Excluded, Unbounded};
        let before = self.weights.range(..at).next_back().map(|(_, l)| l);
        let after = self.weights.range((Excluded(at), Unbounded)).next();
        (before, after.map(|(_, l)| l))
    }

    /// Whether older weights `w` are ones lost on the way and asked for again: not held, and
    /// between the versions held before and after where they were trained through.
    fn fills_gap(&self, w: &Weights) -> bool {
        let at = through(w);
        if self.weights.contains_key(&at) {
            return false;
        }
        let (before, after) = self.around(at);
        before.is_none_or(|b| b.version < w.version) && after.is_some_and(|a| a.version > w.version)
    }

    /// Whether the weights taken for `need` are surely those the learner made for it: held
    /// for exactly `need`, or the newest held before it and the first held after it are
    /// consecutive versions (a learner's versions go up by one, so none came between them).
    /// Weights lost on the way (a router restart) leave a gap: the observation waits for
    /// them (the controller asks the learner's cache again) rather than fly on older ones.
    fn covers(&self, need: Through) -> bool {
        if self.weights.contains_key(&need) {
            return true;
        }
        match self.around(need) {
            (_, None) => false,
            (Some(before), Some(after)) => after.version == before.version + 1,
            // Nothing held before: the learner's first weights, or ones long gone.
            (None, Some(after)) => after.version <= 1,
        }
    }

    /// The weights an observation flies on, if any (its policy says which).
    fn needs(&self, o: &Observation) -> Option<Need> {
        let goal = self.goals.get(&o.goal)?;
        self.policy.needs(goal, o, self.weights_lag)
    }

    /// The policy's command for an observation of a known goal, on the newest weights held
    /// without a learner, else the newest of those trained no further than it needs.
    fn command(&mut self, o: &Observation) -> Option<JointCommand> {
        let goal = self.goals.get(&o.goal)?;
        let weights = if self.wait_for_learner {
            let need = self.policy.needs(goal, o, self.weights_lag);
            need.and_then(|need| {
                self.weights
                    .range(..=need.through)
                    .next_back()
                    .map(|(_, l)| l)
            })
        } else {
            self.weights.values().next_back()
        };
        let mut c = self
            .policy
            .command(goal, o, weights, self.wait_for_learner)?;
        // A network whose outputs overflow must not send the arm a NaN (the plant refuses it
        // and the loop waits for ever): the arm holds still instead.
        if c.values.iter().any(|v| !v.is_finite()) {
            self.held_still += 1;
            c.values.iter_mut().for_each(|v| *v = 0.0);
        }
        Some(c)
    }
}

enum Readiness {
    Go,
    Wait,
    Drop,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lander::Lander;
    use crate::policy::limit;
    use gannet_neural::{AreaFeature, Reach};
    use gannet_schema::{Header, Tolerance, Xi, SCHEMA_VERSION};

    fn reach() -> Reach {
        Reach {
            area: AreaFeature::Raw,
            hand: vec![0, 1, 2],
            context: vec![1, 2],
        }
    }

    fn cfg() -> ControllerConfig {
        ControllerConfig {
            policy: PolicyConfig::Reach(ReachPolicy {
                reach: reach(),
                explore_rad: 0.05,
                max_step_rad: 0.2,
                seed: 1,
            }),
            weights_lag: 2,
            learner_grace_s: 5.0,
            learner_stall_s: 30.0,
        }
    }

    fn goal(i: u32) -> Goal {
        Goal {
            header: Header::now(0),
            index: i,
            desired: Xi {
                x_px: 0.0,
                y_px: 0.0,
                area_px: 1000.0,
            },
            tolerance: Tolerance {
                centroid_px: 0.5,
                area_frac: 0.01,
            },
            max_steps: 5,
            scene: None,
            landing: None,
        }
    }

    fn obs(goal: u32, step: u32) -> Observation {
        Observation {
            header: Header::now(0),
            goal,
            step,
            frame: step * 10,
            settled: true,
            sim_time_s: 0.0,
            joints_rad: vec![0.0, 0.5, 1.0, 0.0, 0.0, 0.0],
            visible: true,
            touches_border: false,
            xi: Xi {
                x_px: 20.0,
                y_px: -10.0,
                area_px: 500.0,
            },
            velocities_rad_s: vec![],
            accelerations_rad_s2: vec![],
            edge: None,
            land_at_s: None,
            learn_every: 0,
        }
    }

    fn weights(version: u64, through: Option<u32>, net: Option<&Mlp>) -> Weights {
        Weights {
            header: Header {
                version: SCHEMA_VERSION,
                seq: 0,
                stamp_ns: 0,
            },
            version,
            trained_through_goal: through,
            trained_through_frame: None,
            samples: 0,
            net: net.map(|n| n.to_wire()),
            step_limit_rad: vec![0.1; 3],
            setpoint_limit: vec![1e3, 1e3, 1e3],
            cost: 0.0,
            observations: 0,
            missed_frames: 0,
            missed_goals: 0,
            epoch: 1,
            world: Default::default(),
        }
    }

    #[test]
    fn first_goals_explore_then_waits_for_the_lagged_weights() {
        let mut c = Controller::new(cfg());
        assert!(c.on_observation(obs(0, 0)).is_empty(), "no goal yet: wait");
        let cmds = c.on_goal(goal(0));
        assert_eq!(cmds.len(), 1);
        assert!(cmds[0].values.iter().all(|v| v.abs() <= 0.05));
        assert_eq!(cmds[0].step, 1);
        // Goal 2 needs weights trained through goal 0.
        c.on_goal(goal(1));
        c.on_goal(goal(2));
        assert!(c.on_observation(obs(2, 0)).is_empty());
        let net = Mlp::new(&[8, 4, 3], 0).unwrap();
        let cmds = c.on_weights(weights(1, Some(0), Some(&net))).unwrap();
        assert_eq!(cmds.len(), 1);
        // The network's output, scaled into the step limit.
        let mut want =
            net.eval(&reach().input(&obs(2, 0).xi, &goal(2).desired, &obs(2, 0).joints_rad));
        limit(&mut want, &[0.1; 3]);
        assert_eq!(cmds[0].values, want);
    }

    /// A landing controller that learns within goals every 4 frames, and the lander it
    /// should behave as (the lockstep loop's), with a landing goal of 12 ticks.
    fn landing() -> (Controller, Lander, impl Fn(u32) -> Goal) {
        let lander = crate::lander::test_config(0);
        let c = Controller::new(ControllerConfig {
            policy: PolicyConfig::Land(lander.clone()),
            ..cfg()
        });
        // Goals 0–2 are learned within, every 4 frames.
        let goal = |i| {
            let mut g = crate::lander::test_goal(i, 12);
            if let Some(l) = g.landing.as_mut() {
                l.learn_every = if i < 3 { 4 } else { 0 };
            }
            g
        };
        (c, Lander::new(lander), goal)
    }

    /// Frame `f` of landing goal `goal`: the disc growing as the arm comes closer.
    fn landing_obs(goal: u32, f: u32) -> Observation {
        let mut o = obs(goal, f);
        o.frame = f;
        o.settled = false;
        o.sim_time_s = 0.04 * f64::from(f);
        o.xi.area_px = 500.0 * (1.0 + 0.1 * f64::from(f)).powi(2);
        o.velocities_rad_s = vec![0.1; 6];
        o.accelerations_rad_s2 = vec![0.0; 6];
        o
    }

    /// Landing weights: no step or setpoint limit (the lander bounds its accelerations).
    fn within(version: u64, goal: u32, frame: Option<u32>, net: &Mlp) -> Weights {
        Weights {
            trained_through_frame: frame,
            step_limit_rad: vec![],
            setpoint_limit: vec![],
            ..weights(version, Some(goal), Some(net))
        }
    }

    #[test]
    fn learning_within_a_landing_goal_waits_on_its_frames_for_the_weights_trained_through_them() {
        let (mut c, mut lander, goal) = landing();
        let land = lander.cfg.land.clone();
        let nets: Vec<Mlp> = (0..3)
            .map(|s| Mlp::new(&[land.inputs(), 4, land.outputs()], s).unwrap())
            .collect();
        c.on_goal(goal(0));
        lander.on_goal(goal(0));
        let fly = |c: &mut Controller, lander: &mut Lander, g: u32, f: u32| {
            let cmds = c.on_observation(landing_obs(g, f));
            let want = lander
                .on_observation(&landing_obs(g, f))
                .map(|(c, _)| c.values);
            (cmds, want)
        };
        // Frames 0–3 explore without waiting.
        for f in 0..4 {
            let (cmds, want) = fly(&mut c, &mut lander, 0, f);
            assert_eq!(cmds.len(), 1, "frame {f}");
            assert_eq!(Some(cmds[0].values.clone()), want);
        }
        // Frame 4 waits for the weights trained through it, then flies on them.
        assert_eq!(c.awaited(), None, "nothing waits");
        assert!(c.on_observation(landing_obs(0, 4)).is_empty());
        assert_eq!(c.awaited(), Some((0, Some(4))));
        let cmds = c.on_weights(within(1, 0, Some(4), &nets[0])).unwrap();
        assert_eq!(c.awaited(), None);
        lander.set_network(Some(nets[0].clone()));
        let want = lander.on_observation(&landing_obs(0, 4)).unwrap().0.values;
        assert_eq!(cmds.len(), 1);
        assert_eq!(cmds[0].values, want, "on the weights through frame 4");
        // Frames 5–7 do not wait.
        for f in 5..8 {
            let (cmds, want) = fly(&mut c, &mut lander, 0, f);
            assert_eq!(Some(cmds[0].values.clone()), want, "frame {f}");
        }
        // Weights through frame 8 that came early wait for frame 8 (which takes them).
        c.on_weights(within(2, 0, Some(8), &nets[1])).unwrap();
        lander.set_network(Some(nets[1].clone()));
        for f in 8..12 {
            let (cmds, want) = fly(&mut c, &mut lander, 0, f);
            assert_eq!(Some(cmds[0].values.clone()), want, "frame {f}");
        }
        // The goal's last frame gets no command, and waits for nothing.
        assert!(c.on_observation(landing_obs(0, 12)).is_empty());
        // The weights of the whole goal come; goal 1 begins on the network goal 0 ended
        // with (through frame 8), as the lockstep loop does, and does not wait for them.
        c.on_weights(within(3, 0, None, &nets[2])).unwrap();
        c.on_goal(goal(1));
        lander.on_goal(goal(1));
        for f in 0..4 {
            let (cmds, want) = fly(&mut c, &mut lander, 1, f);
            assert_eq!(Some(cmds[0].values.clone()), want, "goal 1, frame {f}");
        }
        // Without a learner, frame 4 does not wait: it takes the newest weights.
        assert!(c.on_observation(landing_obs(1, 4)).is_empty());
        let cmds = c.set_learner_present(false);
        lander.set_network(Some(nets[2].clone()));
        assert_eq!(
            cmds[0].values,
            lander.on_observation(&landing_obs(1, 4)).unwrap().0.values
        );
    }

    #[test]
    fn a_foreign_step_limit_is_capped_and_an_overflowing_network_holds_still() {
        let mut c = Controller::new(cfg());
        let mut net = Mlp::new(&[8, 4, 3], 0).unwrap();
        // Outputs far beyond any step: the weights' own limit of 100 rad is not taken.
        net.params.iter_mut().for_each(|p| *p = 50.0);
        let mut w = weights(1, Some(0), Some(&net));
        w.step_limit_rad = vec![100.0; 3];
        c.on_weights(w).unwrap();
        c.on_goal(goal(2));
        let cmds = c.on_observation(obs(2, 0));
        assert_eq!(cmds.len(), 1);
        let big = cmds[0].values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(big <= 0.2 + 1e-12, "{:?}", cmds[0].values);
        // Finite weights whose outputs overflow: the arm holds still, and it is counted.
        net.params.iter_mut().for_each(|p| *p = 1e308);
        c.on_weights(weights(2, Some(1), Some(&net))).unwrap();
        c.on_goal(goal(3));
        let cmds = c.on_observation(obs(3, 0));
        assert_eq!(cmds.len(), 1);
        assert!(
            cmds[0].values.iter().all(|v| *v == 0.0),
            "{:?}",
            cmds[0].values
        );
        assert_eq!(c.held_still, 1);
    }

    #[test]
    fn a_new_learner_incarnation_is_followed_only_after_a_learner_appears() {
        let mut c = Controller::new(cfg());
        let net = Mlp::new(&[8, 4, 3], 0).unwrap();
        c.on_weights(weights(40, Some(10), Some(&net))).unwrap();
        // Another incarnation's weights, while the learner followed is still there: refused.
        let other = |v, g| Weights {
            epoch: 2,
            ..weights(v, Some(g), Some(&net))
        };
        assert!(matches!(
            c.on_weights(other(0, 0)),
            Err(Rejected::OtherEpoch { have: 1, got: 2 })
        ));
        // The learner restarted afresh (its token appeared again): its versions from 0 are
        // taken, and only its weights fly.
        c.learner_appeared();
        c.on_weights(other(0, 0)).unwrap();
        assert_eq!(c.weights_version(), Some(0));
        c.on_goal(goal(2));
        assert_eq!(
            c.on_observation(obs(2, 0)).len(),
            1,
            "on the new learner's goal-0 weights"
        );
        assert!(matches!(
            c.on_weights(weights(41, Some(11), Some(&net))),
            Err(Rejected::OtherEpoch { have: 2, got: 1 })
        ));
    }

    #[test]
    fn a_version_far_ahead_is_refused_and_learning_goes_on() {
        let mut c = Controller::new(cfg());
        let net = Mlp::new(&[8, 4, 3], 0).unwrap();
        c.on_weights(weights(5, Some(0), Some(&net))).unwrap();
        assert!(matches!(
            c.on_weights(weights(u64::MAX, Some(1), Some(&net))),
            Err(Rejected::FarAhead { have: 5, .. })
        ));
        assert_eq!(c.weights_version(), Some(5));
        c.on_weights(weights(6, Some(1), Some(&net))).unwrap();
        assert_eq!(
            c.weights_version(),
            Some(6),
            "the real learner's next weights are taken"
        );
    }

    #[test]
    fn an_observation_far_ahead_of_the_goals_is_refused_and_blocks_nothing() {
        let mut c = Controller::new(cfg());
        c.on_goal(goal(0));
        assert!(c.on_observation(obs(4_000_000_000, 0)).is_empty());
        assert!(c.on_observation(obs(2, 0)).is_empty());
        assert_eq!(c.refused_ahead, 2);
        // The next goal's frame waits for its goal; the current goal's is served at once.
        assert!(c.on_observation(obs(1, 0)).is_empty());
        assert_eq!(c.refused_ahead, 2);
        let cmds = c.on_goal(goal(1));
        assert_eq!(cmds.len(), 1, "goal 1's frame, once its goal came");
        assert_eq!(c.on_observation(obs(1, 1)).len(), 1);
        // Replays (after a restart or a re-ask) are taken once; a goal beyond the next is
        // refused and blocks nothing.
        assert!(c.on_observation(obs(1, 1)).is_empty());
        assert!(c.on_observation(obs(1, 0)).is_empty());
        assert!(c.on_goal(goal(1)).is_empty() && c.on_goal(goal(0)).is_empty());
        assert_eq!(c.stale, 4);
        assert!(c.on_goal(goal(1_000_000_000)).is_empty());
        assert_eq!((c.refused_ahead, c.newest_goal()), (3, Some(1)));
        // A frame of the goal far ahead of the last taken would leave every later one stale.
        let mut far = obs(1, 3);
        far.frame = 20 + gannet_schema::MAX_FRAMES_AHEAD + 1;
        assert!(c.on_observation(far).is_empty());
        assert_eq!(c.refused_ahead, 4);
        assert_eq!(c.on_observation(obs(1, 2)).len(), 1);
    }

    #[test]
    fn weights_lost_on_the_way_are_waited_for_not_flown_around() {
        let mut c = Controller::new(cfg());
        let (n1, n2, n3) = (
            Mlp::new(&[8, 4, 3], 1).unwrap(),
            Mlp::new(&[8, 4, 3], 2).unwrap(),
            Mlp::new(&[8, 4, 3], 3).unwrap(),
        );
        c.on_weights(weights(1, Some(0), Some(&n1))).unwrap();
        // Version 2 (through goal 1) is lost; version 3 (through goal 2) comes.
        c.on_weights(weights(3, Some(2), Some(&n3))).unwrap();
        for g in 0..=3 {
            c.on_goal(goal(g));
        }
        assert!(
            c.on_observation(obs(3, 0)).is_empty(),
            "goal 3 flies on goal 1's weights, not goal 0's"
        );
        assert_eq!(c.awaited(), Some((1, None)));
        // Asked for again, they fill the gap (and older ones than that are still refused).
        let cmds = c.on_weights(weights(2, Some(1), Some(&n2))).unwrap();
        assert_eq!(cmds.len(), 1);
        let o = obs(3, 0);
        let mut want = n2.eval(&reach().input(&o.xi, &goal(3).desired, &o.joints_rad));
        limit(&mut want, &[0.1; 3]);
        assert_eq!(cmds[0].values, want);
        assert_eq!(c.weights_version(), Some(3));
        assert!(matches!(
            c.on_weights(weights(2, Some(1), Some(&n2))),
            Err(Rejected::Older { .. })
        ));
    }

    #[test]
    fn without_a_learner_goals_run_on_the_newest_weights() {
        let mut c = Controller::new(cfg());
        let net = Mlp::new(&[8, 4, 3], 0).unwrap();
        c.on_weights(weights(1, Some(0), Some(&net))).unwrap();
        c.on_goal(goal(9));
        assert!(
            c.on_observation(obs(9, 0)).is_empty(),
            "goal 9 waits for the weights of goal 7 while a learner is there"
        );
        assert_eq!(c.awaited(), Some((7, None)), "the whole of goal 7");
        let cmds = c.set_learner_present(false);
        assert_eq!(c.awaited(), None);
        assert_eq!(cmds.len(), 1, "the learner went: the waiting step goes on");
        let mut want =
            net.eval(&reach().input(&obs(9, 0).xi, &goal(9).desired, &obs(9, 0).joints_rad));
        limit(&mut want, &[0.1; 3]);
        assert_eq!(
            cmds[0].values, want,
            "on the last weights, not a random move"
        );
        // Back again: the next goal waits for its weights once more.
        assert!(c.set_learner_present(true).is_empty());
        // An observation of a goal not yet known waits for its goal, not for weights.
        assert!(c.on_observation(obs(10, 0)).is_empty());
        assert_eq!(c.awaited(), None);
        assert!(c.on_goal(goal(10)).is_empty(), "and then for its weights");
        assert_eq!(c.awaited(), Some((8, None)));
    }

    #[test]
    fn bad_weights_are_refused_and_the_old_kept() {
        let mut c = Controller::new(cfg());
        let net = Mlp::new(&[8, 4, 3], 0).unwrap();
        c.on_weights(weights(1, Some(0), Some(&net))).unwrap();
        let wrong = Mlp::new(&[7, 4, 3], 0).unwrap();
        assert!(matches!(
            c.on_weights(weights(2, Some(1), Some(&wrong))),
            Err(Rejected::Shape(_))
        ));
        let mut nan = weights(3, Some(1), Some(&net));
        nan.net.as_mut().unwrap().params[0] = f64::NAN;
        assert!(matches!(c.on_weights(nan), Err(Rejected::Shape(_))));
        assert!(matches!(
            c.on_weights(weights(0, Some(1), Some(&net))),
            Err(Rejected::Older { .. })
        ));
        assert_eq!(
            c.on_weights(weights(1, Some(0), Some(&net))),
            Ok(vec![]),
            "a repeat is no news"
        );
        assert_eq!(c.weights_version(), Some(1));
    }

    #[test]
    fn no_command_once_the_goal_is_over() {
        let mut c = Controller::new(cfg());
        c.on_goal(goal(0));
        let mut o = obs(0, 5);
        assert!(c.on_observation(o.clone()).is_empty(), "max steps reached");
        o.step = 1;
        o.xi = goal(0).desired;
        assert!(c.on_observation(o).is_empty(), "within tolerance");
    }

    #[test]
    fn limit_keeps_direction() {
        let mut d = vec![0.4, -0.1, 0.05];
        limit(&mut d, &[0.2, 0.2, 0.2]);
        assert!((d[0] - 0.2).abs() < 1e-12 && (d[1] + 0.05).abs() < 1e-12);
    }
}
