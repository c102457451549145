//! The learner of Setup II, pure: a finished landing goal's frames become the samples
//! (r[i−1], r[i], θ[i−1], θ̇[i−1], θ̈[i−1]) → θ̈d[i], one per tick on which both constraints
//! could be fitted, and the network is retrained on the newest samples.
//!
//! θ̈d[i], the command held over tick i, is read as the acceleration the plant reports at the
//! tick's end (its drive tracks the command), so the learner needs nothing but the frames.
//! Frames are taken as [`landing_view`] sees them: a disc cut by the image border is seen
//! through its edge circle, and a frame with no view gives no sample.
//!
//! r[i] is read from a fit centred on frame i, as wide as the camera's noise asks
//! ([`LandLearner::reads_clean`]), and each tick is learned a second time in hindsight, as a
//! tick of the landing whose τd it met in depth ([`LandLearnerConfig::relabel`]).

use crate::change::Surprise;
use crate::retrain::{Kept, Limits, Retrain, Retrainer};
use gannet_neural::features::landing_view;
use gannet_neural::land::depth_signal_to_noise;
use gannet_neural::{train, BinAxis, Bins, Land, Mlp, Sample, TrainConfig};
use gannet_schema::{Landing, NetParams, Observation, Xi};

/// How many of the latest goals decide whether the camera counts as clean: enough that one
/// goal's odd motion does not swing it, few enough to follow a camera that changes.
pub const CAMERA_GOALS: usize = 100;

#[derive(Debug, Clone)]
pub struct LandLearnerConfig {
    pub land: Land,
    pub hidden: usize,
    /// The hypercube over the samples' inputs (the constraint now, the context joints): one
    /// sample a bin, the newest.
    pub bins: Vec<BinAxis>,
    /// Samples kept (the least recently filled bin goes first).
    pub max_samples: usize,
    pub train: TrainConfig,
    /// Conjugate-gradient iterations of a retrain while the camera reads clean (see
    /// [`LandLearnerConfig::clean_above`]); `train.max_iters` otherwise. Without noise to
    /// fit, longer training lands closer; with noise it fits the noise.
    pub train_clean_iters: u64,
    /// The work of a retrain within a goal, at most, as samples × iterations (0: no limit):
    /// the first goals, on few samples, learn within as long as a retrain after a goal does,
    /// later ones, on many, for fewer iterations, so that a retrain within a goal (which the
    /// loop waits for) costs about the same however many samples there are. The retrains
    /// within a goal go on from each other, so each has less to learn.
    pub within_work: u64,
    /// The constraint a tick achieved (the sample's r[i]) comes from a fit centred on its
    /// frame, over this many views either side: the learner has the frames after it too,
    /// and a centred fit sees through noise that the controller's fit at the newest frame
    /// cannot (0: the controller's fit). The constraint before the tick is always the
    /// controller's, the one the command was made for.
    pub smooth: usize,
    /// With a clean camera, the centred fit spans this many views either side instead: a
    /// wide fit averages over the commands' changes, which costs precision when there is
    /// little noise to see through.
    pub smooth_clean: usize,
    /// The camera counts as clean while the median over the last [`CAMERA_GOALS`] goals of
    /// their depth feature's signal-to-noise ratio
    /// ([`gannet_neural::land::depth_signal_to_noise`], log10) is at least this.
    pub clean_above: f64,
    /// Each tick is also learned in hindsight as a tick of the landing whose τd it suited:
    /// the time for which the constraint it achieved is met exactly in depth (r_z = 0), if
    /// that lies ahead by at most this many goal durations (0: not). Every tick of an
    /// approach becomes a sample where the controller asks the network, at r = 0, though
    /// few ticks meet the goal's own τd; the physics are the same whatever τd was asked.
    pub relabel: f64,
    pub seed: u64,
}

/// The landing learner. Its samples live in bins it is handed (the learner service keeps
/// them in its saved state, so a restarted learner goes on with them).
#[derive(Debug)]
pub struct LandLearner {
    pub cfg: LandLearnerConfig,
    /// The network of the goals learned whole.
    net: Option<Mlp>,
    /// The network of the latest retrain within a goal, and that goal.
    within_net: Option<(u32, Mlp)>,
    pub retrains: u64,
    /// The latest goals' depth signal-to-noise ([`LandLearner::reads_clean`]), remembered
    /// across a restart.
    pub camera_snr: Vec<f64>,
}

impl LandLearner {
    pub fn new(cfg: LandLearnerConfig) -> Self {
        Self {
            cfg,
            net: None,
            within_net: None,
            retrains: 0,
            camera_snr: Vec::new(),
        }
    }

    /// Empty bins of this learner's layout.
    pub fn empty_bins(&self) -> Bins {
        Bins::with_capacity(self.cfg.bins.clone(), self.cfg.max_samples)
    }

    /// Whether the camera reads clean with a goal of `frames`: the goal's depth
    /// signal-to-noise joins `camera` (the latest goals', kept in the learner's saved state),
    /// and their median says. A clean camera's samples are fitted over fewer views
    /// ([`LandLearnerConfig::smooth_clean`]) and trained on longer
    /// ([`LandLearnerConfig::train_clean_iters`]).
    pub fn reads_clean(&self, camera: &mut Vec<f64>, frames: &[Observation]) -> bool {
        let views: Vec<(f64, Xi)> = seen_of(frames).into_iter().map(|(_, v)| v).collect();
        if let Some(snr) = depth_signal_to_noise(&views) {
            camera.push(snr);
        }
        let from = camera.len().saturating_sub(CAMERA_GOALS);
        camera.drain(..from);
        let mut sorted = camera.clone();
        sorted.sort_by(f64::total_cmp);
        let median = sorted.get(sorted.len() / 2).copied();
        let clean = median.is_some_and(|m| m >= self.cfg.clean_above);
        tracing::debug!(
            ?median,
            clean,
            goals = camera.len(),
            "landing learner: camera reading (log10 SNR)"
        );
        clean
    }

    /// How many views either side the centred fit spans with the camera `clean` or not.
    pub fn smoothing(&self, clean: bool) -> usize {
        if clean {
            self.cfg.smooth_clean
        } else {
            self.cfg.smooth
        }
    }

    /// The samples of one goal's frames (in order), landing at `tau_d`, the constraint each
    /// tick achieved read from a fit centred on its frame over `smooth` views either side.
    pub fn samples_of(
        &self,
        frames: &[Observation],
        tau_d: f64,
        smooth: usize,
    ) -> Vec<(Vec<f64>, Vec<f64>)> {
        let land = &self.cfg.land;
        let seen = seen_of(frames);
        let views: Vec<(f64, Xi)> = seen.iter().map(|(_, v)| *v).collect();
        // Per frame: the constraint as the controller saw it (at the newest frame), and as
        // the learner sees it knowing the frames after (centred, if `smooth`).
        let read = |tau_d: f64| {
            let mut seen_then: Vec<Option<[f64; 3]>> = vec![None; frames.len()];
            let mut seen_after: Vec<Option<[f64; 3]>> = vec![None; frames.len()];
            for (j, &(i, _)) in seen.iter().enumerate() {
                seen_then[i] = land.constraint(&views[..=j], tau_d);
                seen_after[i] = match seen_then[i] {
                    Some(_) if smooth > 0 => land.centred_constraint(&views, tau_d, j, smooth),
                    r => r,
                };
            }
            (seen_then, seen_after)
        };
        let (then, after) = read(tau_d);
        // The constraint is affine in τd (r = (a0 + a1·(τd − t)/n)/a0_z), so a second read
        // a second later gives it at any landing time.
        let (then_later, after_later) = if self.cfg.relabel > 0.0 {
            read(tau_d + 1.0)
        } else {
            (vec![None; frames.len()], vec![None; frames.len()])
        };
        let retime = |r: [f64; 3], later: [f64; 3], by: f64| {
            [0, 1, 2].map(|c| r[c] + by * (later[c] - r[c]))
        };
        let reach = self.cfg.relabel * frames.first().map_or(0.0, |o| tau_d - o.sim_time_s);
        // The sample's constraint before the tick is the one the controller acted on (it asks
        // the network with that one); the constraint after is what the tick achieved, as
        // well as the learner can tell.
        (1..frames.len())
            .flat_map(|i| {
                let mut out = Vec::with_capacity(2);
                let (Some(a), Some(b)) = (then[i - 1], after[i]) else {
                    return out;
                };
                let (prev, now) = (&frames[i - 1], &frames[i]);
                let t_left = tau_d - prev.sim_time_s;
                out.push((land.input(&a, &b, t_left, prev), land.target(now)));
                // In hindsight: the landing time for which this tick met the depth
                // constraint exactly (b_z = 0), if it lies ahead within reach.
                if let (Some(a1), Some(b1)) = (then_later[i - 1], after_later[i]) {
                    let by = -b[2] / (b1[2] - b[2]);
                    let left = tau_d + by - now.sim_time_s;
                    if by.is_finite() && by != 0.0 && left > 0.0 && left <= reach {
                        let (a2, b2) = (retime(a, a1, by), retime(b, b1, by));
                        out.push((land.input(&a2, &b2, t_left + by, prev), land.target(now)));
                    }
                }
                out
            })
            .collect()
    }

    /// Retrains within goal `goal`, still being flown, on the samples of `bins` and of its
    /// frames so far, and returns the network; `bins` and `camera` are left as they are
    /// (the goal's samples are kept when it is over, [`LandLearner::learn`]).
    ///
    /// The goal's first retrain starts from the network of the last goal learned whole, each
    /// later one from the one before it in the same goal; the networks learned whole go on
    /// from each other as if there were no retrains within goals. Letting those retrains
    /// feed the next goal's warm start too trained the network five times as much per goal,
    /// which at noise level 7 cost seed 3 24.5 mm over 200 goals against 6.2 mm.
    pub fn fit_within(
        &mut self,
        bins: &Bins,
        camera: &[f64],
        goal: u32,
        frames: &[Observation],
        tau_d: f64,
    ) -> Option<Mlp> {
        let (mut bins, mut camera) = (bins.clone(), camera.to_vec());
        let start = match self.within_net.take() {
            Some((g, n)) if g == goal => Some(n),
            _ => self.net.clone(),
        };
        let whole = std::mem::replace(&mut self.net, start);
        self.fit_goal(&mut bins, &mut camera, goal, frames, tau_d, true);
        let net = std::mem::replace(&mut self.net, whole)?;
        self.within_net = Some((goal, net.clone()));
        Some(net)
    }

    /// Puts a finished goal's samples into `bins` and retrains on all they hold; returns the
    /// new network and its training cost. `camera` is the latest goals' depth
    /// signal-to-noise (see [`LandLearner::smoothing`]). `within`: the goal is still being
    /// flown, and the retrain does at most [`LandLearnerConfig::within_work`] work.
    pub fn fit_goal(
        &mut self,
        bins: &mut Bins,
        camera: &mut Vec<f64>,
        goal: u32,
        frames: &[Observation],
        tau_d: f64,
        within: bool,
    ) -> Option<(&Mlp, f64)> {
        let clean = self.reads_clean(camera, frames);
        let smooth = self.smoothing(clean);
        for (input, output) in self.samples_of(frames, tau_d, smooth) {
            let key = input.clone();
            bins.insert(
                &key,
                Sample {
                    input,
                    output,
                    goal,
                },
            );
        }
        if bins.is_empty() {
            return None;
        }
        let (ins, outs): (Vec<Vec<f64>>, Vec<Vec<f64>>) = bins
            .samples()
            .map(|s| (s.input.clone(), s.output.clone()))
            .unzip();
        let land = &self.cfg.land;
        // A collapsed network is a saddle training cannot leave ([`Mlp::is_collapsed`]).
        let mut net = match self.net.take() {
            Some(n) if !n.is_collapsed() => n,
            _ => Mlp::new(
                &[land.inputs(), self.cfg.hidden, land.outputs()],
                self.cfg.seed,
            )
            .expect("layer sizes are positive"),
        };
        net.fit_normalisation(&ins, &outs);
        let x = net.normalise_inputs(&ins);
        let t = net.normalise_outputs(&outs);
        let mut cfg = self.cfg.train;
        if clean {
            cfg.max_iters = self.cfg.train_clean_iters;
        }
        if within && self.cfg.within_work > 0 {
            cfg.max_iters = cfg
                .max_iters
                .min(within_iters(self.cfg.within_work, ins.len()));
        }
        let r = train(&mut net, &x, &t, &cfg);
        self.retrains += 1;
        self.net = Some(net);
        self.net.as_ref().map(|n| (n, r.cost_after))
    }
}

impl Retrainer for LandLearner {
    fn setup(&self) -> &'static str {
        "land"
    }

    fn new_bins(&self) -> Bins {
        self.empty_bins()
    }

    fn resume(&mut self, net: Option<&NetParams>, memory: &[u8]) -> Result<(), String> {
        let land = &self.cfg.land;
        self.net = net
            .and_then(|p| Mlp::from_wire(p).ok())
            .filter(|n| n.inputs() == land.inputs() && n.outputs() == land.outputs());
        if !memory.is_empty() {
            self.camera_snr = postcard::from_bytes(memory).map_err(|e| e.to_string())?;
        }
        Ok(())
    }

    fn memory(&self) -> Vec<u8> {
        postcard::to_stdvec(&self.camera_snr).unwrap_or_default()
    }

    /// A landing goal lands at its last frame (it ends at τd, and only then).
    fn learn(&mut self, kept: &mut Kept, goal: u32, frames: &[Observation]) -> Retrain {
        let mut camera = std::mem::take(&mut self.camera_snr);
        let fitted = frames.last().and_then(|o| {
            self.fit_goal(
                &mut kept.bins,
                &mut camera,
                goal,
                frames,
                o.sim_time_s,
                false,
            )
            .map(|(n, cost)| (n.to_wire(), cost))
        });
        self.camera_snr = camera;
        if let Some((net, cost)) = fitted {
            kept.net = Some(net);
            kept.last_cost = cost;
        }
        Retrain {
            goal,
            surprise: Surprise::default(),
            changed: false,
            frames: frames.len(),
            pairs: 0,
            samples: kept.bins.len(),
            cost: kept.last_cost,
            iterations: 0,
        }
    }

    /// The frames bring the goal's schedule ([`gannet_schema::Landing::learn_every`]).
    fn within_due(&self, _goal: u32, frames: &[Observation]) -> Option<f64> {
        let last = frames.last()?;
        if !Landing::retrains_at(last.learn_every, last.frame) {
            return None;
        }
        let tau_d = last.land_at_s?;
        // The goal's last frame, at τd, gets no command: nothing would fly on these weights.
        let tick = frames
            .iter()
            .rev()
            .nth(1)
            .map_or(0.0, |p| last.sim_time_s - p.sim_time_s);
        (tau_d - last.sim_time_s >= 0.5 * tick).then_some(tau_d)
    }

    fn learn_within(
        &mut self,
        kept: &Kept,
        goal: u32,
        frames: &[Observation],
        tau_d: f64,
    ) -> Option<Mlp> {
        let camera = self.camera_snr.clone();
        self.fit_within(&kept.bins, &camera, goal, frames, tau_d)
    }

    /// The lander limits its accelerations itself: a landing network carries no step or
    /// setpoint limit.
    fn limits(&self, _kept: &Kept) -> Limits {
        Limits {
            step_limit_rad: Vec::new(),
            setpoint_limit: Vec::new(),
        }
    }
}

/// Iterations of a retrain within a goal on `samples` for `work` samples × iterations, at
/// least one.
fn within_iters(work: u64, samples: usize) -> u64 {
    work.div_ceil(samples.max(1) as u64).max(1)
}

/// A goal's frames as the landing loop sees them: the index, time and ξ of each frame with a
/// view.
fn seen_of(frames: &[Observation]) -> Vec<(usize, (f64, Xi))> {
    frames
        .iter()
        .enumerate()
        .filter_map(|(i, o)| landing_view(o).map(|xi| (i, (o.sim_time_s, xi))))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use gannet_schema::Header;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn learner() -> LandLearner {
        relabelling(0.0)
    }

    fn relabelling(relabel: f64) -> LandLearner {
        LandLearner::new(LandLearnerConfig {
            land: Land {
                hand: vec![0],
                context: vec![],
                n: 2,
                window: 3,
                order: 2,
            },
            hidden: 3,
            bins: vec![],
            max_samples: 100,
            train: TrainConfig::default(),
            train_clean_iters: TrainConfig::default().max_iters,
            within_work: 0,
            smooth: 3,
            smooth_clean: 1,
            clean_above: 2.0,
            relabel,
            seed: 1,
        })
    }

    /// 40 frames of an approach at constant acceleration, seen with `noise` on the centroid
    /// (pixels) and, relatively, on the area.
    fn approach(noise: f64) -> Vec<Observation> {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        (0..40)
            .map(|f| {
                let t = 0.04 * f64::from(f);
                let (x, y, z) = (0.02 - 0.01 * t * t, 0.01 * t, 0.05 - 0.012 * t * t);
                let mut e = || noise * rng.random_range(-1.0..=1.0);
                let area = (1.0 + e()) / (z * z);
                Observation {
                    header: Header::now(0),
                    goal: 0,
                    step: f,
                    frame: f,
                    settled: false,
                    sim_time_s: t,
                    joints_rad: vec![t],
                    visible: true,
                    touches_border: false,
                    xi: Xi {
                        x_px: x / z + e(),
                        y_px: y / z + e(),
                        area_px: area,
                    },
                    velocities_rad_s: vec![1.0],
                    accelerations_rad_s2: vec![0.0],
                    edge: None,
                    land_at_s: None,
                    learn_every: 0,
                }
            })
            .collect()
    }

    #[test]
    fn a_centred_fit_reads_what_a_tick_achieved_through_noise_and_keeps_what_the_controller_saw() {
        let tau_d = 1.6;
        let truth = learner().samples_of(&approach(0.0), tau_d, 0);
        let err = |smooth: usize| {
            let seen = learner().samples_of(&approach(0.01), tau_d, smooth);
            assert_eq!(seen.len(), truth.len());
            let (mut before, mut after) = (0.0, 0.0);
            for ((s, _), (t, _)) in seen.iter().zip(&truth) {
                before += (0..3).map(|c| (s[c] - t[c]).powi(2)).sum::<f64>();
                after += (3..6).map(|c| (s[c] - t[c]).powi(2)).sum::<f64>();
            }
            (seen, before.sqrt(), after.sqrt())
        };
        let (causal, before0, after0) = err(0);
        let (centred, before3, after3) = err(3);
        // Before the tick: the controller's own fit, the same with or without smoothing.
        assert_eq!(before0, before3);
        for (a, b) in causal.iter().zip(&centred) {
            assert_eq!(a.0[..3], b.0[..3]);
        }
        // After it: the centred fit is far closer to the noise-free constraint.
        assert!(after3 < 0.5 * after0, "{after3} against {after0}");
        // Without noise, the centred fit of a constant acceleration is exact.
        for ((s, _), (t, _)) in learner()
            .samples_of(&approach(0.0), tau_d, 3)
            .iter()
            .zip(&truth)
        {
            assert!((3..6).all(|c| (s[c] - t[c]).abs() < 1e-6), "{s:?} {t:?}");
        }
    }

    #[test]
    fn the_camera_counts_as_clean_by_the_median_of_the_latest_goals() {
        let l = learner();
        let (clean, noisy) = (approach(0.0), approach(0.01));
        let mut camera = Vec::new();
        // A clean camera's fit spans `smooth_clean` views either side, a noisy one's `smooth`.
        assert_eq!((l.smoothing(true), l.smoothing(false)), (1, 3));
        // One goal decides alone: exact frames are clean, noisy ones are not.
        assert!(l.reads_clean(&mut camera, &clean));
        assert!(camera[0] >= 5.0, "{camera:?}");
        camera.clear();
        assert!(!l.reads_clean(&mut camera, &noisy));
        assert!(camera[0] < 2.0, "{camera:?}");
        // After 60 noisy goals, clean ones are smoothed as noisy until they are the latest
        // goals' majority; the record keeps only the latest goals.
        let mut camera = vec![camera[0]; 60];
        let switched = (1..=CAMERA_GOALS)
            .find(|_| l.reads_clean(&mut camera, &clean))
            .unwrap();
        // The 50th: the latest 100 are then 50 noisy and 50 clean, and the median of an even
        // count is the upper middle one.
        assert_eq!(CAMERA_GOALS, 100);
        assert_eq!(switched, 50);
        for _ in 0..200 {
            l.reads_clean(&mut camera, &clean);
        }
        assert_eq!(camera.len(), CAMERA_GOALS);
        // Frames without the object say nothing and leave the record as it is.
        let mut blind = clean.clone();
        for o in &mut blind {
            o.visible = false;
        }
        assert!(l.reads_clean(&mut camera, &blind));
        assert_eq!(camera.len(), CAMERA_GOALS);
    }

    /// A learner that trains 5 iterations, `clean` while the camera reads clean, and within a
    /// goal at most `within` samples × iterations; a bin per tick, by the time left.
    fn iterating(clean: u64, within: u64) -> LandLearner {
        let mut l = learner();
        l.cfg.train.max_iters = 5;
        l.cfg.train_clean_iters = clean;
        l.cfg.within_work = within;
        l.cfg.bins = vec![BinAxis {
            input: 6,
            lo: 0.0,
            hi: 1.6,
            parts: 40,
            log: false,
        }];
        l
    }

    /// An approach whose commands vary, so that the samples have something to teach.
    fn varied(mut frames: Vec<Observation>) -> Vec<Observation> {
        for (k, o) in frames.iter_mut().enumerate() {
            o.accelerations_rad_s2 = vec![(0.7 * k as f64).sin()];
            o.velocities_rad_s = vec![1.0 + 0.1 * (0.3 * k as f64).cos()];
        }
        frames
    }

    /// The network `l` trains on `frames` after the goal (or, `within`, during it).
    fn trained_on(mut l: LandLearner, frames: &[Observation], within: bool) -> Vec<f64> {
        let (mut bins, mut camera) = (l.empty_bins(), vec![]);
        if within {
            return l.fit_within(&bins, &camera, 0, frames, 1.6).unwrap().params;
        }
        l.fit_goal(&mut bins, &mut camera, 0, frames, 1.6, false)
            .map(|(n, _)| n.params.clone())
            .unwrap()
    }

    #[test]
    fn a_clean_camera_trains_longer_and_a_noisy_one_as_configured() {
        // The same goal learned by a learner that trains a clean camera's retrains 30
        // iterations longer and by one that does not: the networks differ exactly when the
        // camera reads clean.
        let (clean, noisy) = (varied(approach(0.0)), varied(approach(0.01)));
        let net_of =
            |extra: u64, frames: &[Observation]| trained_on(iterating(5 + extra, 0), frames, false);
        assert_ne!(net_of(0, &clean), net_of(30, &clean));
        assert_eq!(net_of(0, &noisy), net_of(30, &noisy));
    }

    #[test]
    fn a_retrain_within_a_goal_on_fewer_samples_takes_more_iterations_for_the_same_work() {
        assert_eq!(within_iters(10_000, 1000), 10);
        assert_eq!(within_iters(10_000, 500), 20);
        assert_eq!(within_iters(10_000, 3000), 4);
        assert_eq!(within_iters(10_000, 0), 10_000);
        assert_eq!(within_iters(10, 5000), 1);
        assert_eq!(within_iters(u64::MAX, 1), u64::MAX);
    }

    #[test]
    fn a_retrain_within_a_goal_stops_at_its_own_iterations_and_one_after_it_does_not() {
        let clean = varied(approach(0.0));
        // The goal's samples, as many as a retrain within it trains on.
        let n = {
            let mut l = iterating(35, 0);
            let (mut bins, mut camera) = (l.empty_bins(), vec![]);
            l.fit_goal(&mut bins, &mut camera, 0, &clean, 1.6, false);
            bins.len()
        };
        let work = 7 * n as u64;
        let short = trained_on(iterating(7, 0), &clean, true);
        assert_ne!(short, trained_on(iterating(35, 0), &clean, true));
        // Limited within the goal to 7 iterations' work, the long learner trains there as
        // the short one...
        assert_eq!(trained_on(iterating(35, work), &clean, true), short);
        // ...and as itself after the goal.
        assert_eq!(
            trained_on(iterating(35, work), &clean, false),
            trained_on(iterating(35, 0), &clean, false)
        );
        assert_ne!(
            trained_on(iterating(35, work), &clean, false),
            trained_on(iterating(7, 0), &clean, false)
        );
    }

    #[test]
    fn a_tick_relearned_in_hindsight_is_the_sample_its_landing_time_would_have_given() {
        let (frames, tau_d) = (approach(0.0), 1.6);
        let own = learner().samples_of(&frames, tau_d, 0);
        let both = relabelling(2.0).samples_of(&frames, tau_d, 0);
        // Every tick's own sample comes first, then its hindsight one if any.
        let (mut k, mut extra) = (0, vec![]);
        for s in &both {
            if k < own.len() && *s == own[k] {
                k += 1;
            } else {
                extra.push((own[k - 1].0[6], s));
            }
        }
        assert_eq!(k, own.len());
        assert!(extra.len() >= 10, "{} of {}", extra.len(), own.len());
        for (t_left, (input, output)) in extra {
            // The tick began at τd − t_left; with the hindsight τd' the same tick is this
            // sample, met in depth exactly, and at most two goal durations (3.2 s) ahead.
            let began = tau_d - t_left;
            let tau2 = began + input[6];
            assert!(input[5].abs() < 1e-9, "{input:?}");
            assert!(tau2 - began <= 3.2 + 0.04, "{tau2}");
            let direct = learner().samples_of(&frames, tau2, 0);
            let same = direct
                .iter()
                .find(|(d, _)| (d[6] - input[6]).abs() < 1e-9)
                .expect("the tick's sample at τd'");
            for c in 0..input.len() {
                assert!(
                    (same.0[c] - input[c]).abs() < 1e-9,
                    "{c}: {same:?} {input:?}"
                );
            }
            assert_eq!(&same.1, output);
        }
    }
}
