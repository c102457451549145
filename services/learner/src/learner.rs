//! The learner's shell, pure: observations in, goal by goal, to its setup's [`Retrainer`];
//! versioned weights out. It owns what every setup shares — where a goal ends (the first
//! observation of the next), replays and gaps, the version and the goals the weights stand
//! for, the state that survives a restart — and learning within a goal still being flown,
//! when the retrainer asks for it.

use serde::{Deserialize, Serialize};

use crate::change::Surprise;
use crate::landing::{LandLearner, LandLearnerConfig};
use crate::reaching::{ReachLearner, ReachLearnerConfig};
use crate::retrain::{Kept, Retrain, Retrainer};
use gannet_schema::{Header, Observation, Weights};

/// Which setup's retrainer the learner runs, with its configuration.
#[derive(Debug, Clone)]
pub enum LearnerConfig {
    Reach(ReachLearnerConfig),
    Land(LandLearnerConfig),
}

impl LearnerConfig {
    /// Whose state a learner of this configuration keeps, on `robot`.
    pub fn identity(&self, robot: &str) -> gannet_store::Identity {
        let (setup, seed) = match self {
            Self::Reach(c) => ("reach", c.seed),
            Self::Land(c) => ("land", c.seed),
        };
        gannet_store::Identity::new(robot, setup, seed, &format!("{self:?}"))
    }

    /// The retrainer this configuration describes.
    pub fn retrainer(self) -> Box<dyn Retrainer> {
        match self {
            Self::Reach(c) => Box::new(ReachLearner::new(c)),
            Self::Land(c) => Box::new(LandLearner::new(c)),
        }
    }
}

/// What survives a restart.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LearnerState {
    /// The setup that learned it ([`Retrainer::setup`]); a learner refuses another's.
    pub setup: String,
    pub kept: Kept,
    pub version: u64,
    pub trained_through_goal: Option<u32>,
    /// Observations of the goals learned so far (through `trained_through_goal`), over the
    /// learner's whole life, each counted once however often it was replayed.
    pub observations: u64,
    /// Observations of those goals that never arrived: gaps in the frame numbers of a goal
    /// (each goal's frames are numbered from 0).
    pub missed_frames: u64,
    /// Goals that never arrived at all (gaps in the goal numbers).
    pub missed_goals: u64,
    /// What the retrainer keeps beside the samples ([`Retrainer::memory`]).
    pub memory: Vec<u8>,
    /// This learner's incarnation ([`Weights::epoch`]): 0 until the service chooses one for
    /// a learner that starts afresh.
    pub epoch: u64,
}

/// Why a saved state cannot be resumed by this learner.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Mismatch {
    #[error("the saved state is a {saved} learner's, and this learner is a {this} learner")]
    Setup { saved: String, this: String },
    #[error("the saved state's bins are laid out for other settings (of the bins or the arm)")]
    Bins,
    #[error("the saved state's memory does not decode: {0}")]
    Memory(String),
}

/// Goals an observation may lie ahead of the last one taken in: a learner that comes back
/// after a long absence skips many goals, but no loop runs this far ahead of it.
pub const MAX_GOALS_AHEAD: u32 = 100_000;

pub use gannet_schema::MAX_FRAMES_AHEAD;

/// The goal whose observations are coming in.
#[derive(Debug)]
struct Current {
    goal: u32,
    frames: Vec<Observation>,
    /// Frames of this goal that never arrived.
    missed_frames: u64,
    /// Goals that never arrived between the one before and this one.
    missed_goals: u64,
}

#[derive(Debug)]
pub struct Learner {
    pub state: LearnerState,
    retrainer: Box<dyn Retrainer>,
    current: Option<Current>,
    /// (goal, frame) of the last observation taken in; `u32::MAX` as the frame stands for
    /// "the whole goal", after a resume.
    last: Option<(u32, u32)>,
    /// (goal, frame) of the last retrain within a goal, so a frame is not learned twice.
    within: Option<(u32, u32)>,
    /// Observations refused as further ahead than [`MAX_GOALS_AHEAD`] or
    /// [`MAX_FRAMES_AHEAD`]: counted, and nothing of them reaches the state.
    pub refused: u64,
    refusals: gannet_bus::throttle::Throttle,
}

impl Learner {
    /// A learner of `cfg`'s setup, afresh or going on from `state`.
    pub fn new(cfg: LearnerConfig, state: Option<LearnerState>) -> Result<Self, Mismatch> {
        let mut retrainer = cfg.retrainer();
        let state = match state {
            Some(s) => {
                if s.setup != retrainer.setup() {
                    return Err(Mismatch::Setup {
                        saved: s.setup,
                        this: retrainer.setup().into(),
                    });
                }
                if s.kept.bins.axes != retrainer.new_bins().axes {
                    return Err(Mismatch::Bins);
                }
                retrainer
                    .resume(s.kept.net.as_ref(), &s.memory)
                    .map_err(Mismatch::Memory)?;
                s
            }
            None => LearnerState {
                setup: retrainer.setup().into(),
                kept: Kept {
                    bins: retrainer.new_bins(),
                    net: None,
                    last_cost: f64::NAN,
                },
                version: 0,
                trained_through_goal: None,
                observations: 0,
                missed_frames: 0,
                missed_goals: 0,
                memory: retrainer.memory(),
                epoch: 0,
            },
        };
        let last = state.trained_through_goal.map(|g| (g, u32::MAX));
        Ok(Self {
            state,
            retrainer,
            current: None,
            last,
            within: None,
            refused: 0,
            refusals: Default::default(),
        })
    }

    /// Takes one observation. When it is the first of a new goal, the previous goal is over
    /// and is returned with its frames, for [`Learner::learn`]. An observation at or before the
    /// last one taken in is a replay (history after a restart, a recovered duplicate) and is
    /// ignored; a gap in the goal or frame numbers is counted as missed.
    pub fn on_observation(&mut self, o: Observation) -> Option<(u32, Vec<Observation>)> {
        let at = (o.goal, o.frame);
        if self.last.is_some_and(|last| at <= last) {
            return None;
        }
        let (missed_goals, missed_frames) = match self.last {
            None => (o.goal, o.frame),
            Some((g, f)) if g == o.goal => (0, o.frame - f - 1),
            Some((g, _)) => (o.goal - g - 1, o.frame),
        };
        if missed_goals > MAX_GOALS_AHEAD || missed_frames > MAX_FRAMES_AHEAD {
            self.refused += 1;
            if let Some(held) = self.refusals.check(std::time::Instant::now()) {
                tracing::warn!(
                    goal = o.goal,
                    frame = o.frame,
                    refused = self.refused,
                    held_back = held,
                    "learner refused an observation too far ahead of the last one"
                );
            }
            return None;
        }
        if missed_goals > 0 || missed_frames > 0 {
            tracing::warn!(
                goal = o.goal,
                frame = o.frame,
                missed_goals,
                missed_frames,
                "learner: observations missing before this one"
            );
        }
        self.last = Some(at);
        // The counts enter the state with their goal, when it is learned (and saved), so a
        // resumed learner that replays the goal does not count it twice.
        match &mut self.current {
            Some(c) if c.goal == o.goal => {
                c.frames.push(o);
                c.missed_frames += u64::from(missed_frames);
                None
            }
            _ => {
                let next = Current {
                    goal: o.goal,
                    frames: vec![o],
                    missed_frames: u64::from(missed_frames),
                    missed_goals: u64::from(missed_goals),
                };
                let done = self.current.replace(next)?;
                self.state.observations += done.frames.len() as u64;
                self.state.missed_frames += done.missed_frames;
                self.state.missed_goals += done.missed_goals;
                Some((done.goal, done.frames))
            }
        }
    }

    /// Goals before the current one that never arrived (they were lost, or came while this
    /// learner was down and are gone from vision's cache) will never be learned. Declares the
    /// weights trained through the goal before the current one, so that a controller waiting
    /// for the weights of those goals goes on; `None` when nothing is missing. Call it after
    /// learning the goal [`Learner::on_observation`] returned, if any.
    pub fn close_missing(&mut self) -> Option<Weights> {
        let through = self.current.as_ref()?.goal.checked_sub(1)?;
        if self.state.trained_through_goal >= Some(through) {
            return None;
        }
        tracing::warn!(
            through,
            had = ?self.state.trained_through_goal,
            "learner: goals never arrived; the weights stand for them"
        );
        self.state.trained_through_goal = Some(through);
        self.state.version += 1;
        Some(self.weights())
    }

    /// A finished goal goes to the retrainer; returns the new weights.
    pub fn learn(&mut self, goal: u32, frames: &[Observation]) -> (Weights, Retrain) {
        let retrain = self.retrainer.learn(&mut self.state.kept, goal, frames);
        self.state.memory = self.retrainer.memory();
        self.state.version += 1;
        self.state.trained_through_goal = self.state.trained_through_goal.max(Some(goal));
        (self.weights(), retrain)
    }

    /// Learning within a goal: when the frame taken in last is one the retrainer retrains on
    /// ([`Learner::within_due`]), retrains on the samples kept and the goal's frames so far,
    /// and returns those weights, trained through that frame. The goal's samples are kept
    /// only when it is over ([`Learner::learn`]).
    pub fn learn_within(&mut self) -> Option<(Weights, Retrain)> {
        let (at, tau_d) = self.within_due()?;
        self.within = Some(at);
        let current = self.current.as_ref()?;
        let net =
            self.retrainer
                .learn_within(&self.state.kept, current.goal, &current.frames, tau_d)?;
        self.state.version += 1;
        let samples = self.state.kept.bins.len();
        let retrain = Retrain {
            goal: current.goal,
            surprise: Surprise::default(),
            changed: false,
            frames: current.frames.len(),
            pairs: 0,
            samples,
            cost: self.state.kept.last_cost,
            iterations: 0,
        };
        tracing::debug!(
            goal = current.goal,
            frame = at.1,
            frames = current.frames.len(),
            samples,
            version = self.state.version,
            "learner: retrained within the goal"
        );
        Some((
            Weights {
                trained_through_goal: Some(at.0),
                trained_through_frame: Some(at.1),
                net: Some(net.to_wire()),
                ..self.weights()
            },
            retrain,
        ))
    }

    /// Whether [`Learner::learn_within`] would retrain now: the (goal, frame) it would train
    /// through, and that goal's τd.
    pub fn within_due(&self) -> Option<((u32, u32), f64)> {
        let current = self.current.as_ref()?;
        let at = (current.goal, current.frames.last()?.frame);
        if self.within >= Some(at) {
            return None;
        }
        let tau_d = self.retrainer.within_due(current.goal, &current.frames)?;
        Some((at, tau_d))
    }

    /// The current weights as a message.
    pub fn weights(&self) -> Weights {
        let s = &self.state;
        let limits = self.retrainer.limits(&s.kept);
        Weights {
            header: Header::now(0),
            version: s.version,
            trained_through_goal: s.trained_through_goal,
            trained_through_frame: None,
            samples: s.kept.bins.len() as u32,
            net: if self.retrainer.withholds(&s.kept) {
                None
            } else {
                s.kept.net.clone()
            },
            step_limit_rad: limits.step_limit_rad,
            setpoint_limit: limits.setpoint_limit,
            cost: if s.kept.last_cost.is_finite() {
                s.kept.last_cost
            } else {
                0.0
            },
            observations: s.observations,
            missed_frames: s.missed_frames,
            missed_goals: s.missed_goals,
            epoch: s.epoch,
            world: self.retrainer.world(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reaching::{BinKey, SetpointLimit, StepLimit};
    use gannet_neural::{AreaFeature, BinAxis, Mlp, Reach, TrainConfig};
    use gannet_schema::{World, Xi};

    fn cfg() -> LearnerConfig {
        LearnerConfig::Reach(reach_cfg())
    }

    fn reach_cfg() -> ReachLearnerConfig {
        let reach = Reach {
            area: AreaFeature::InvSqrt,
            hand: vec![0, 1, 2],
            context: vec![1, 2],
        };
        ReachLearnerConfig {
            bins: reach.default_bins(64, 64, &[(-3.0, 3.0), (-3.0, 3.0)], 8, 8, 8),
            reach,
            hidden: 6,
            difference: true,
            key: BinKey::StartAndEnd { parts: 4 },
            max_samples: 1000,
            pairs_per_goal: 50,
            train_samples: 500,
            surprise: crate::change::Thresholds {
                mean: 30.0,
                median: 60.0,
                median_alone: 0.0,
                askew_deg: 0.0,
                askew_lasting_deg: 0.0,
                turned_ratio: 0.0,
                turned_ratio_loose: 0.0,
                turned_map_deg: 0.0,
                surprise_turned: 0.0,
            },
            train: TrainConfig {
                max_iters: 5,
                ..TrainConfig::default()
            },
            after_change_goals: 0,
            after_change_iters: 5,
            fine_after_change_goals: 0,
            min_spread: 0.0,
            late_decay: crate::reaching::LateDecay {
                weight_decay: 0.0,
                decay_samples: 0.0,
            },
            step_limit: StepLimit {
                min_rad: 0.01,
                growth: 1.5,
                max_rad: 1.0,
            },
            setpoint_limit: SetpointLimit {
                growth: 1.5,
                min: vec![1.0, 1.0, 1e-4],
            },
            seed: 1,
        }
    }

    fn obs(goal: u32, frame: u32) -> Observation {
        let t = f64::from(frame);
        Observation {
            header: Header::now(0),
            goal,
            step: frame / 5,
            frame,
            settled: frame % 5 == 4,
            sim_time_s: t,
            joints_rad: vec![0.01 * t, 0.5 + 0.02 * t, 1.0 - 0.01 * t, 0.0, 0.0, 0.0],
            visible: true,
            touches_border: frame == 3,
            xi: Xi {
                x_px: 10.0 - t,
                y_px: 2.0 * t,
                area_px: 300.0 + 10.0 * t,
            },
            velocities_rad_s: vec![],
            accelerations_rad_s2: vec![],
            edge: None,
            land_at_s: None,
            learn_every: 0,
        }
    }

    fn land_cfg() -> LearnerConfig {
        LearnerConfig::Land(land_learner_cfg())
    }

    fn land_learner_cfg() -> LandLearnerConfig {
        let axis = |input| BinAxis {
            input,
            lo: -2.0,
            hi: 2.0,
            parts: 8,
            log: false,
        };
        LandLearnerConfig {
            land: gannet_neural::Land {
                hand: vec![0, 1, 2],
                context: vec![],
                n: 2,
                window: 3,
                order: 2,
            },
            hidden: 5,
            bins: vec![axis(0), axis(1), axis(2)],
            max_samples: 100,
            train: TrainConfig {
                max_iters: 3,
                ..TrainConfig::default()
            },
            train_clean_iters: 3,
            within_work: 0,
            smooth: 0,
            smooth_clean: 0,
            clean_above: 2.0,
            relabel: 2.0,
            seed: 1,
        }
    }

    /// A landing goal's frames: the disc grows and drifts as the hand joints move.
    fn land_frames(goal: u32) -> Vec<Observation> {
        (0..12)
            .map(|f| {
                let t = 0.04 * f64::from(f);
                let mut o = obs(goal, f);
                o.sim_time_s = t;
                o.settled = true;
                o.touches_border = false;
                o.xi.area_px = 300.0 * (1.0 + t).powi(2);
                o.velocities_rad_s = vec![0.1, 0.2 * t, -0.1, 0.0, 0.0, 0.0];
                o.accelerations_rad_s2 = vec![0.0, 0.2, 0.05 * f64::from(f % 3), 0.0, 0.0, 0.0];
                o
            })
            .collect()
    }

    #[test]
    fn within_a_landing_goal_it_retrains_every_so_many_frames_and_keeps_the_samples_for_its_end() {
        let mut l = Learner::new(land_cfg(), None).unwrap();
        // The same learner, learning after each goal only.
        let mut whole = Learner::new(land_cfg(), None).unwrap();
        // Goal 0 whole, then goals 1 and 2, frames 0–10, landing at frame 10 (t = 0.4 s);
        // goal 1 learned within every 2 frames, goal 2 not.
        let mut frames = land_frames(0);
        for (g, every) in [(1, 2), (2, 0)] {
            frames.extend(land_frames(g).into_iter().take(11).map(|mut o| {
                o.land_at_s = Some(0.4);
                o.learn_every = every;
                o
            }));
        }
        let mut within = Vec::new();
        let (mut kept, mut last_net) = (None, None);
        for o in frames {
            if let Some((g, done)) = l.on_observation(o.clone()) {
                last_net = l.learn(g, &done).0.net;
                kept = Some(l.state.kept.bins.len());
                // The networks learned whole go on as if there were no retrains within.
                let (g2, done2) = whole.on_observation(o.clone()).unwrap();
                assert_eq!(last_net, whole.learn(g2, &done2).0.net, "goal {g}");
            } else {
                whole.on_observation(o.clone());
            }
            if let Some((w, r)) = l.learn_within() {
                assert!(w.net.is_some() && r.samples >= kept.unwrap(), "{r:?}");
                assert_eq!(w.version, l.state.version);
                within.push((w.trained_through_goal, w.trained_through_frame));
                assert_eq!(r.frames as u32, o.frame + 1, "the goal's frames so far");
                assert_ne!(w.net, last_net, "a retrain");
                assert!(
                    l.state.kept.bins.samples().all(|s| s.goal < o.goal),
                    "a goal's samples are kept only when it is over"
                );
                last_net = w.net.clone();
            }
            // A frame taken twice is retrained on once.
            assert!(l.on_observation(o).is_none());
            assert!(l.learn_within().is_none());
        }
        // Goal 0's frames carry no τd: it is learned only when it is over. Goal 1 is retrained
        // on at frames 2, 4, 6 and 8; frame 10 is its last, at τd, which nothing flies after.
        // Goal 2 is past the goals learned within.
        let f = |f| (Some(1), Some(f));
        assert_eq!(within, [f(2), f(4), f(6), f(8)]);
        assert_eq!(Some(l.state.kept.bins.len()), kept);
        assert_eq!(l.state.trained_through_goal, Some(1));
    }

    #[test]
    fn weights_carry_no_network_while_two_goals_samples_move_the_hand_along_one_line() {
        // `obs` moves every hand joint in proportion to the frame: all moves on one line. Each
        // goal starts elsewhere in the image, so that its samples take bins of their own.
        let line = |g| {
            (0..20)
                .map(|f| {
                    let mut o = obs(g, f);
                    o.xi.x_px += 20.0 * f64::from(g);
                    o
                })
                .collect::<Vec<_>>()
        };
        // A goal whose hand turns along a curve: its moves span all three joints.
        let curve = |g| {
            (0..20)
                .map(|f| {
                    let t = f64::from(f);
                    let mut o = line(g)[f as usize].clone();
                    o.joints_rad[..3].copy_from_slice(&[0.01 * t, 0.002 * t * t, 0.05 * t.sin()]);
                    o
                })
                .collect::<Vec<_>>()
        };
        let sent = |min_spread, second: &[Observation]| {
            let mut cfg = reach_cfg();
            cfg.min_spread = min_spread;
            let mut l = Learner::new(LearnerConfig::Reach(cfg), None).unwrap();
            let (first, _) = l.learn(0, &line(0));
            let (w, _) = l.learn(1, second);
            assert!(
                l.state.kept.net.is_some(),
                "the network is kept and trained on"
            );
            (
                first.net.is_some(),
                w.net.is_some(),
                l.weights().net.is_some(),
            )
        };
        // One goal's samples are not judged; two goals on one line are.
        assert_eq!(sent(0.01, &line(1)), (true, false, false));
        assert_eq!(sent(0.01, &curve(1)), (true, true, true));
        assert_eq!(sent(0.0, &line(1)), (true, true, true), "0: never");
    }

    #[test]
    fn a_landing_learner_keeps_its_samples_in_its_state_and_resumes_them() {
        let mut l = Learner::new(land_cfg(), None).unwrap();
        let (w, r) = l.learn(0, &land_frames(0));
        assert!(r.samples > 0 && w.net.is_some(), "{r:?}");
        assert_eq!(w.trained_through_goal, Some(0));
        assert_eq!(l.state.kept.bins.len(), r.samples);
        let dir = std::env::temp_dir().join(format!("gannet-land-state-{}", std::process::id()));
        let id = land_cfg().identity("r1");
        crate::store::save(&dir, &id, &l.state).unwrap();
        let back = crate::store::load_for(&dir, &id).unwrap().unwrap();
        std::fs::remove_dir_all(&dir).ok();
        let mut resumed = Learner::new(land_cfg(), Some(back)).unwrap();
        assert_eq!(resumed.state.kept.bins.len(), r.samples);
        let (w2, r2) = resumed.learn(1, &land_frames(1));
        assert!(r2.samples >= r.samples, "{r2:?}");
        assert_eq!(w2.trained_through_goal, Some(1));
        assert_eq!(w2.version, w.version + 1);
        // The states of one setup are refused by the other's learner, by name, and a state
        // whose bins are laid out otherwise by its own.
        let reach_state = Learner::new(cfg(), None).unwrap().state;
        assert!(matches!(
            Learner::new(land_cfg(), Some(reach_state.clone())),
            Err(Mismatch::Setup { .. })
        ));
        assert!(matches!(
            Learner::new(cfg(), Some(resumed.state.clone())),
            Err(Mismatch::Setup { .. })
        ));
        let mut other = reach_cfg();
        other.bins[0].parts += 1;
        assert!(matches!(
            Learner::new(LearnerConfig::Reach(other), Some(reach_state)),
            Err(Mismatch::Bins)
        ));
        // A landing network's weights carry no step limit, and its training cost.
        assert!(w2.step_limit_rad.is_empty() && w2.cost > 0.0, "{w2:?}");
    }

    #[test]
    fn a_goal_ends_with_the_first_frame_of_the_next_and_becomes_samples() {
        let mut l = Learner::new(cfg(), None).unwrap();
        for f in 0..10 {
            assert!(l.on_observation(obs(0, f)).is_none());
        }
        let (goal, frames) = l.on_observation(obs(1, 0)).unwrap();
        assert_eq!((goal, frames.len()), (0, 10));
        let (w, r) = l.learn(goal, &frames);
        // 9 usable frames (one touches the border): 36 pairs, all offered.
        assert_eq!(r.pairs, 36);
        assert!(r.samples > 0 && r.samples <= 36);
        assert_eq!(w.trained_through_goal, Some(0));
        assert_eq!(w.version, 1);
        let net = Mlp::from_wire(w.net.as_ref().unwrap()).unwrap();
        assert_eq!(net.difference_inputs, vec![3, 4, 5]);
        // Every sample's target is the hand rotation between its two frames.
        for s in l.state.kept.bins.samples() {
            assert_eq!(s.output.len(), 3);
            assert!((s.output[1] - 2.0 * s.output[0]).abs() < 1e-12, "{s:?}");
        }
    }

    /// Goal `goal`'s frames in a world where the image moves with the joints by `turn`
    /// (radians of camera turn): a seeded wander of the hand joints.
    fn world(goal: u32, turn: f64) -> Vec<Observation> {
        let mut q = [
            0.3 * (f64::from(goal) * 1.7).sin(),
            0.5 + 0.3 * (f64::from(goal) * 0.9).cos(),
            1.0 + 0.2 * (f64::from(goal) * 2.3).sin(),
        ];
        (0..10)
            .map(|f| {
                let k = f64::from(goal * 10 + f);
                q[0] += 0.05 * (k * 0.77).sin();
                q[1] += 0.05 * (k * 1.31).cos();
                q[2] += 0.03 * (k * 0.53).sin();
                let (x, y) = (40.0 * q[0] - 10.0 * q[2], 30.0 * q[1] + 5.0 * q[0]);
                let (c, s) = (turn.cos(), turn.sin());
                let mut o = obs(goal, f);
                o.touches_border = false;
                o.joints_rad = vec![q[0], q[1], q[2], 0.0, 0.0, 0.0];
                o.xi = Xi {
                    x_px: c * x - s * y,
                    y_px: s * x + c * y,
                    area_px: 400.0 * (1.0 + 0.5 * q[2]),
                };
                o
            })
            .collect()
    }

    #[test]
    fn the_late_decay_takes_over_where_it_is_the_weaker() {
        // Weights (and the cost) after 12 goals, with the late decay (w, n) or without it.
        let trained = |late: (f64, f64), train_samples: usize| {
            let mut c = reach_cfg();
            c.train.weight_decay = 0.05;
            c.train.decay_samples = 1000.0;
            c.train_samples = train_samples;
            c.late_decay = crate::reaching::LateDecay {
                weight_decay: late.0,
                decay_samples: late.1,
            };
            let mut l = Learner::new(LearnerConfig::Reach(c), None).unwrap();
            let mut r = None;
            for g in 0..12 {
                r = Some(l.learn(g, &world(g, 0.0)));
            }
            let (w, r) = r.unwrap();
            (
                w.net.unwrap().params,
                r.samples,
                l.state.kept.bins.samples().count(),
                r.cost,
            )
        };
        let off = (0.0, 0.0);
        // All kept samples fitted: the same λ either way, and the same weights.
        let (a, b) = (trained(off, 1000), trained((0.05, 1000.0), 1000));
        assert_eq!(a.1, a.2);
        assert_eq!(a.0, b.0);
        // 10 of the kept fitted: reckoned on the kept, the late decay is the weaker and is
        // taken: the weights grow, and the cost falls.
        let (a, b) = (trained(off, 10), trained((0.05, 1000.0), 10));
        assert!(a.1 == 10 && a.2 > 30, "{} of {}", a.1, a.2);
        let norm = |p: &[f64]| p.iter().map(|v| v * v).sum::<f64>();
        assert!(norm(&b.0) > norm(&a.0), "{} {}", norm(&b.0), norm(&a.0));
        assert!(b.3 < a.3, "{} {}", b.3, a.3);
        // A late decay stronger than the training's is not taken.
        assert_eq!(trained((1.0, 1000.0), 10).0, a.0);
    }

    #[test]
    fn a_surprising_goal_waits_out_of_the_bins_until_the_next_says_the_world_changed() {
        let mut c = reach_cfg();
        c.train.max_iters = 60;
        let mut l = Learner::new(LearnerConfig::Reach(c), None).unwrap();
        for g in 0..20 {
            let (_, r) = l.learn(g, &world(g, 0.0));
            assert!(!r.changed, "goal {g}: {r:?}");
        }
        let kept = |l: &Learner| l.state.kept.bins.samples().count();
        // The camera turns by 45° at goal 20, well within what was the old detector's settling
        // time: the first goal surprises, and its samples are held back.
        // How surprised the network usually is by a new goal.
        let usual = |l: &Learner| {
            let m: crate::reaching::ReachMemory = postcard::from_bytes(&l.state.memory).unwrap();
            m.change.usual().unwrap().mean
        };
        assert_eq!(l.weights().world, World::default());
        let before = kept(&l);
        let u = usual(&l);
        let (_, r) = l.learn(20, &world(20, 0.8));
        assert!(r.surprise.mean > 30.0 * u && !r.changed, "{r:?}");
        assert_eq!(kept(&l), before, "the surprising goal's samples wait");
        // The second surprises too (judged by a network that has not learnt from the first):
        // the world changed, the old samples go and both goals' samples are kept.
        let (_, r) = l.learn(21, &world(21, 0.8));
        assert!(r.surprise.mean > 30.0 * u && r.changed, "{r:?}");
        let goals: std::collections::BTreeSet<u32> =
            l.state.kept.bins.samples().map(|s| s.goal).collect();
        assert_eq!(goals, [20, 21].into());
        // The weights say so: one change, the world from goal 20.
        let found = World {
            changes: 1,
            from_goal: 20,
            new_ground: 0,
        };
        assert_eq!(l.weights().world, found);
        // An outlier in a world that stays: held for a goal, then kept with the others.
        for g in 22..120 {
            l.learn(g, &world(g, 0.8));
        }
        let before = kept(&l);
        let u = usual(&l);
        let (_, r) = l.learn(120, &world(120, -0.8));
        assert!(r.surprise.mean > 30.0 * u && !r.changed, "{r:?}");
        assert_eq!(kept(&l), before);
        let (_, r) = l.learn(121, &world(121, 0.8));
        assert!(!r.changed, "{r:?}");
        assert!(l.state.kept.bins.samples().any(|s| s.goal == 120));
        assert_eq!(l.weights().world, found);
    }

    #[test]
    fn after_a_change_retrains_take_their_own_iterations_for_a_while() {
        let mut c = reach_cfg();
        c.train.max_iters = 30;
        c.after_change_goals = 5;
        c.after_change_iters = 2;
        let mut l = Learner::new(LearnerConfig::Reach(c), None).unwrap();
        for g in 0..60 {
            let (_, r) = l.learn(g, &world(g, 0.0));
            assert!(r.iterations > 2, "goal {g}, no change yet: {r:?}");
        }
        l.learn(60, &world(60, 0.8));
        let (_, r) = l.learn(61, &world(61, 0.8));
        assert!(r.changed, "{r:?}");
        // The change is found at goal 61 and counts from goal 60.
        assert!(r.iterations <= 2, "{r:?}");
        for g in 62..65 {
            let (_, r) = l.learn(g, &world(g, 0.8));
            assert!(r.iterations <= 2, "goal {g}: {r:?}");
        }
        let (_, r) = l.learn(65, &world(65, 0.8));
        assert!(r.iterations > 2, "goal 65, five goals on: {r:?}");
    }

    #[test]
    fn a_resumed_learner_skips_goals_it_already_learned() {
        let mut l = Learner::new(cfg(), None).unwrap();
        for f in 0..10 {
            l.on_observation(obs(0, f));
        }
        let (g, frames) = l.on_observation(obs(1, 0)).unwrap();
        l.learn(g, &frames);
        let saved = l.state.clone();
        let mut again = Learner::new(cfg(), Some(saved.clone())).unwrap();
        assert_eq!(again.weights().version, saved.version);
        // A replay of goal 0 is ignored; goal 1 and 2 are learned as new.
        for f in 0..10 {
            assert!(again.on_observation(obs(0, f)).is_none());
        }
        for f in 0..10 {
            assert!(again.on_observation(obs(1, f)).is_none());
        }
        let (g, frames) = again.on_observation(obs(2, 0)).unwrap();
        assert_eq!((g, frames.len()), (1, 10));
        assert_eq!(
            (again.state.observations, again.state.missed_frames),
            (20, 0)
        );
    }

    #[test]
    fn replays_count_once_and_gaps_count_as_missed() {
        let mut l = Learner::new(cfg(), None).unwrap();
        // Goal 0 with frame 4 lost, and two frames delivered twice.
        for f in [0, 1, 2, 2, 3, 5, 6, 6] {
            assert!(l.on_observation(obs(0, f)).is_none());
        }
        // Goal 1 never arrives; goal 2 arrives from its frame 2.
        let (g, frames) = l.on_observation(obs(2, 2)).unwrap();
        assert_eq!((g, frames.len()), (0, 6));
        assert_eq!(
            (
                l.state.observations,
                l.state.missed_frames,
                l.state.missed_goals
            ),
            (6, 1, 0),
            "counts enter with their goal"
        );
        l.learn(g, &frames);
        let saved = l.state.clone();
        l.on_observation(obs(2, 3));
        l.on_observation(obs(3, 0));
        assert_eq!(
            (
                l.state.observations,
                l.state.missed_frames,
                l.state.missed_goals
            ),
            (8, 3, 1)
        );
        // A learner resumed from the state saved after goal 0 replays goal 2 and counts the
        // same, not twice.
        let mut again = Learner::new(cfg(), Some(saved)).unwrap();
        for f in [0, 1, 2, 2, 3] {
            again.on_observation(obs(0, f));
        }
        again.on_observation(obs(2, 2));
        again.on_observation(obs(2, 3));
        again.on_observation(obs(3, 0));
        assert_eq!(
            (
                again.state.observations,
                again.state.missed_frames,
                again.state.missed_goals
            ),
            (8, 3, 1)
        );
    }

    #[test]
    fn an_observation_far_ahead_is_refused_and_leaves_the_state_alone() {
        let mut l = Learner::new(cfg(), None).unwrap();
        for f in 0..5 {
            assert!(l.on_observation(obs(0, f)).is_none());
        }
        // (Debug, as the fresh state's cost is NaN, which equals nothing.)
        let before = format!("{:?}", l.state);
        assert!(l.on_observation(obs(4_000_000_000, 0)).is_none());
        assert!(l.on_observation(obs(0, 4_000_000_000)).is_none());
        assert_eq!(l.refused, 2);
        assert_eq!(format!("{:?}", l.state), before);
        // The stream goes on: the next goal ends goal 0 as if nothing had come.
        let (g, frames) = l.on_observation(obs(1, 0)).unwrap();
        assert_eq!((g, frames.len()), (0, 5));
        assert_eq!((l.state.missed_goals, l.state.missed_frames), (0, 0));
    }

    #[test]
    fn goals_that_never_arrive_are_closed_so_the_controller_can_go_on() {
        let mut l = Learner::new(cfg(), None).unwrap();
        for f in 0..10 {
            l.on_observation(obs(0, f));
        }
        let (g, frames) = l.on_observation(obs(1, 0)).unwrap();
        let (w, _) = l.learn(g, &frames);
        assert_eq!(l.close_missing(), None, "nothing missing");
        // Goals 1 (from frame 1) to 4 lost: goal 5 arrives. Goal 1's one frame is learned,
        // then the weights stand for goals through 4.
        let (g, frames) = l.on_observation(obs(5, 0)).unwrap();
        assert_eq!((g, frames.len()), (1, 1));
        l.learn(g, &frames);
        let closed = l.close_missing().unwrap();
        assert_eq!(closed.trained_through_goal, Some(4));
        assert_eq!(closed.version, w.version + 2);
        assert_eq!(l.close_missing(), None);
        // A learner resumed from that state takes goal 5 as new, and nothing before it.
        let mut again = Learner::new(cfg(), Some(l.state.clone())).unwrap();
        assert!(again.on_observation(obs(4, 3)).is_none());
        assert!(again.on_observation(obs(5, 0)).is_none());
        assert_eq!(again.close_missing(), None);
    }
}
