//! Each service as its own process (`gannet plant|vision|controller|learner|experiment`),
//! Zenoh's own router (`gannet router`), and the options they share.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{anyhow, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};

use gannet_bus::{shutdown, Bus, Shutdown, ZenohOptions};

use crate::setup::{ControllerArg, Setup, Tuning};
use crate::up::{default_run_folder, finish, prepare_run_folder, SetupArg};

/// Zenoh's usual options, as the Zenoh examples spell them.
#[derive(Debug, Clone, clap::Args)]
pub struct ZenohArgs {
    /// A Zenoh configuration file (json5); ZENOH_CONFIG is read when this is not given.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Zenoh mode.
    #[arg(long, value_parser = ["peer", "client", "router"])]
    pub mode: Option<String>,
    /// Endpoints to connect to, e.g. tcp/127.0.0.1:7447.
    #[arg(short = 'e', long)]
    pub connect: Vec<String>,
    /// Endpoints to listen on.
    #[arg(short = 'l', long)]
    pub listen: Vec<String>,
    /// Turn multicast scouting off (do so in tests and on shared networks).
    #[arg(long)]
    pub no_multicast_scouting: bool,
}

impl ZenohArgs {
    pub fn options(&self) -> ZenohOptions {
        ZenohOptions {
            config: self.config.clone(),
            mode: self.mode.clone(),
            connect: self.connect.clone(),
            listen: self.listen.clone(),
            no_multicast_scouting: self.no_multicast_scouting,
        }
    }
}

/// What every service process needs: the bus and the robot.
#[derive(Debug, Clone, clap::Args)]
pub struct ServiceArgs {
    #[command(flatten)]
    pub zenoh: ZenohArgs,
    /// The robot's URDF; its name is the robot's name in the keys.
    #[arg(long, default_value = "deploy/robots/oscar6.urdf")]
    pub robot: PathBuf,
    /// The robot profile, instead of looking for one.
    #[arg(long)]
    pub profile: Option<PathBuf>,
    /// Seed of the run (every process of one run must share it).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Which task (every process of one run must share it): Setup I's reaching or Setup II's
    /// landing. The controller, learner and experiment differ; plant and vision do not.
    #[arg(long, value_enum, default_value_t = SetupArg::Reach)]
    pub setup: SetupArg,
    #[command(flatten)]
    pub tuning: Tuning,
}

impl ServiceArgs {
    fn setup(&self) -> Result<Setup> {
        Setup::load(
            &self.robot,
            self.profile.as_deref(),
            self.seed,
            self.tuning.clone(),
        )
    }
}

/// Which service a process runs, with the settings only it has.
#[derive(Debug, Clone, clap::Subcommand)]
pub enum ServiceCommand {
    /// Run the plant (the simulated arm and camera) in this process, until Ctrl-C.
    Plant(ServiceArgs),
    /// Run vision (frames to observations) in this process, until Ctrl-C.
    Vision(ServiceArgs),
    /// Run the controller (observations to commands) in this process, until Ctrl-C.
    Controller {
        #[command(flatten)]
        args: ServiceArgs,
        #[arg(long, value_enum, default_value_t = ControllerArg::Learned)]
        controller: ControllerArg,
    },
    /// Run the learner (samples, bins, training, weights) in this process, until Ctrl-C.
    Learner {
        #[command(flatten)]
        args: ServiceArgs,
        /// Where the learner keeps its bins and weights, and resumes from.
        #[arg(long)]
        state_dir: Option<PathBuf>,
    },
    /// Run the experiment (goals, scoring, report) in this process; exits when the run is over.
    Experiment {
        #[command(flatten)]
        args: ServiceArgs,
        #[arg(long, default_value_t = 1200)]
        goals: u32,
        #[arg(long, default_value_t = 800)]
        rotate_camera_at: u32,
        #[arg(long, default_value_t = 45.0)]
        rotate_camera_deg: f64,
        /// Run folder (default runs/<timestamp>/).
        #[arg(long)]
        out: Option<PathBuf>,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
}

impl ServiceCommand {
    fn parts(&self) -> (&ServiceArgs, &'static str) {
        match self {
            Self::Plant(a) => (a, "plant"),
            Self::Vision(a) => (a, "vision"),
            Self::Controller { args, .. } => (args, "controller"),
            Self::Learner { args, .. } => (args, "learner"),
            Self::Experiment { args, .. } => (args, "experiment"),
        }
    }
}

/// Fires on Ctrl-C.
fn ctrl_c() -> Shutdown {
    let (trigger, stopped) = shutdown();
    tokio::spawn(async move {
        let _ = tokio::signal::ctrl_c().await;
        trigger.fire();
    });
    stopped
}

/// Runs one service in this process until Ctrl-C (the experiment: until the run is over).
pub async fn run_service(cmd: ServiceCommand) -> Result<()> {
    let (a, name) = cmd.parts();
    let setup = a.setup()?;
    let land = a.setup == SetupArg::Land;
    let bus = Bus::open(&a.zenoh.options(), &setup.robot, name)
        .await
        .with_context(|| format!("opening the {name}'s Zenoh session"))?;
    let stop = ctrl_c();
    match cmd {
        ServiceCommand::Plant(_) => gannet_plant::run(bus, setup.plant(), stop).await?,
        ServiceCommand::Vision(_) => {
            gannet_vision::run(bus, setup.tuning.observation_cache, stop).await?
        }
        ServiceCommand::Controller { controller, .. } => {
            let cfg = if land {
                if controller == ControllerArg::Oracle {
                    anyhow::bail!("--controller oracle: Setup II has no oracle controller");
                }
                setup.land_controller()
            } else {
                setup.controller(controller)
            };
            gannet_controller::run(bus, cfg, stop).await?
        }
        ServiceCommand::Learner { state_dir, .. } => {
            let cfg = if land {
                setup.land_learner_service()
            } else {
                setup.learner()
            };
            gannet_learner::run(bus, cfg, state_dir, stop).await?
        }
        ServiceCommand::Experiment {
            goals,
            rotate_camera_at,
            rotate_camera_deg,
            out,
            quiet,
            ..
        } => {
            let out = out.unwrap_or_else(default_run_folder);
            prepare_run_folder(&out)?;
            let pb = if quiet {
                ProgressBar::hidden()
            } else {
                ProgressBar::new(u64::from(goals))
            };
            pb.set_style(
                ProgressStyle::with_template(
                    "[{elapsed_precise}] {bar:40} {pos}/{len} goals, eta {eta}",
                )
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            let t0 = Instant::now();
            if land {
                let unit = crate::noise::quantisation_unit(&setup, crate::land::UNIT_SAMPLES)?;
                let level = if unit.0 > 0.0 {
                    setup.tuning.noise_px / unit.0
                } else {
                    0.0
                };
                let records =
                    gannet_experiment::run(bus, setup.landing(goals), |_| pb.inc(1), stop).await?;
                pb.finish_and_clear();
                let wall_s = t0.elapsed().as_secs_f64();
                return crate::land::finish_land(&out, &setup, level, records, wall_s);
            }
            let exp = setup.experiment(goals, rotate_camera_at, rotate_camera_deg);
            let records = gannet_experiment::run(bus, exp, |_| pb.inc(1), stop).await?;
            pb.finish_and_clear();
            let wall_s = t0.elapsed().as_secs_f64();
            finish(
                &out,
                &setup,
                "learned",
                rotate_camera_at,
                rotate_camera_deg,
                records,
                None,
                wall_s,
            )?;
        }
    }
    Ok(())
}

/// `gannet router`: a Zenoh session in router mode, listening where asked, until Ctrl-C.
pub async fn run_router(z: ZenohArgs) -> Result<()> {
    let mut opts = z.options();
    opts.mode = Some("router".into());
    if opts.listen.is_empty() && opts.config.is_none() {
        opts.listen = vec!["tcp/0.0.0.0:7447".into()];
    }
    let session = zenoh::open(opts.to_config()?)
        .await
        .map_err(|e| anyhow!("opening the router: {e}"))?;
    eprintln!(
        "gannet router {} listening on {:?}",
        session.zid(),
        opts.listen
    );
    let mut stop = ctrl_c();
    stop.wait().await;
    session.close().await.map_err(|e| anyhow!("{e}"))?;
    Ok(())
}
