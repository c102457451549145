//! From flags and the robot description to the configuration of every service.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};

use gannet_controller::{ControllerConfig, Policy};
use gannet_experiment::{Experiment, ExperimentConfig, GoalMaker, GoalSpec};
use gannet_learner::{BinKey, LearnerConfig, SetpointLimit, StepLimit};
use gannet_neural::land::Within;
use gannet_neural::{AreaFeature, BinAxis, Reach, TrainConfig};
use gannet_plant::Plant;
use gannet_sim::profile::load_robot;
use gannet_sim::{Profile, RobotModel, Simulator};

/// The levers of learning, with the defaults `gannet up` runs.
#[derive(Debug, Clone, clap::Args)]
pub struct Tuning {
    /// Train a plain network instead of the difference network N(ξ, Δξ, θ) − N(ξ, 0, θ).
    #[arg(long)]
    pub plain_network: bool,
    /// L2 weight decay of training (what keeps the first, few-sample networks smooth).
    #[arg(long, default_value_t = 1e-4)]
    pub weight_decay: f64,
    /// The weight decay is stronger while there are few samples: λ = decay·(1 + this / n).
    #[arg(long, default_value_t = 1000.0)]
    pub decay_samples: f64,
    /// Hidden units of the network.
    #[arg(long, default_value_t = 40)]
    pub hidden: usize,
    /// Conjugate-gradient iterations per retrain (after every goal; in Setup II while the
    /// camera reads noisy, see --land-train-iters-clean).
    #[arg(long, default_value_t = 25)]
    pub train_iters: u64,
    /// Size of the random moves before any weights exist, radians per joint.
    #[arg(long, default_value_t = 0.05)]
    pub explore_rad: f64,
    /// Step limit: this times the largest rotation the samples hold.
    #[arg(long, default_value_t = 1.5)]
    pub step_growth: f64,
    /// Visual setpoint limit: this times the largest feature change the samples hold.
    #[arg(long, default_value_t = 1.5)]
    pub setpoint_growth: f64,
    /// Largest step per joint, radians.
    #[arg(long, default_value_t = 1.0)]
    pub step_max_rad: f64,
    /// Bins along ξx and ξy of the start observation.
    #[arg(long, default_value_t = 8)]
    pub bins_xi: u32,
    /// Bins along ln ξA of the start observation.
    #[arg(long, default_value_t = 8)]
    pub bins_area: u32,
    /// Bins along each context joint.
    #[arg(long, default_value_t = 8)]
    pub bins_joint: u32,
    /// Also bin by the end observation, with this many parts per component (0: the paper's
    /// bins over the start only).
    #[arg(long, default_value_t = 8)]
    pub bins_end: u32,
    /// Most learning samples kept in the bins.
    #[arg(long, default_value_t = 30000)]
    pub max_samples: usize,
    /// Pairs of frames offered to the bins per goal (a seeded random choice).
    #[arg(long, default_value_t = 600)]
    pub pairs_per_goal: usize,
    /// Samples one retrain fits (a seeded random choice of those kept).
    #[arg(long, default_value_t = 2500)]
    pub train_samples: usize,
    /// Change detection: forget earlier samples when the network's error on the samples of
    /// two goals in a row exceeds this many times its training error (0: never).
    #[arg(long, default_value_t = 30.0)]
    pub surprise: f64,
    /// How the network sees the area: raw (the paper) or inv-sqrt (1/√ξA, linear in depth).
    #[arg(long, value_enum, default_value_t = AreaArg::InvSqrt)]
    pub area_feature: AreaArg,
    /// Commands per goal at most.
    #[arg(long, default_value_t = 5)]
    pub max_steps: u32,
    /// Gaussian noise on the observed centroid, pixels (standard deviation).
    #[arg(long, default_value_t = 0.0)]
    pub noise_px: f64,
    /// Gaussian noise on the observed area, relative (standard deviation).
    #[arg(long, default_value_t = 0.0)]
    pub noise_area: f64,
    /// Setup II: frames in one local polynomial fit of the features.
    #[arg(long, default_value_t = 3)]
    pub land_window: usize,
    /// Setup II: degree of the local polynomial fit. 2 over 3 frames passes through them, so
    /// the slope a1 is that at the newest frame, not a tick behind as with a line (1): over
    /// goals 101–200 of seeds 1–3 it landed about twice as close (mean 14–18 mm against
    /// 26–45 mm), but it differentiates noise more.
    #[arg(long, default_value_t = 2)]
    pub land_order: usize,
    /// Setup II: how much of the time-to-contact constraint one tick asks to close (1: all
    /// of it, the paper's N(r[i], 0, …)).
    #[arg(long, default_value_t = 1.0)]
    pub land_gain: f64,
    /// Setup II: the last ticks before τd flown on the blind finish's plan even with the
    /// object in view (near τd the constraint no longer says how to come to rest).
    #[arg(long, default_value_t = 5)]
    pub land_finish_ticks: u32,
    /// Setup II: the blind finish aims where a fit of each hand joint in the three
    /// scale-free features puts the camera on the object; a view's weight in that fit falls
    /// by e every this many views back.
    #[arg(long, default_value_t = 5.0)]
    pub land_end_memory: f64,
    /// Setup II: a goal with fewer than 15 views (3 per coefficient of that fit) aims where
    /// the path of the last this many views (each hand joint a quadratic in the depth
    /// feature) reaches the object instead.
    #[arg(long, default_value_t = 10)]
    pub land_end_frames: usize,
    /// Setup II: the learner fits the constraint each tick achieved centred on its frame,
    /// over this many views either side (0: at the newest frame, as the controller must),
    /// while the camera is noisy.
    #[arg(long, default_value_t = 3)]
    pub land_smooth: usize,
    /// Setup II: as --land-smooth, while the camera is clean (see --land-clean-above).
    #[arg(long, default_value_t = 2)]
    pub land_smooth_clean: usize,
    /// Setup II: the camera counts as clean while the median of the last 100 goals' depth
    /// signal-to-noise (log10 of how much a tick's change of acceleration moves the depth
    /// feature against the noise, as variances; the learner reads it from each goal's
    /// frames) is at least this. Seed 1 reads 2.75 at noise level 0, 1.0 at level 3.
    /// A large value smooths always as --land-smooth says.
    #[arg(long, default_value_t = 1.75)]
    pub land_clean_above: f64,
    /// Setup II: conjugate-gradient iterations per retrain while the camera reads clean (see
    /// --land-clean-above); --train-iters otherwise.
    #[arg(long, default_value_t = 80)]
    pub land_train_iters_clean: u64,
    /// Setup II: the learner also learns each tick in hindsight as one of the landing whose
    /// τd it suited (met the depth constraint exactly), if that τd lies at most this many
    /// goal durations ahead (0: not).
    #[arg(long, default_value_t = 2.0)]
    pub land_relabel: f64,
    /// Setup II: the learner also retrains every this many ticks of the goal being flown, and
    /// the controller flies the rest of the goal on those weights (it waits for them), as the
    /// paper's loop learns on every tick; 0: only after each goal, and goal k flies on the
    /// weights trained through goal k − 2. Each retrain within a goal costs the bus run a
    /// wait for the learner.
    #[arg(long, default_value_t = 10)]
    pub land_learn_every: u32,
    /// Setup II: learn within the first this many goals only (--land-learn-every; without
    /// it, within every goal); the goals after fly on the weights trained through goal k − 2,
    /// without the waits.
    #[arg(long)]
    pub land_learn_within: Option<u32>,
    /// Setup II: brake instead of asking the network while the depth constraint r_z stands
    /// above 1 by more than this (the arm moving away from the object).
    #[arg(long, default_value_t = 0.2)]
    pub land_brake: f64,
    /// Setup II: size of the random accelerations before a network exists (and on each
    /// goal's first frames, before a fit), rad/s². Larger ones show the first network more
    /// of how commands move the constraint, and move fast enough for some ticks to be
    /// learned in hindsight (--land-relabel).
    #[arg(long, default_value_t = 3.0)]
    pub land_explore: f64,
    /// Setup II: while exploring, each joint's speed is damped away over this many ticks, so
    /// the arm shakes about where it started rather than drifting off.
    #[arg(long, default_value_t = 5.0)]
    pub land_explore_hold: f64,
    /// Seconds the controller waits for a learner that is not alive (at the start, or after
    /// it went) before it goes on with the newest weights it holds.
    #[arg(long, default_value_t = 5.0)]
    pub learner_grace: f64,
    /// Seconds the controller waits for weights from a learner that is alive but sends none
    /// of those awaited (one given another --land-learn-every, say) before it warns and goes
    /// on with the newest weights it holds.
    #[arg(long, default_value_t = 30.0)]
    pub learner_stall: f64,
    /// Observations vision keeps for a learner that restarts or briefly loses the network
    /// (≈ 100 bytes each; 50000 cover ~15 s of the loop at full speed).
    #[arg(long, default_value_t = 50_000)]
    pub observation_cache: usize,
}

impl Tuning {
    /// The defaults, as `gannet up` runs them.
    pub fn defaults() -> Self {
        #[derive(clap::Parser)]
        struct Flags {
            #[command(flatten)]
            tuning: Tuning,
        }
        <Flags as clap::Parser>::parse_from(["gannet"]).tuning
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum AreaArg {
    Raw,
    InvSqrt,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ControllerArg {
    Learned,
    Oracle,
}

/// Everything the services of one run are built from.
#[derive(Debug, Clone)]
pub struct Setup {
    pub robot: String,
    pub model: RobotModel,
    pub profile: Profile,
    pub reach: Reach,
    pub seed: u64,
    pub tuning: Tuning,
    pub spec: GoalSpec,
}

/// The folder that holds the shipped robot profiles: `deploy/robots` next to the URDF's
/// checkout, found from the working directory.
pub fn deploy_robots() -> PathBuf {
    PathBuf::from("deploy/robots")
}

impl Setup {
    pub fn load(urdf: &Path, profile: Option<&Path>, seed: u64, tuning: Tuning) -> Result<Self> {
        let (model, profile) = load_robot(urdf, profile, &deploy_robots())
            .with_context(|| format!("loading robot {}", urdf.display()))?;
        if tuning.hidden == 0 {
            bail!("--hidden must be at least 1");
        }
        if tuning.max_steps == 0 {
            bail!("--max-steps must be at least 1");
        }
        if !(tuning.explore_rad > 0.0 && tuning.step_growth > 0.0 && tuning.step_max_rad > 0.0) {
            bail!("--explore-rad, --step-growth and --step-max-rad must be positive");
        }
        if tuning.bins_xi == 0 || tuning.bins_area == 0 || tuning.bins_joint == 0 {
            bail!("--bins-xi, --bins-area and --bins-joint must be at least 1");
        }
        if tuning.land_order == 0 || tuning.land_window <= tuning.land_order {
            bail!("--land-order must be at least 1 and --land-window more than --land-order");
        }
        if !(tuning.land_gain > 0.0 && tuning.land_gain <= 1.0) {
            bail!("--land-gain must be in (0, 1]");
        }
        if !(tuning.land_relabel >= 0.0 && tuning.land_relabel.is_finite()) {
            bail!("--land-relabel must be zero (off) or a positive number of goal durations");
        }
        if !(tuning.land_end_memory > 0.0 && tuning.land_end_memory.is_finite()) {
            bail!("--land-end-memory must be a positive number of views");
        }
        if tuning.land_clean_above.is_nan() {
            bail!("--land-clean-above must be a number (a large one smooths always)");
        }
        if !(tuning.learner_grace >= 0.0) {
            bail!("--learner-grace must be zero or more seconds");
        }
        if !(tuning.learner_stall > 0.0) {
            bail!("--learner-stall must be more than zero seconds (inf: wait for ever)");
        }
        if tuning.observation_cache == 0 {
            bail!("--observation-cache must be at least 1");
        }
        if tuning.noise_px < 0.0 || tuning.noise_area < 0.0 {
            bail!("--noise-px and --noise-area cannot be negative");
        }
        let reach = Reach {
            area: match tuning.area_feature {
                AreaArg::Raw => AreaFeature::Raw,
                AreaArg::InvSqrt => AreaFeature::InvSqrt,
            },
            hand: model.hand.clone(),
            context: model.context.clone(),
        };
        let spec = GoalSpec {
            max_steps: tuning.max_steps,
            noise_centroid_px: tuning.noise_px,
            noise_area_frac: tuning.noise_area,
            ..GoalSpec::default()
        };
        Ok(Self {
            robot: model.chain.robot_name.clone(),
            model,
            profile,
            reach,
            seed,
            tuning,
            spec,
        })
    }

    /// The first camera frame of this setup's first goal (for payload sizes and tests).
    pub fn sample_frame(&self) -> Result<gannet_schema::CameraFrame> {
        let goal = self
            .experiment(1, u32::MAX, 0.0)
            .start()
            .map_err(|e| anyhow::anyhow!(e))?;
        self.plant()
            .on_goal(&goal)?
            .into_iter()
            .find_map(|o| match o {
                gannet_plant::Out::Frame(f) => Some(f),
                _ => None,
            })
            .context("the plant grabbed no frame at the start of a goal")
    }

    pub fn plant(&self) -> Plant {
        Plant::new(Simulator::new(self.model.clone(), &self.profile))
    }

    pub fn controller(&self, which: ControllerArg) -> ControllerConfig {
        ControllerConfig {
            reach: self.reach.clone(),
            policy: match which {
                ControllerArg::Learned => Policy::Learned,
                ControllerArg::Oracle => Policy::Oracle {
                    model: Box::new(self.model.clone()),
                    focal_px: self.profile.camera.focal_px,
                },
            },
            explore_rad: self.tuning.explore_rad,
            seed: self.seed,
            weights_lag: 2,
            learner_grace_s: self.tuning.learner_grace,
            learner_stall_s: self.tuning.learner_stall,
            lander: None,
            within: Within { every: 0, goals: 0 },
        }
    }

    /// The controller of a landing run (Setup II).
    pub fn land_controller(&self) -> ControllerConfig {
        ControllerConfig {
            lander: Some(self.lander()),
            within: self.within(),
            ..self.controller(ControllerArg::Learned)
        }
    }

    /// The learner of a landing run (Setup II).
    pub fn land_learner_service(&self) -> LearnerConfig {
        LearnerConfig {
            land: Some(self.land_learner()),
            ..self.learner()
        }
    }

    /// The experiment of a landing run (Setup II).
    pub fn landing(&self, goals: u32) -> gannet_experiment::Landing {
        gannet_experiment::Landing::new(goals, self.land_maker())
    }

    pub fn learner(&self) -> LearnerConfig {
        let t = &self.tuning;
        let ranges: Vec<(f64, f64)> = self
            .model
            .context
            .iter()
            .map(|&i| {
                let j = &self.model.chain.joints[i];
                let (lo, hi) = (
                    j.lower.max(-std::f64::consts::PI),
                    j.upper.min(std::f64::consts::PI),
                );
                (lo, hi)
            })
            .collect();
        let c = &self.profile.camera;
        LearnerConfig {
            reach: self.reach.clone(),
            hidden: t.hidden,
            difference: !t.plain_network,
            bins: self.reach.default_bins(
                c.width_px,
                c.height_px,
                &ranges,
                t.bins_xi,
                t.bins_area,
                t.bins_joint,
            ),
            key: if t.bins_end == 0 {
                BinKey::Start
            } else {
                BinKey::StartAndEnd { parts: t.bins_end }
            },
            max_samples: t.max_samples,
            pairs_per_goal: t.pairs_per_goal,
            train_samples: t.train_samples,
            surprise: t.surprise,
            train: TrainConfig {
                max_iters: t.train_iters,
                weight_decay: t.weight_decay,
                decay_samples: t.decay_samples,
                ..TrainConfig::default()
            },
            step_limit: StepLimit {
                min_rad: t.explore_rad,
                growth: t.step_growth,
                max_rad: t.step_max_rad,
            },
            setpoint_limit: SetpointLimit {
                growth: t.setpoint_growth,
                min: vec![1.0, 1.0, 1e-4],
            },
            seed: self.seed,
            land: None,
        }
    }

    /// Setup II's network layout: the same hand and context joints as Setup I, n = 2, local
    /// fits as the flags say (a line through the last 3 frames by default).
    pub fn land(&self) -> gannet_neural::Land {
        gannet_neural::Land {
            hand: self.model.hand.clone(),
            context: self.model.context.clone(),
            n: 2,
            window: self.tuning.land_window,
            order: self.tuning.land_order,
        }
    }

    pub fn lander(&self) -> gannet_controller::LanderConfig {
        gannet_controller::LanderConfig {
            land: self.land(),
            explore_rad_s2: self.tuning.land_explore,
            explore_hold_ticks: self.tuning.land_explore_hold,
            max_rad_s2: 3.0,
            gain: self.tuning.land_gain,
            brake_above: self.tuning.land_brake,
            finish_ticks: self.tuning.land_finish_ticks,
            end_frames: self.tuning.land_end_frames,
            end_memory: self.tuning.land_end_memory,
            seed: self.seed,
        }
    }

    /// Which landing goals, and which of their frames, are learned within.
    pub fn within(&self) -> Within {
        Within {
            every: self.tuning.land_learn_every,
            goals: self.tuning.land_learn_within.unwrap_or(u32::MAX),
        }
    }

    pub fn land_learner(&self) -> gannet_learner::LandLearnerConfig {
        let t = &self.tuning;
        let land = self.land();
        // The constraint now (x, y in pixels of centroid over depth, z around 1 at rest and
        // 0 on the trajectory), and the context joints over their ranges.
        let mut bins = vec![
            BinAxis {
                input: 0,
                lo: -64.0,
                hi: 64.0,
                parts: 8,
                log: false,
            },
            BinAxis {
                input: 1,
                lo: -64.0,
                hi: 64.0,
                parts: 8,
                log: false,
            },
            BinAxis {
                input: 2,
                lo: -1.0,
                hi: 2.0,
                parts: 8,
                log: false,
            },
        ];
        // The constraint one tick later, coarser: which way the tick moved it.
        for (input, lo, hi) in [(3, -64.0, 64.0), (4, -64.0, 64.0), (5, -1.0, 2.0)] {
            bins.push(BinAxis {
                input,
                lo,
                hi,
                parts: 8,
                log: false,
            });
        }
        for (k, &i) in self.model.context.iter().enumerate() {
            let j = &self.model.chain.joints[i];
            bins.push(BinAxis {
                input: 7 + k,
                lo: j.lower.max(-std::f64::consts::PI),
                hi: j.upper.min(std::f64::consts::PI),
                parts: 8,
                log: false,
            });
        }
        gannet_learner::LandLearnerConfig {
            land,
            bins,
            hidden: t.hidden,
            max_samples: 5000,
            train: TrainConfig {
                max_iters: t.train_iters,
                weight_decay: t.weight_decay,
                decay_samples: t.decay_samples,
                ..TrainConfig::default()
            },
            train_clean_iters: t.land_train_iters_clean,
            smooth: t.land_smooth,
            smooth_clean: t.land_smooth_clean,
            clean_above: t.land_clean_above,
            relabel: t.land_relabel,
            within: self.within(),
            seed: self.seed,
        }
    }

    pub fn land_maker(&self) -> gannet_experiment::LandMaker {
        gannet_experiment::LandMaker::new(
            self.model.clone(),
            self.profile.clone(),
            gannet_experiment::LandSpec {
                noise_centroid_px: self.tuning.noise_px,
                noise_area_frac: self.tuning.noise_area,
                ..gannet_experiment::LandSpec::default()
            },
            self.seed,
        )
    }

    pub fn experiment(&self, goals: u32, rotate_at: u32, rotate_deg: f64) -> Experiment {
        let maker = GoalMaker::new(
            self.model.clone(),
            self.profile.clone(),
            self.spec.clone(),
            self.seed,
        );
        Experiment::new(
            ExperimentConfig {
                goals,
                rotate_camera_at: rotate_at,
                rotate_camera_deg: rotate_deg,
            },
            maker,
        )
    }
}
