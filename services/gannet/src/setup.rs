//! From the run file and the robot description to the configuration of every service.

use std::path::PathBuf;

use anyhow::{Context, Result};

use gannet_controller::{
    BroydenPolicy, ControllerConfig, IbvsPolicy, Interaction, OraclePolicy, PolicyConfig,
    ReachPolicy,
};
use gannet_experiment::{Experiment, GoalMaker, GoalSpec, LandTask, ReachTask, Task};
use gannet_learner::{
    BinKey, LateDecay, LearnerConfig, ReachLearnerConfig, SetpointLimit, StepLimit, Thresholds,
};
use gannet_neural::{AreaFeature, BinAxis, Method, Reach, TrainConfig};
use gannet_plant::Plant;
use gannet_sim::profile::load_robot;
use gannet_sim::{Profile, RobotModel, RobotSource, Simulator};

pub use crate::config::{AreaArg, ControllerArg, InteractionArg, OptimizerArg, RunFile, SetupArg};

/// How the controller and learner of a run are configured.
#[derive(Debug)]
pub struct Services {
    pub controller: ControllerConfig,
    pub learner: LearnerConfig,
    /// Where the learner keeps its state (none: in memory only).
    pub state_dir: Option<std::path::PathBuf>,
}

/// Everything the services of one run are built from.
#[derive(Debug, Clone)]
pub struct Setup {
    pub robot: String,
    pub model: RobotModel,
    pub profile: Profile,
    pub reach: Reach,
    pub seed: u64,
    pub run: RunFile,
    pub spec: GoalSpec,
    /// Setup II's observation noise (centroid σ in pixels, area σ relative): the run file's
    /// `land.experiment.noise_level` times the camera's noise unit, once measured
    /// ([`crate::noise_unit`]); none until then.
    pub land_noise: (f64, f64),
}

impl Setup {
    /// The arm's joints by name, in the order of the joint vectors on the wire.
    pub fn joint_names(&self) -> Vec<String> {
        self.model
            .chain
            .joints
            .iter()
            .map(|j| j.name.clone())
            .collect()
    }

    /// Loads the run's robot and checks the run against it.
    pub fn load(run: &RunFile) -> Result<Self> {
        let r = &run.robot;
        let source = RobotSource::parse(&r.urdf).context("[robot] urdf")?;
        let (model, profile) = load_robot(&source, r.profile.as_deref(), &r.profile_dirs)
            .with_context(|| format!("loading robot {source}"))?;
        let reach = Reach {
            area: match run.reach.area_feature {
                AreaArg::Raw => AreaFeature::Raw,
                AreaArg::InvSqrt => AreaFeature::InvSqrt,
            },
            hand: model.hand.clone(),
            context: model.context.clone(),
        };
        let e = &run.reach.experiment;
        let spec = GoalSpec {
            max_steps: e.max_steps.get(),
            noise_centroid_px: e.noise_px.get(),
            noise_area_frac: e.noise_area.get(),
            ..GoalSpec::default()
        };
        Ok(Self {
            robot: model.chain.robot_name.clone(),
            model,
            profile,
            reach,
            seed: run.seed,
            run: run.clone(),
            spec,
            land_noise: (0.0, 0.0),
        })
    }

    /// The first camera frame of this setup's first goal (for payload sizes and tests).
    pub fn sample_frame(&self) -> Result<gannet_schema::CameraFrame> {
        let goal = self.experiment(1, u32::MAX, 0.0).start()?;
        self.plant()
            .on_goal(&goal)?
            .into_iter()
            .find_map(|o| match o {
                gannet_plant::Out::Frame(f) => Some(f),
                _ => None,
            })
            .context("the plant grabbed no frame at the start of a goal")
    }

    /// The identity of a state this run's `service` keeps, shaped by `settings`.
    pub fn identity(&self, settings: &str) -> gannet_store::Identity {
        let setup = format!("{:?}", self.run.setup).to_lowercase();
        gannet_store::Identity::new(&self.robot, &setup, self.seed, settings)
    }

    /// Where this run's plant keeps its state: the arm's, shaped by the robot and profile.
    pub fn keep_plant(&self, dir: PathBuf) -> gannet_plant::Keep {
        gannet_plant::Keep {
            dir,
            id: self.identity(&format!("{:?} {:?}", self.model.chain, self.profile)),
        }
    }

    pub fn plant(&self) -> Plant {
        Plant::new(Simulator::new(self.model.clone(), &self.profile))
    }

    /// The controller and learner of this run's setup; `which` controller drives the arm.
    pub fn services(&self, which: ControllerArg) -> Services {
        match self.run.setup {
            SetupArg::Reach => Services {
                controller: self.controller(which),
                learner: LearnerConfig::Reach(self.learner()),
                state_dir: None,
            },
            SetupArg::Land => Services {
                controller: ControllerConfig {
                    policy: PolicyConfig::Land(self.lander()),
                    ..self.controller(ControllerArg::Learned)
                },
                learner: LearnerConfig::Land(self.land_learner()),
                state_dir: None,
            },
        }
    }

    fn controller(&self, which: ControllerArg) -> ControllerConfig {
        let policy = match which {
            ControllerArg::Learned => PolicyConfig::Reach(ReachPolicy {
                reach: self.reach.clone(),
                explore_rad: self.run.reach.controller.explore_rad.get(),
                max_step_rad: self.run.reach.learner.step_max_rad.get(),
                seed: self.seed,
            }),
            ControllerArg::Oracle => PolicyConfig::Oracle(OraclePolicy {
                reach: self.reach.clone(),
                model: Box::new(self.model.clone()),
                focal_px: self.profile.camera.focal_px,
            }),
            ControllerArg::Broyden => {
                let b = &self.run.reach.broyden;
                PolicyConfig::Broyden(BroydenPolicy {
                    rate: b.rate.get(),
                    learn_above_rad: b.learn_above_rad.get(),
                    ..BroydenPolicy::new(
                        self.reach.clone(),
                        b.gain.get(),
                        b.damping.get(),
                        b.max_step_rad.get(),
                        b.explore_rad.get(),
                        f64::from(self.profile.camera.width_px),
                    )
                })
            }
            ControllerArg::Ibvs => {
                let b = &self.run.reach.ibvs;
                PolicyConfig::Ibvs(IbvsPolicy {
                    reach: self.reach.clone(),
                    model: Box::new(self.model.clone()),
                    focal_px: self.profile.camera.focal_px,
                    target_radius_m: self.spec.target_radius_m,
                    gain: b.gain.get(),
                    damping: b.damping.get(),
                    max_step_rad: b.max_step_rad.get(),
                    interaction: match b.interaction {
                        InteractionArg::Current => Interaction::Current,
                        InteractionArg::Desired => Interaction::Desired,
                        InteractionArg::Mean => Interaction::Mean,
                    },
                })
            }
        };
        ControllerConfig {
            policy,
            weights_lag: 2,
            learner_grace_s: self.run.controller.learner_grace_s.get(),
            learner_stall_s: self.run.controller.learner_stall_s.get(),
        }
    }

    /// The experiment of a landing run (Setup II).
    pub fn landing(&self, goals: u32) -> Experiment<LandTask> {
        Experiment::new(
            goals,
            LandTask {
                maker: self.land_maker(),
            },
        )
    }

    fn learner(&self) -> ReachLearnerConfig {
        let (l, t) = (&self.run.learner, &self.run.reach.learner);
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
        ReachLearnerConfig {
            reach: self.reach.clone(),
            hidden: l.hidden.get(),
            difference: !t.plain_network,
            bins: self.reach.default_bins(
                c.width_px,
                c.height_px,
                &ranges,
                t.bins_xi.get(),
                t.bins_area.get(),
                t.bins_joint.get(),
            ),
            key: if t.bins_end == 0 {
                BinKey::Start
            } else {
                BinKey::StartAndEnd { parts: t.bins_end }
            },
            max_samples: t.max_samples.get(),
            pairs_per_goal: t.pairs_per_goal.get(),
            train_samples: t.train_samples.get(),
            surprise: Thresholds {
                mean: t.surprise.get(),
                median: t.surprise_median.get(),
                median_alone: t.surprise_median_alone.get(),
                askew_deg: t.askew_deg.get(),
                askew_lasting_deg: t.askew_lasting_deg.get(),
                turned_ratio: t.turned_ratio.get(),
                turned_ratio_loose: t.turned_ratio_loose.get(),
                turned_map_deg: t.turned_map_deg.get(),
                surprise_turned: t.surprise_turned.get(),
            },
            train: reach_train_config(&self.run),
            after_change_goals: t.after_change_goals,
            after_change_iters: u64::from(t.after_change_iters.get()),
            fine_after_change_goals: t.fine_after_change_goals,
            min_spread: t.min_spread.get(),
            late_decay: LateDecay {
                weight_decay: t.late_decay.get(),
                decay_samples: t.late_decay_samples.get(),
            },
            step_limit: StepLimit {
                min_rad: t.step_min_rad.get(),
                growth: t.step_growth.get(),
                max_rad: t.step_max_rad.get(),
            },
            setpoint_limit: SetpointLimit {
                growth: t.setpoint_growth.get(),
                min: vec![1.0, 1.0, 1e-4],
            },
            seed: self.seed,
        }
    }

    /// Setup II's network layout: the same hand and context joints as Setup I, n = 2, local
    /// fits as the run file says.
    pub fn land(&self) -> gannet_neural::Land {
        gannet_neural::Land {
            hand: self.model.hand.clone(),
            context: self.model.context.clone(),
            n: 2,
            window: self.run.land.window.get(),
            order: self.run.land.order.get(),
        }
    }

    pub fn lander(&self) -> gannet_controller::LanderConfig {
        let c = &self.run.land.controller;
        gannet_controller::LanderConfig {
            land: self.land(),
            explore_rad_s2: c.explore_rad_s2,
            explore_hold_ticks: c.explore_hold_ticks,
            max_rad_s2: 3.0,
            gain: c.gain.get(),
            brake_above: c.brake,
            brake_ahead: c.brake_ahead.get(),
            finish_ticks: c.finish_ticks,
            end_frames: c.end_frames,
            end_memory: c.end_memory.get(),
            seed: self.seed,
        }
    }

    pub fn land_learner(&self) -> gannet_learner::LandLearnerConfig {
        let t = &self.run.land.learner;
        let land = self.land();
        // The constraint now (x, y in pixels of centroid over depth, z around 1 at rest and
        // 0 on the trajectory), and the context joints over their ranges.
        let axis = |input, lo, hi, parts: u32| BinAxis {
            input,
            lo,
            hi,
            parts,
            log: false,
        };
        let (now, after) = (t.bins_now.get(), t.bins_after.get());
        let mut bins = vec![
            axis(0, -64.0, 64.0, now),
            axis(1, -64.0, 64.0, now),
            axis(2, -1.0, 2.0, now),
            // The constraint one tick later: which way the tick moved it.
            axis(3, -64.0, 64.0, after),
            axis(4, -64.0, 64.0, after),
            axis(5, -1.0, 2.0, after),
        ];
        for (k, &i) in self.model.context.iter().enumerate() {
            let j = &self.model.chain.joints[i];
            bins.push(axis(
                7 + k,
                j.lower.max(-std::f64::consts::PI),
                j.upper.min(std::f64::consts::PI),
                t.bins_joint.get(),
            ));
        }
        gannet_learner::LandLearnerConfig {
            land,
            bins,
            hidden: self.run.learner.hidden.get(),
            max_samples: 5000,
            train: land_train_config(&self.run),
            train_clean_iters: t.train_iters_clean,
            within_work: t.within_work,
            smooth: t.smooth,
            smooth_clean: t.smooth_clean,
            clean_above: t.clean_above.get(),
            relabel: t.relabel.get(),
            seed: self.seed,
        }
    }

    pub fn land_maker(&self) -> gannet_experiment::LandMaker {
        gannet_experiment::LandMaker::new(
            self.model.clone(),
            self.profile.clone(),
            gannet_experiment::LandSpec {
                noise_centroid_px: self.land_noise.0,
                noise_area_frac: self.land_noise.1,
                learn_every: self.run.land.learn_every,
                learn_within: self.run.land.learn_within.unwrap_or(u32::MAX),
                ..gannet_experiment::LandSpec::default()
            },
            self.seed,
        )
    }

    /// The experiment of a reaching run (Setup I): `goals` goals, the camera turned by
    /// `rotate_deg` from goal `rotate_at` on.
    pub fn experiment(&self, goals: u32, rotate_at: u32, rotate_deg: f64) -> Experiment<ReachTask> {
        let maker = GoalMaker::new(
            self.model.clone(),
            self.profile.clone(),
            self.spec.clone(),
            self.seed,
        );
        Experiment::new(
            goals,
            ReachTask {
                maker,
                rotate_camera_at: rotate_at,
                rotate_camera_deg: rotate_deg,
            },
        )
    }
}

/// Setup I's training as the run file says.
pub fn reach_train_config(run: &RunFile) -> TrainConfig {
    let t = &run.reach.learner;
    TrainConfig {
        line_curvature: t.line_curvature.get(),
        weight_decay: t.weight_decay.get(),
        decay_samples: t.decay_samples.get(),
        ..train_config(run)
    }
}

/// Setup II's training as the run file says.
pub fn land_train_config(run: &RunFile) -> TrainConfig {
    let t = &run.land.learner;
    TrainConfig {
        line_curvature: t.line_curvature.get(),
        weight_decay: t.weight_decay.get(),
        decay_samples: t.decay_samples.get(),
        ..train_config(run)
    }
}

/// The training both setups share (`[learner]`).
fn train_config(run: &RunFile) -> TrainConfig {
    let l = &run.learner;
    TrainConfig {
        method: match l.optimizer {
            OptimizerArg::Cg => Method::ConjugateGradient,
            OptimizerArg::Lbfgs => Method::Lbfgs {
                memory: l.lbfgs_memory.get() as usize,
            },
        },
        max_iters: l.train_iters,
        threads: l.threads.get(),
        ..TrainConfig::default()
    }
}
