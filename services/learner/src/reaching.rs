//! Setup I's retrainer: a finished reaching goal's pairs of frames become samples (learning
//! by interpolation, [`crate::interpolation`]) in the hypercube of bins, change detection
//! forgets the samples of a world that changed ([`crate::change`]), and the network is
//! retrained on a seeded choice of the samples kept, from its current weights. Its weights
//! carry how far the controller may step and move its setpoint, grown from what the samples
//! hold.

use rand::seq::index::sample;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::askew::step_angles;
use crate::change::{ChangeDetector, Surprise, Thresholds};
use crate::excitation::too_narrow;
use crate::interpolation::{fine_axis, pairs, sample_of, usable};
use crate::retrain::{Kept, Limits, Retrain, Retrainer};
use crate::turned::{self, Turned};
use gannet_neural::{train, BinAxis, Bins, Mlp, Reach, Sample, TrainConfig};
use gannet_schema::{NetParams, Observation, World};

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
pub struct ReachLearnerConfig {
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
    /// Change detection's thresholds ([`crate::change`]).
    pub surprise: Thresholds,
    pub train: TrainConfig,
    /// For this many goals from each detected change, retrains take
    /// [`ReachLearnerConfig::after_change_iters`] iterations instead of `train.max_iters`
    /// (0: never). The network starts from the weights of the world before: few iterations
    /// on the first samples of the new world keep what still holds (what the area tells of
    /// depth does not change when the camera turns about its axis).
    pub after_change_goals: u32,
    pub after_change_iters: u64,
    /// With [`BinKey::StartAndEnd`], for this many goals from each detected change the end
    /// view is binned [`crate::interpolation::FINE`] times finer (0: never): the bins, emptied
    /// of the world before, refill faster, and the finer samples stay until newer ones or the
    /// oldest-first limit take their bins.
    pub fine_after_change_goals: u32,
    /// In the run's first world, the weights carry no network while the kept samples' moves
    /// spread over the hand's joints less than this ([`crate::excitation`]; 0: never).
    pub min_spread: f64,
    /// The decay once the bins hold more samples than one retrain fits: where its λ, reckoned
    /// on the samples kept, is below the training's (reckoned on the samples fitted), a
    /// retrain takes it.
    pub late_decay: LateDecay,
    pub step_limit: StepLimit,
    pub setpoint_limit: SetpointLimit,
    pub seed: u64,
}

/// What Setup I's retrainer remembers across a restart.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReachMemory {
    /// Largest change of each observation feature over any pair taken in.
    pub feature_span: [f64; 3],
    /// The network's data cost on its training set after the last retrain.
    pub last_fit: f64,
    pub change: ChangeDetector,
    /// The samples of a goal that surprised the network, held out of the bins until the next
    /// goal tells a changed world (they are then its first samples) from an outlier (they
    /// join the others): so the next goal is judged by a network that has not yet learnt
    /// from the first surprise.
    pub held: Vec<(Vec<f64>, Sample)>,
    /// Every sample of the world's first goals as it came ([`turned::WorldSamples::first`]).
    pub first_goals: Vec<Sample>,
}

#[derive(Debug)]
pub struct ReachLearner {
    pub cfg: ReachLearnerConfig,
    pub memory: ReachMemory,
    /// With [`BinKey::StartAndEnd`]: the partition of the end ξ[k], whose cell number becomes
    /// one more entry of the bin key.
    end_bins: Option<Bins>,
}

/// λ = `weight_decay` · (1 + `decay_samples` / samples kept); a `weight_decay` of 0: none.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LateDecay {
    pub weight_decay: f64,
    pub decay_samples: f64,
}

impl ReachLearner {
    pub fn new(cfg: ReachLearnerConfig) -> Self {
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
        Self {
            cfg,
            memory: ReachMemory {
                feature_span: [0.0; 3],
                last_fit: f64::NAN,
                change: ChangeDetector::default(),
                held: Vec::new(),
                first_goals: Vec::new(),
            },
            end_bins,
        }
    }

    /// How much new samples surprise the current network: its mean error on them, and the
    /// error of the median one, over its error on its training set (zero: no network or no
    /// samples, not judged).
    fn surprise(&self, net: Option<&NetParams>, fresh: &[(Vec<f64>, Sample)]) -> Surprise {
        let Some(net) = net.and_then(|p| Mlp::from_wire(p).ok()) else {
            return Surprise::default();
        };
        if fresh.is_empty() || !self.memory.last_fit.is_finite() {
            return Surprise::default();
        }
        let mut errors: Vec<f64> = fresh
            .iter()
            .map(|(_, s)| net.sample_cost(&s.input, &s.output))
            .collect();
        let fit = self.memory.last_fit.max(1e-6);
        let mean = errors.iter().sum::<f64>() / errors.len() as f64;
        errors.sort_by(f64::total_cmp);
        Surprise {
            mean: mean / fit,
            median: errors[errors.len() / 2] / fit,
        }
    }

    /// The network to train from: the current one, or a new one of this setup's shape (also
    /// in place of a current one that collapsed, [`Mlp::is_collapsed`]: a first goal that
    /// saw little gives a sample or two, and the weight decay, strong for so few, shrinks a
    /// network fitted to them to nothing).
    fn start_net(&self, net: Option<&NetParams>) -> Mlp {
        if let Some(n) = net.and_then(|p| Mlp::from_wire(p).ok()) {
            if !n.is_collapsed() {
                return n;
            }
            tracing::info!("learner: the network's weights collapsed to 0; training a new one");
        }
        let reach = &self.cfg.reach;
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

    /// Trains `net` (or a new network) on a seeded choice of the samples in `bins`, as the
    /// retrain after goal `goal` does; `None` when there are none.
    fn fit(
        &self,
        bins: &Bins,
        net: Option<&NetParams>,
        goal: u32,
        rng: &mut ChaCha8Rng,
    ) -> Option<Fit> {
        self.fit_on(bins.samples().collect(), bins.len(), net, goal, rng)
    }

    /// [`ReachLearner::fit`] on `samples`, of `kept` samples in all.
    fn fit_on(
        &self,
        mut samples: Vec<&Sample>,
        kept: usize,
        net: Option<&NetParams>,
        goal: u32,
        rng: &mut ChaCha8Rng,
    ) -> Option<Fit> {
        if samples.len() > self.cfg.train_samples {
            let mut idx = sample(rng, samples.len(), self.cfg.train_samples).into_vec();
            idx.sort_unstable();
            samples = idx.into_iter().map(|i| samples[i]).collect();
        }
        if samples.is_empty() {
            return None;
        }
        let ins: Vec<Vec<f64>> = samples.iter().map(|s| s.input.clone()).collect();
        let outs: Vec<Vec<f64>> = samples.iter().map(|s| s.output.clone()).collect();
        let mut net = self.start_net(net);
        net.fit_normalisation(&ins, &outs);
        let x = net.normalise_inputs(&ins);
        let t = net.normalise_outputs(&outs);
        let mut cfg = self.cfg.train;
        let late = TrainConfig {
            weight_decay: self.cfg.late_decay.weight_decay,
            decay_samples: self.cfg.late_decay.decay_samples,
            decay_count: Some(kept),
            ..cfg
        };
        if late.weight_decay > 0.0
            && kept > samples.len()
            && late.decay(samples.len()) < cfg.decay(samples.len())
        {
            cfg = late;
        }
        let c = &self.memory.change;
        if c.changes > 0 && goal < c.since_goal + self.cfg.after_change_goals {
            cfg.max_iters = self.cfg.after_change_iters;
        }
        let r = train(&mut net, &x, &t, &cfg);
        let data_cost = net.cost_and_gradient(&net.params, &x, &t).0;
        Some(Fit {
            net,
            samples: samples.len(),
            cost: r.cost_after,
            iterations: r.iterations,
            data_cost,
        })
    }

    /// Retrains on a seeded choice of the samples kept; returns the samples fitted, the cost
    /// and iterations.
    fn retrain(&mut self, kept: &mut Kept, goal: u32, rng: &mut ChaCha8Rng) -> (usize, f64, u64) {
        let Some(f) = self.fit(&kept.bins, kept.net.as_ref(), goal, rng) else {
            return (0, kept.last_cost, 0);
        };
        self.memory.last_fit = f.data_cost;
        kept.net = Some(f.net.to_wire());
        (f.samples, f.cost, f.iterations)
    }

    /// In the run's first world, the spread of the kept samples' moves when it is too narrow
    /// to send the network ([`crate::excitation::too_narrow`]).
    fn too_narrow(&self, kept: &Kept) -> Option<f64> {
        if self.memory.change.changes > 0 {
            return None;
        }
        too_narrow(kept.bins.samples(), self.cfg.min_spread)
    }

    /// At the ages it is due, whether the world's first goals fit a turned camera better
    /// ([`crate::turned`]): each network it weighs them by is trained from the current weights,
    /// as a retrain is.
    fn turned(&self, kept: &Kept, goal: u32) -> Option<Turned> {
        let (c, t) = (&self.memory.change, &self.cfg.surprise);
        let age = goal.saturating_sub(c.since_goal);
        if !turned::due(age) {
            return None;
        }
        let mut rng = ChaCha8Rng::seed_from_u64(self.cfg.seed ^ (u64::from(goal) << 24) ^ 0x7e1d);
        let samples: Vec<&Sample> = kept.bins.samples().collect();
        let first: Vec<&Sample> = self.memory.first_goals.iter().collect();
        let world = turned::WorldSamples {
            binned: &samples,
            first: &first,
        };
        let reach = &self.cfg.reach;
        let weighed = turned::weigh(
            reach,
            t.turned_ratio,
            t.turned_ratio_loose,
            c.since_goal,
            age,
            world,
            |set| {
                self.fit_on(set.to_vec(), set.len(), kept.net.as_ref(), goal, &mut rng)
                    .map(|f| f.net)
            },
        );
        let found = weighed
            .turned
            .or_else(|| turned::by_image_map(reach, t.turned_map_deg, c.since_goal, age, &samples))
            .or(weighed.looser)
            .or(weighed.first_goals)?;
        tracing::info!(
            goal,
            from = found.from,
            turn_deg = found.deg,
            ratio = found.ratio,
            "learner: the first goals fit a turned camera better"
        );
        Some(found)
    }
}

/// One training's outcome.
struct Fit {
    net: Mlp,
    samples: usize,
    cost: f64,
    iterations: u64,
    /// The data cost on the samples fitted (without the decay).
    data_cost: f64,
}

impl Retrainer for ReachLearner {
    fn setup(&self) -> &'static str {
        "reach"
    }

    fn new_bins(&self) -> Bins {
        let mut axes = self.cfg.bins.clone();
        if let BinKey::StartAndEnd { parts } = self.cfg.key {
            let cells = parts.pow(3);
            let input = self.cfg.reach.context.len() + 3;
            axes.push(BinAxis {
                input,
                lo: 0.0,
                hi: f64::from(cells),
                parts: cells,
                log: false,
            });
            // Which part of its end cell a finely binned sample's end falls in.
            axes.push(fine_axis(input + 1));
        }
        Bins::with_capacity(axes, self.cfg.max_samples)
    }

    fn resume(&mut self, _net: Option<&NetParams>, memory: &[u8]) -> Result<(), String> {
        if !memory.is_empty() {
            self.memory = postcard::from_bytes(memory).map_err(|e| e.to_string())?;
        }
        Ok(())
    }

    fn memory(&self) -> Vec<u8> {
        postcard::to_stdvec(&self.memory).unwrap_or_default()
    }

    fn learn(&mut self, kept: &mut Kept, goal: u32, frames: &[Observation]) -> Retrain {
        let usable = usable(frames);
        let mut rng = ChaCha8Rng::seed_from_u64(self.cfg.seed ^ (u64::from(goal) << 24) ^ 0x1ea7);
        let c = &self.memory.change;
        // As the detector stood before this goal: the two goals that tell a change are
        // binned coarsely.
        let fine = c.changes > 0 && goal < c.since_goal + self.cfg.fine_after_change_goals;
        let fresh: Vec<(Vec<f64>, Sample)> = pairs(usable.len(), self.cfg.pairs_per_goal, &mut rng)
            .iter()
            .map(|&(j, k)| {
                let ends = self.end_bins.as_ref();
                sample_of(&self.cfg.reach, ends, fine, goal, usable[j], usable[k])
            })
            .collect();
        let surprise = self.surprise(kept.net.as_ref(), &fresh);
        let turned = self.turned(kept, goal).map(|t| t.from);
        // Asked only when this goal is the second surprising one in a row: the goal before
        // waits in `held`, and the network that judged both has learnt from neither.
        let (reach, held, net) = (&self.cfg.reach, &self.memory.held, kept.net.as_ref());
        let pair_turn = || {
            let net = Mlp::from_wire(net?).ok()?;
            let pair: Vec<&Sample> = held.iter().chain(&fresh).map(|(_, s)| s).collect();
            turned::best_turn(reach, &net, &pair).map(|(_, ratio)| ratio)
        };
        let change = self.memory.change.observe_with(
            self.cfg.surprise,
            goal,
            surprise,
            step_angles(&usable),
            turned,
            pair_turn,
        );
        if let Some(from) = change {
            tracing::info!(
                goal,
                surprise = surprise.mean,
                median = surprise.median,
                "learner: the world changed; forgetting the samples of goals before {from}"
            );
            kept.bins.retain_goals_from(from);
            self.memory.first_goals.retain(|s| s.goal >= from);
        }
        if goal < self.memory.change.since_goal + turned::FIRST_GOALS {
            let first = fresh.iter().map(|(_, s)| s.clone());
            self.memory.first_goals.extend(first);
        }
        let pairs = fresh.len();
        // This goal surprised the network and the next decides: it waits. Samples that
        // waited go in now (a change was found, or the goal before was an outlier).
        let held = std::mem::take(&mut self.memory.held);
        let fresh = if self.memory.change.surprised_in_a_row > 0 {
            self.memory.held = fresh;
            Vec::new()
        } else {
            fresh
        };
        for (key, sample) in held.into_iter().chain(fresh) {
            // Inputs 3..6 hold the change of the observation features.
            for (m, d) in self.memory.feature_span.iter_mut().zip(&sample.input[3..6]) {
                *m = m.max(d.abs());
            }
            kept.bins.insert(&key, sample);
        }
        let (samples, cost, iterations) = self.retrain(kept, goal, &mut rng);
        kept.last_cost = cost;
        if let Some(spread) = self.too_narrow(kept) {
            tracing::info!(
                goal,
                spread,
                "learner: the samples' moves span too few joints; the controller explores"
            );
        }
        Retrain {
            goal,
            surprise,
            changed: change.is_some(),
            frames: frames.len(),
            pairs,
            samples,
            cost,
            iterations,
        }
    }

    /// In the run's first world, while the kept samples' moves span too few joints.
    fn withholds(&self, kept: &Kept) -> bool {
        self.too_narrow(kept).is_some()
    }

    fn world(&self) -> World {
        World {
            changes: self.memory.change.changes,
            from_goal: self.memory.change.since_goal,
            new_ground: self.memory.change.new_ground,
        }
    }

    /// The largest rotation per hand joint among the kept samples, grown and bounded; the
    /// largest feature change, grown, at least the minimum.
    fn limits(&self, kept: &Kept) -> Limits {
        let n = self.cfg.reach.outputs();
        let mut m = vec![0.0f64; n];
        for s in kept.bins.samples() {
            for (a, b) in m.iter_mut().zip(&s.output) {
                *a = a.max(b.abs());
            }
        }
        let l = self.cfg.step_limit;
        let p = &self.cfg.setpoint_limit;
        Limits {
            step_limit_rad: m
                .iter()
                .map(|v| (v * l.growth).clamp(l.min_rad, l.max_rad))
                .collect(),
            setpoint_limit: self
                .memory
                .feature_span
                .iter()
                .zip(&p.min)
                .map(|(s, m)| (s * p.growth).max(*m))
                .collect(),
        }
    }
}
