//! The learner's logic, pure: observations in, learning samples into the bins, weights out.

use rand::seq::index::sample;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::land::{LandLearner, LandLearnerConfig};
use gannet_neural::{train, BinAxis, Bins, Mlp, Reach, Sample, TrainConfig};
use gannet_schema::{Header, NetParams, Observation, Weights};

/// How far the controller may step: `growth` times the largest rotation the samples hold
/// per joint, between `min_rad` and `max_rad`. The network is not trusted far outside what
/// it has seen, and the trust grows with experience.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StepLimit {
    pub min_rad: f64,
    pub growth: f64,
    pub max_rad: f64,
}

/// How far the controller may move its visual setpoint in one step: `growth` times the
/// largest change of each observation feature among the kept samples, at least `min`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SetpointLimit {
    pub growth: f64,
    pub min: Vec<f64>,
}

/// Which pairs of frames the bins keep apart.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum BinKey {
    /// Bins over the start ξ[j] and context θ[j] (the paper): per start bin the newest pair
    /// wins, which within a goal is the pair that ends on the goal's last frame.
    Start,
    /// Bins over the start and, with `parts` parts per component, the end ξ[k] too.
    StartAndEnd { parts: u32 },
}

#[derive(Debug, Clone)]
pub struct LearnerConfig {
    pub reach: Reach,
    pub hidden: usize,
    /// Train a difference network (zero move for zero asked change), see [`Mlp`].
    pub difference: bool,
    pub bins: Vec<BinAxis>,
    pub key: BinKey,
    /// Most samples kept (the least recently filled bin goes first).
    pub max_samples: usize,
    /// Pairs offered to the bins per goal at most (a seeded random choice of all pairs).
    pub pairs_per_goal: usize,
    /// Samples one retrain fits at most (a seeded random choice of the kept ones).
    pub train_samples: usize,
    /// Change detection: when the network's error on the samples of two goals in a row
    /// exceeds this many times its error on the training set, the world has changed (a camera
    /// turned) and the samples of the goals before those two are forgotten. 0 disables it. It
    /// is not asked within 50 goals of the last change (nor of the start), while the network
    /// is still young; one surprising goal alone is taken for an outlier.
    pub surprise: f64,
    pub train: TrainConfig,
    pub step_limit: StepLimit,
    pub setpoint_limit: SetpointLimit,
    pub seed: u64,
    /// Setup II: every goal is a landing goal, learned by a [`LandLearner`] with this
    /// configuration instead (the Setup I fields above then only shape the weights message).
    pub land: Option<LandLearnerConfig>,
}

/// What survives a restart.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LearnerState {
    pub bins: Bins,
    pub net: Option<NetParams>,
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
    pub last_cost: f64,
    /// Largest change of each observation feature over any pair taken in.
    pub feature_span: [f64; 3],
    /// The network's data cost on its training set after the last retrain.
    pub last_fit: f64,
    /// The first goal whose samples are kept (moves when a change is detected).
    pub since_goal: u32,
    /// Changes detected so far.
    pub changes: u32,
    /// Goals in a row whose samples surprised the network.
    pub surprised_in_a_row: u32,
    /// Setup II: the latest goals' depth signal-to-noise, which says how much the samples
    /// are smoothed and trained (see [`LandLearner::reads_clean`]).
    pub camera_snr: Vec<f64>,
}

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

/// One retraining, for the logs and the bench.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Retrain {
    pub goal: u32,
    /// The network's error on this goal's samples over its error on its training set.
    pub surprise: f64,
    /// This goal's samples showed that the world changed: earlier samples were forgotten.
    pub changed: bool,
    pub frames: usize,
    pub pairs: usize,
    pub samples: usize,
    pub cost: f64,
    pub iterations: u64,
}

#[derive(Debug)]
pub struct Learner {
    pub cfg: LearnerConfig,
    pub state: LearnerState,
    current: Option<Current>,
    /// (goal, frame) of the last observation taken in; `u32::MAX` as the frame stands for
    /// "the whole goal", after a resume.
    last: Option<(u32, u32)>,
    /// With [`BinKey::StartAndEnd`]: the partition of the end ξ[k], whose cell number becomes
    /// one more entry of the bin key.
    end_bins: Option<Bins>,
    land: Option<LandLearner>,
    /// (goal, frame) of the last retrain within a goal, so a frame is not learned twice.
    within: Option<(u32, u32)>,
}

impl Learner {
    pub fn new(cfg: LearnerConfig, state: Option<LearnerState>) -> Self {
        let mut axes = cfg.bins.clone();
        if let BinKey::StartAndEnd { parts } = cfg.key {
            let cells = parts.pow(3);
            axes.push(BinAxis {
                input: cfg.reach.context.len() + 3,
                lo: 0.0,
                hi: f64::from(cells),
                parts: cells,
                log: false,
            });
        }
        let state = state.unwrap_or_else(|| LearnerState {
            bins: Bins::with_capacity(axes, cfg.max_samples),
            net: None,
            version: 0,
            trained_through_goal: None,
            observations: 0,
            missed_frames: 0,
            missed_goals: 0,
            last_cost: f64::NAN,
            feature_span: [0.0; 3],
            last_fit: f64::NAN,
            since_goal: 0,
            changes: 0,
            surprised_in_a_row: 0,
            camera_snr: Vec::new(),
        });
        let end_bins = match cfg.key {
            BinKey::Start => None,
            BinKey::StartAndEnd { parts } => Some(Bins::new(
                cfg.bins
                    .iter()
                    .take(3)
                    .map(|a| BinAxis { parts, ..*a })
                    .collect(),
            )),
        };
        let mut state = state;
        let last = state.trained_through_goal.map(|g| (g, u32::MAX));
        // A landing learner keeps its samples in the state's bins, and a resumed one starts
        // from its weights and samples.
        let land = cfg.land.clone().map(|c| {
            let mut l = LandLearner::new(c);
            if !l.fits(&state.bins) {
                state.bins = l.new_bins();
            }
            let shaped =
                |n: &Mlp| n.inputs() == l.cfg.land.inputs() && n.outputs() == l.cfg.land.outputs();
            if let Some(net) = state
                .net
                .as_ref()
                .and_then(|p| Mlp::from_wire(p).ok())
                .filter(shaped)
            {
                l.resume(net);
            }
            l
        });
        Self {
            cfg,
            state,
            current: None,
            last,
            end_bins,
            land,
            within: None,
        }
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

    /// Turns a finished goal into samples (every pair of usable frames j < k), bins them,
    /// retrains from the current weights and returns the new weights.
    pub fn learn(&mut self, goal: u32, frames: &[Observation]) -> (Weights, Retrain) {
        if self.land.is_some() {
            return self.learn_landing(goal, frames);
        }
        let usable: Vec<&Observation> = frames
            .iter()
            .filter(|o| o.visible && !o.touches_border)
            .collect();
        let reach = &self.cfg.reach;
        let mut rng = ChaCha8Rng::seed_from_u64(self.cfg.seed ^ (u64::from(goal) << 24) ^ 0x1ea7);
        let all: Vec<(usize, usize)> = (0..usable.len())
            .flat_map(|j| (j + 1..usable.len()).map(move |k| (j, k)))
            .collect();
        let mut chosen: Vec<(usize, usize)> = if all.len() > self.cfg.pairs_per_goal {
            let mut idx = sample(&mut rng, all.len(), self.cfg.pairs_per_goal).into_vec();
            idx.sort_unstable();
            idx.into_iter().map(|i| all[i]).collect()
        } else {
            all
        };
        // The pairs that end on the goal's last frame are the ones nearest the hyperline.
        if let Some(last) = usable.len().checked_sub(1) {
            chosen.retain(|&(_, k)| k != last);
            chosen.extend((0..last).map(|j| (j, last)));
        }
        let fresh: Vec<(Vec<f64>, Sample)> = chosen
            .iter()
            .map(|&(j, k)| {
                let (a, b) = (usable[j], usable[k]);
                let input = reach.input(&a.xi, &b.xi, &a.joints_rad);
                let output = reach.delta(&a.joints_rad, &b.joints_rad);
                let mut key = reach.bin_key(&a.xi, &a.joints_rad);
                if let Some(ends) = &self.end_bins {
                    key.push(ends.cell(&[b.xi.x_px, b.xi.y_px, b.xi.area_px]) as f64);
                }
                (
                    key,
                    Sample {
                        input,
                        output,
                        goal,
                    },
                )
            })
            .collect();
        let surprise = self.surprise(&fresh);
        let surprising = self.cfg.surprise > 0.0
            && surprise > self.cfg.surprise
            && goal >= self.state.since_goal + 50;
        self.state.surprised_in_a_row = if surprising {
            self.state.surprised_in_a_row + 1
        } else {
            0
        };
        let changed = self.state.surprised_in_a_row >= 2;
        if changed {
            let from = goal.saturating_sub(1);
            tracing::info!(
                goal,
                surprise,
                "learner: the world changed; forgetting the samples of goals before {from}"
            );
            self.state.bins.retain_goals_from(from);
            self.state.since_goal = from;
            self.state.surprised_in_a_row = 0;
            self.state.changes += 1;
        }
        let mut pairs = 0;
        for (key, sample) in fresh {
            // Inputs 3..6 hold the change of the observation features.
            for (m, d) in self.state.feature_span.iter_mut().zip(&sample.input[3..6]) {
                *m = m.max(d.abs());
            }
            self.state.bins.insert(&key, sample);
            pairs += 1;
        }
        let mut samples: Vec<&Sample> = self.state.bins.samples().collect();
        if samples.len() > self.cfg.train_samples {
            let mut idx = sample(&mut rng, samples.len(), self.cfg.train_samples).into_vec();
            idx.sort_unstable();
            samples = idx.into_iter().map(|i| samples[i]).collect();
        }
        let mut cost = self.state.last_cost;
        let mut iterations = 0;
        if !samples.is_empty() {
            let ins: Vec<Vec<f64>> = samples.iter().map(|s| s.input.clone()).collect();
            let outs: Vec<Vec<f64>> = samples.iter().map(|s| s.output.clone()).collect();
            let mut net = match self.state.net.as_ref().and_then(|p| Mlp::from_wire(p).ok()) {
                Some(n) => n,
                None => {
                    let mut n = Mlp::new(
                        &[reach.inputs(), self.cfg.hidden, reach.outputs()],
                        self.cfg.seed,
                    )
                    .expect("layer sizes are positive");
                    if self.cfg.difference {
                        n.difference_inputs = reach.change_inputs();
                    }
                    n
                }
            };
            net.fit_normalisation(&ins, &outs);
            let x = net.normalise_inputs(&ins);
            let t = net.normalise_outputs(&outs);
            let r = train(&mut net, &x, &t, &self.cfg.train);
            cost = r.cost_after;
            iterations = r.iterations;
            self.state.last_fit = net.cost_and_gradient(&net.params, &x, &t).0;
            self.state.net = Some(net.to_wire());
        }
        self.state.version += 1;
        self.state.trained_through_goal = self.state.trained_through_goal.max(Some(goal));
        self.state.last_cost = cost;
        let retrain = Retrain {
            goal,
            surprise,
            changed,
            frames: frames.len(),
            pairs,
            samples: samples.len(),
            cost,
            iterations,
        };
        (self.weights(), retrain)
    }

    /// The current network's error on new samples over its error on its training set.
    fn surprise(&self, fresh: &[(Vec<f64>, Sample)]) -> f64 {
        let Some(net) = self.state.net.as_ref().and_then(|p| Mlp::from_wire(p).ok()) else {
            return 0.0;
        };
        if fresh.is_empty() || !self.state.last_fit.is_finite() {
            return 0.0;
        }
        let ins: Vec<Vec<f64>> = fresh.iter().map(|(_, s)| s.input.clone()).collect();
        let outs: Vec<Vec<f64>> = fresh.iter().map(|(_, s)| s.output.clone()).collect();
        let (c, _) = net.cost_and_gradient(
            &net.params,
            &net.normalise_inputs(&ins),
            &net.normalise_outputs(&outs),
        );
        c / self.state.last_fit.max(1e-6)
    }

    /// Setup II, learning within a goal: when the frame taken in last is one to retrain on
    /// ([`LandLearnerConfig::within`]), retrains on the samples kept and the goal's frames so
    /// far ([`LandLearner::learn_within`]), and returns those weights, trained through that
    /// frame. The goal's samples are kept only when it is over ([`Learner::learn`]): a goal's
    /// last ticks read its constraint with the frames after them.
    pub fn learn_within(&mut self) -> Option<(Weights, Retrain)> {
        let (at, tau_d) = self.within_due()?;
        self.within = Some(at);
        let land = self.land.as_mut()?;
        let current = self.current.as_ref()?;
        let last = current.frames.last()?;
        let bins = &self.state.bins;
        let net = land.learn_within(
            bins,
            &self.state.camera_snr,
            current.goal,
            &current.frames,
            tau_d,
        )?;
        self.state.version += 1;
        let retrain = Retrain {
            goal: current.goal,
            surprise: 0.0,
            changed: false,
            frames: current.frames.len(),
            pairs: 0,
            samples: bins.len(),
            cost: self.state.last_cost,
            iterations: 0,
        };
        tracing::debug!(
            goal = current.goal,
            frame = last.frame,
            frames = current.frames.len(),
            samples = bins.len(),
            version = self.state.version,
            "learner: retrained within the goal"
        );
        Some((
            Weights {
                trained_through_goal: Some(current.goal),
                trained_through_frame: Some(last.frame),
                net: Some(net.to_wire()),
                ..self.weights()
            },
            retrain,
        ))
    }

    /// Whether [`Learner::learn_within`] would retrain now: the (goal, frame) it would train
    /// through, and that goal's τd.
    pub fn within_due(&self) -> Option<((u32, u32), f64)> {
        let within = self.land.as_ref()?.cfg.within;
        let current = self.current.as_ref()?;
        let last = current.frames.last()?;
        let at = (current.goal, last.frame);
        if !within.at(current.goal, last.frame) || self.within >= Some(at) {
            return None;
        }
        let tau_d = last.land_at_s?;
        // The goal's last frame, at τd, gets no command: nothing would fly on these weights.
        let tick = current
            .frames
            .iter()
            .rev()
            .nth(1)
            .map_or(0.0, |p| last.sim_time_s - p.sim_time_s);
        if tau_d - last.sim_time_s < 0.5 * tick {
            return None;
        }
        Some((at, tau_d))
    }

    /// A landing goal: its frames go to the [`LandLearner`], which lands at the last of them
    /// (a landing goal ends at τd, and only then).
    fn learn_landing(&mut self, goal: u32, frames: &[Observation]) -> (Weights, Retrain) {
        let land = self.land.as_mut().expect("a landing learner");
        let (bins, camera) = (&mut self.state.bins, &mut self.state.camera_snr);
        let net = frames
            .last()
            .and_then(|o| land.learn(bins, camera, goal, frames, o.sim_time_s))
            .map(Mlp::to_wire);
        if net.is_some() {
            self.state.net = net;
        }
        let samples = self.state.bins.len();
        self.state.version += 1;
        self.state.trained_through_goal = self.state.trained_through_goal.max(Some(goal));
        let retrain = Retrain {
            goal,
            surprise: 0.0,
            changed: false,
            frames: frames.len(),
            pairs: 0,
            samples,
            cost: self.state.last_cost,
            iterations: 0,
        };
        (self.weights(), retrain)
    }

    /// The largest rotation per hand joint among the kept samples, grown and bounded.
    pub fn step_limit(&self) -> Vec<f64> {
        let n = self.cfg.reach.outputs();
        let mut m = vec![0.0f64; n];
        for s in self.state.bins.samples() {
            for (a, b) in m.iter_mut().zip(&s.output) {
                *a = a.max(b.abs());
            }
        }
        let l = self.cfg.step_limit;
        m.iter()
            .map(|v| (v * l.growth).clamp(l.min_rad, l.max_rad))
            .collect()
    }

    /// The current weights as a message.
    pub fn weights(&self) -> Weights {
        Weights {
            header: Header::now(0),
            version: self.state.version,
            trained_through_goal: self.state.trained_through_goal,
            trained_through_frame: None,
            samples: self.state.bins.len() as u32,
            net: self.state.net.clone(),
            step_limit_rad: self.step_limit(),
            setpoint_limit: self
                .state
                .feature_span
                .iter()
                .zip(&self.cfg.setpoint_limit.min)
                .map(|(s, m)| (s * self.cfg.setpoint_limit.growth).max(*m))
                .collect(),
            cost: if self.state.last_cost.is_finite() {
                self.state.last_cost
            } else {
                0.0
            },
            observations: self.state.observations,
            missed_frames: self.state.missed_frames,
            missed_goals: self.state.missed_goals,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gannet_neural::AreaFeature;
    use gannet_schema::Xi;

    fn cfg() -> LearnerConfig {
        let reach = Reach {
            area: AreaFeature::InvSqrt,
            hand: vec![0, 1, 2],
            context: vec![1, 2],
        };
        LearnerConfig {
            bins: reach.default_bins(64, 64, &[(-3.0, 3.0), (-3.0, 3.0)], 8, 8, 8),
            reach,
            hidden: 6,
            difference: true,
            key: BinKey::StartAndEnd { parts: 4 },
            max_samples: 1000,
            pairs_per_goal: 50,
            train_samples: 500,
            surprise: 30.0,
            train: TrainConfig {
                max_iters: 5,
                ..TrainConfig::default()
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
            land: None,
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
        }
    }

    fn land_cfg() -> LearnerConfig {
        let axis = |input| BinAxis {
            input,
            lo: -2.0,
            hi: 2.0,
            parts: 8,
            log: false,
        };
        LearnerConfig {
            land: Some(LandLearnerConfig {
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
                smooth: 0,
                smooth_clean: 0,
                clean_above: 2.0,
                relabel: 2.0,
                within: gannet_neural::land::Within { every: 0, goals: 0 },
                seed: 1,
            }),
            ..cfg()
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
        let mut cfg = land_cfg();
        cfg.land.as_mut().unwrap().within = gannet_neural::land::Within { every: 2, goals: 2 };
        let mut l = Learner::new(cfg, None);
        // The same learner, learning after each goal only.
        let mut whole = Learner::new(land_cfg(), None);
        // Goal 0 whole, then goals 1 and 2, frames 0–10, landing at frame 10 (t = 0.4 s).
        let mut frames = land_frames(0);
        for g in [1, 2] {
            frames.extend(land_frames(g).into_iter().take(11).map(|mut o| {
                o.land_at_s = Some(0.4);
                o
            }));
        }
        let mut within = Vec::new();
        let (mut kept, mut last_net) = (None, None);
        for o in frames {
            if let Some((g, done)) = l.on_observation(o.clone()) {
                last_net = l.learn(g, &done).0.net;
                kept = Some(l.state.bins.len());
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
                    l.state.bins.samples().all(|s| s.goal < o.goal),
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
        assert_eq!(Some(l.state.bins.len()), kept);
        assert_eq!(l.state.trained_through_goal, Some(1));
    }

    #[test]
    fn a_landing_learner_keeps_its_samples_in_its_state_and_resumes_them() {
        let mut l = Learner::new(land_cfg(), None);
        let (w, r) = l.learn(0, &land_frames(0));
        assert!(r.samples > 0 && w.net.is_some(), "{r:?}");
        assert_eq!(w.trained_through_goal, Some(0));
        assert_eq!(l.state.bins.len(), r.samples);
        let dir = std::env::temp_dir().join(format!("gannet-land-state-{}", std::process::id()));
        crate::store::save(&dir, &l.state).unwrap();
        let back = crate::store::load(&dir).unwrap().unwrap();
        std::fs::remove_dir_all(&dir).ok();
        let mut resumed = Learner::new(land_cfg(), Some(back));
        assert_eq!(resumed.state.bins.len(), r.samples);
        let (w2, r2) = resumed.learn(1, &land_frames(1));
        assert!(r2.samples >= r.samples, "{r2:?}");
        assert_eq!(w2.trained_through_goal, Some(1));
        assert_eq!(w2.version, w.version + 1);
        // A Setup I learner's state is not taken as a landing learner's bins.
        let other = Learner::new(cfg(), None).state;
        assert!(!resumed.land.as_ref().unwrap().fits(&other.bins));
    }

    #[test]
    fn a_goal_ends_with_the_first_frame_of_the_next_and_becomes_samples() {
        let mut l = Learner::new(cfg(), None);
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
        for s in l.state.bins.samples() {
            assert_eq!(s.output.len(), 3);
            assert!((s.output[1] - 2.0 * s.output[0]).abs() < 1e-12, "{s:?}");
        }
    }

    #[test]
    fn a_resumed_learner_skips_goals_it_already_learned() {
        let mut l = Learner::new(cfg(), None);
        for f in 0..10 {
            l.on_observation(obs(0, f));
        }
        let (g, frames) = l.on_observation(obs(1, 0)).unwrap();
        l.learn(g, &frames);
        let saved = l.state.clone();
        let mut again = Learner::new(cfg(), Some(saved.clone()));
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
        let mut l = Learner::new(cfg(), None);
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
        let mut again = Learner::new(cfg(), Some(saved));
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
    fn goals_that_never_arrive_are_closed_so_the_controller_can_go_on() {
        let mut l = Learner::new(cfg(), None);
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
        let mut again = Learner::new(cfg(), Some(l.state.clone()));
        assert!(again.on_observation(obs(4, 3)).is_none());
        assert!(again.on_observation(obs(5, 0)).is_none());
        assert_eq!(again.close_missing(), None);
    }
}
