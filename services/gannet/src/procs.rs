//! Each service as its own process (`gannet plant|vision|controller|learner|experiment`),
//! Zenoh's own router (`gannet router`), and the options they share.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{anyhow, bail, Context, Result};

use gannet_bus::{shutdown, Bus, Shutdown, ZenohOptions};

use crate::config::{ControllerArg, RunArgs, RunFile, SetupArg};
use crate::landing::{self, UNIT_SAMPLES};
use crate::noise_unit::quantisation_unit;
use crate::play::{bar, default_run_folder, prepare_run_folder};
use crate::reaching;
use crate::setup::Setup;
use crate::up::UpArgs;

/// Zenoh's usual options, as the Zenoh examples spell them.
#[derive(Debug, Clone, clap::Args)]
pub struct ZenohArgs {
    /// A Zenoh configuration file (json5); ZENOH_CONFIG is read when this is not given.
    #[arg(long = "zenoh-config", value_name = "FILE")]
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
            inline: None,
            mode: self.mode.clone(),
            connect: self.connect.clone(),
            listen: self.listen.clone(),
            no_multicast_scouting: self.no_multicast_scouting,
        }
    }
}

/// What every service process needs: the bus and the run.
#[derive(Debug, Clone, clap::Args)]
pub struct ServiceArgs {
    #[command(flatten)]
    pub zenoh: ZenohArgs,
    /// Every process of one run must be given the same run (file, setup, seed, robot).
    #[command(flatten)]
    pub run: RunArgs,
}

/// Which service a process runs, with the settings only it has.
#[derive(Debug, Clone, clap::Subcommand)]
pub enum ServiceCommand {
    /// Run the plant (the simulated arm and camera) in this process, until Ctrl-C.
    Plant {
        #[command(flatten)]
        args: ServiceArgs,
        /// Where the plant keeps the arm's state and its place in the run (saved before
        /// each goal and command it acts on), and resumes from: the simulated arm outlives
        /// its driver, as a real one would.
        #[arg(long, value_name = "DIR")]
        state_dir: Option<PathBuf>,
    },
    /// Run vision (frames to observations) in this process, until Ctrl-C.
    Vision(ServiceArgs),
    /// Run the controller (observations to commands) in this process, until Ctrl-C.
    Controller {
        #[command(flatten)]
        args: ServiceArgs,
        /// The learned network, or (Setup I only) the oracle that knows the true kinematics
        /// and camera, or a peer: broyden or ibvs (as `controller.policy` in the run file).
        #[arg(long, value_enum)]
        controller: Option<ControllerArg>,
    },
    /// Run the learner (samples, bins, training, weights) in this process, until Ctrl-C.
    Learner {
        #[command(flatten)]
        args: ServiceArgs,
        /// Where the learner keeps its bins and weights, and resumes from.
        #[arg(long, value_name = "DIR")]
        state_dir: Option<PathBuf>,
    },
    /// Run the experiment (goals, scoring, report) in this process; exits when the run is over.
    Experiment {
        #[command(flatten)]
        args: ServiceArgs,
        /// Goals to play (default: 1200 reaching, 200 landing).
        #[arg(long)]
        goals: Option<u32>,
        /// Setup I: turn the camera from this goal (0-based) on.
        #[arg(long, value_name = "GOAL")]
        rotate_camera_at: Option<u32>,
        /// Setup II: noise on the observations, in units of the camera's quantisation noise.
        #[arg(long, value_name = "LEVEL")]
        noise_level: Option<f64>,
        /// Run folder (default runs/<UTC date-time>/).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Where the experiment keeps the records of the goals played (saved at the end of
        /// each goal), and resumes from: restarted, it goes on from the goal under way.
        #[arg(long, value_name = "DIR")]
        state_dir: Option<PathBuf>,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
}

impl ServiceCommand {
    fn parts(&self) -> (&ServiceArgs, &'static str) {
        match self {
            Self::Plant { args, .. } => (args, "plant"),
            Self::Vision(a) => (a, "vision"),
            Self::Controller { args, .. } => (args, "controller"),
            Self::Learner { args, .. } => (args, "learner"),
            Self::Experiment { args, .. } => (args, "experiment"),
        }
    }

    /// The run as this process's flags give it.
    fn run_file(&self) -> Result<RunFile> {
        let up = match self {
            Self::Controller { args, controller } => UpArgs {
                controller: *controller,
                ..up_args(args)
            },
            Self::Experiment {
                args,
                goals,
                rotate_camera_at,
                noise_level,
                ..
            } => UpArgs {
                goals: *goals,
                rotate_camera_at: *rotate_camera_at,
                noise_level: *noise_level,
                ..up_args(args)
            },
            _ => up_args(self.parts().0),
        };
        up.run_file()
    }
}

/// HOST and PORT of an address flag (`flag` names it in the error), e.g. 127.0.0.1:8765 or
/// [::1]:7447.
pub fn host_port<'a>(flag: &str, s: &'a str) -> Result<(&'a str, u16)> {
    s.rsplit_once(':')
        .and_then(|(h, p)| Some((h.trim_matches(['[', ']']), p.parse::<u16>().ok()?)))
        .filter(|(h, _)| !h.is_empty())
        .ok_or_else(|| anyhow!("{flag} {s:?}: want HOST:PORT, e.g. 127.0.0.1:8765"))
}

/// The run a tool's service flags give (`gannet record` takes them as a service does).
pub fn run_file_of(a: &ServiceArgs) -> Result<RunFile> {
    up_args(a).run_file()
}

/// The flags of `gannet up` that a service's flags stand for.
fn up_args(a: &ServiceArgs) -> UpArgs {
    UpArgs {
        run: a.run.clone(),
        goals: None,
        controller: None,
        rotate_camera_at: None,
        noise_level: None,
        noise_sweep: None,
        jobs: None,
        out: None,
        listen: Vec::new(),
        no_bus: false,
        secure: None,
        record: false,
        recording: Default::default(),
        quiet: true,
    }
}

/// Returns on Ctrl-C or SIGTERM (from `kill`, a service manager, or `gannet launch`
/// stopping its processes).
pub async fn interrupted() {
    use tokio::signal::unix::{signal, SignalKind};
    match signal(SignalKind::terminate()) {
        Ok(mut term) => {
            tokio::select! {
                _ = tokio::signal::ctrl_c() => {}
                _ = term.recv() => {}
            }
        }
        Err(_) => {
            let _ = tokio::signal::ctrl_c().await;
        }
    }
}

/// Fires on Ctrl-C or SIGTERM.
fn ctrl_c() -> Shutdown {
    let (trigger, stopped) = shutdown();
    tokio::spawn(async move {
        interrupted().await;
        trigger.fire();
    });
    stopped
}

/// Runs one service in this process until Ctrl-C or SIGTERM (the experiment: until the run
/// is over).
pub async fn run_service(cmd: ServiceCommand) -> Result<()> {
    let (a, name) = cmd.parts();
    let run = cmd.run_file()?;
    let setup = Setup::load(&run)?;
    let bus = Bus::open(&a.zenoh.options(), &setup.robot, name)
        .await
        .with_context(|| format!("opening the {name}'s Zenoh session"))?;
    let stop = ctrl_c();
    match cmd {
        ServiceCommand::Plant { state_dir, .. } => {
            let keep = state_dir.map(|dir| setup.keep_plant(dir));
            gannet_plant::run(bus, setup.plant(), keep, stop).await?
        }
        ServiceCommand::Vision(_) => {
            gannet_vision::run(bus, run.vision.observation_cache.get(), stop).await?
        }
        ServiceCommand::Controller { .. } => {
            let cfg = setup.services(run.controller.policy).controller;
            gannet_controller::run(bus, cfg, stop).await?
        }
        ServiceCommand::Learner { state_dir, .. } => {
            let cfg = setup.services(ControllerArg::Learned).learner;
            gannet_learner::run(bus, cfg, state_dir, stop).await?
        }
        ServiceCommand::Experiment {
            out,
            quiet,
            state_dir,
            ..
        } => {
            let out = out.unwrap_or_else(default_run_folder);
            prepare_run_folder(&out)?;
            let keep = state_dir.map(|dir| gannet_experiment::Keep {
                id: setup.identity(&format!("{:?}", setup.run)),
                dir,
            });
            experiment(bus, setup, keep, &out, quiet, stop).await?
        }
    }
    Ok(())
}

/// The experiment service of either setup, and its report.
async fn experiment(
    bus: Bus,
    setup: Setup,
    keep: Option<gannet_experiment::Keep>,
    out: &Path,
    quiet: bool,
    stop: Shutdown,
) -> Result<()> {
    let goals = setup.run.goals();
    let pb = bar(goals, quiet, "goals");
    let t0 = Instant::now();
    let opts = gannet_experiment::Options {
        keep,
        stall_timeout: setup.run.stall_timeout_s.duration(),
    };
    let stalled = match setup.run.setup {
        SetupArg::Land => {
            let unit = quantisation_unit(&setup, UNIT_SAMPLES)?;
            let level = setup.run.land.experiment.noise_level.get();
            let mut s = setup.clone();
            s.land_noise = (level * unit.0, level * unit.1);
            let played =
                gannet_experiment::run(bus, s.landing(goals), opts, |_| pb.inc(1), stop).await?;
            pb.finish_and_clear();
            let wall_s = t0.elapsed().as_secs_f64();
            landing::finish(out, &s, level, played.records, wall_s, played.plant_refused)?;
            played.stalled
        }
        SetupArg::Reach => {
            let e = &setup.run.reach.experiment;
            let exp = setup.experiment(goals, e.rotate_camera_at, e.rotate_camera_deg);
            let played = gannet_experiment::run(bus, exp, opts, |_| pb.inc(1), stop).await?;
            pb.finish_and_clear();
            let wall_s = t0.elapsed().as_secs_f64();
            let refused = played.plant_refused;
            reaching::finish(
                out,
                &setup,
                setup.run.controller.policy.name(),
                played.records,
                None,
                wall_s,
                refused,
            )?;
            played.stalled
        }
    };
    match stalled {
        Some(why) => bail!(
            "{why}; the report of the goals played is in {}",
            out.display()
        ),
        None => Ok(()),
    }
}

/// `gannet router`: a Zenoh session in router mode, listening where asked, until Ctrl-C.
/// Where `gannet router` listens when told nothing: this machine only.
pub const DEFAULT_ROUTER_LISTEN: &str = "tcp/127.0.0.1:7447";

pub async fn run_router(z: ZenohArgs) -> Result<()> {
    let mut opts = z.options();
    opts.mode = Some("router".into());
    if opts.listen.is_empty() && opts.config.is_none() {
        opts.listen = vec![DEFAULT_ROUTER_LISTEN.into()];
    }
    let config = opts.to_config()?;
    let listen = gannet_bus::exposure::listen_endpoints(&config);
    let session = zenoh::open(config)
        .await
        .map_err(|e| anyhow!("opening the router: {e}"))?;
    eprintln!(
        "gannet router {} listening on {listen:?}: {}",
        session.zid(),
        gannet_bus::exposure::notice(&listen)
    );
    let mut stop = ctrl_c();
    stop.wait().await;
    session.close().await.map_err(|e| anyhow!("{e}"))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_address_is_host_and_port_and_a_bad_one_is_named() {
        assert_eq!(
            host_port("--listen", "127.0.0.1:8765").unwrap(),
            ("127.0.0.1", 8765)
        );
        assert_eq!(host_port("--router", "[::1]:9").unwrap(), ("::1", 9));
        for bad in ["localhost", ":8765", "host:port", "h:70000"] {
            let e = host_port("--listen", bad).unwrap_err().to_string();
            assert!(e.contains(&format!("--listen {bad:?}")), "{e}");
        }
    }
}
