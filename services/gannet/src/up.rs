//! `gannet up`: a whole run in one process — the five services, each with its own Zenoh
//! session (or, with `--no-bus`, the same logic in lockstep) — and its run folder.

use std::path::PathBuf;

use anyhow::{bail, Result};

use crate::checked::{Count, NonNegative};
use crate::config::{ControllerArg, RunArgs, RunFile, SetupArg};
use crate::play::{default_run_folder, prepare_run_folder, How};
use crate::setup::Setup;
use crate::{landing, reaching};

#[derive(Debug, Clone, clap::Args)]
pub struct UpArgs {
    #[command(flatten)]
    pub run: RunArgs,
    /// Goals to play (default: 1200 reaching, 200 landing).
    #[arg(long)]
    pub goals: Option<u32>,
    /// Which controller drives the arm: the learned network, or (Setup I only) the oracle
    /// that knows the true kinematics and camera, or a peer: broyden (uncalibrated visual
    /// servoing) or ibvs (image-based visual servoing with the calibrated model).
    #[arg(long, value_enum)]
    pub controller: Option<ControllerArg>,
    /// Setup I: turn the camera by reach.experiment.rotate_camera_deg from this goal
    /// (0-based) on.
    #[arg(long, value_name = "GOAL")]
    pub rotate_camera_at: Option<u32>,
    /// Setup II: noise on the observations, in units of the camera's own quantisation noise.
    #[arg(long, value_name = "LEVEL")]
    pub noise_level: Option<f64>,
    /// Setup II: run every noise level FROM:TO (whole levels), --goals goals each, and write
    /// noise.json and fig12.svg.
    #[arg(long, value_name = "FROM:TO")]
    pub noise_sweep: Option<String>,
    /// Setup II's noise sweep: levels played at once (default: one per core; 1 with
    /// --listen, whose endpoint one router at a time can hold).
    #[arg(long, value_name = "N")]
    pub jobs: Option<std::num::NonZeroUsize>,
    /// Run folder (default runs/<UTC date-time>/).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Endpoint the in-process router also listens on, so tools can attach.
    #[arg(short = 'l', long = "listen", value_name = "ENDPOINT")]
    pub listen: Vec<String>,
    /// The same logic in lockstep in one thread, without Zenoh (the same report).
    #[arg(long)]
    pub no_bus: bool,
    /// Over mutual TLS with the access policy of deploy/secure/, the certificates taken from
    /// DIR (made by `gannet certs --out DIR`): each service holds its own.
    #[arg(long, value_name = "DIR", conflicts_with = "no_bus")]
    pub secure: Option<PathBuf>,
    /// Record the bus into run.mcap in the run folder as the run plays (MCAP: every message
    /// as its wire bytes, and viewer channels for Foxglove); see `gannet record`.
    #[arg(long, conflicts_with_all = ["no_bus", "noise_sweep"])]
    pub record: bool,
    #[command(flatten)]
    pub recording: crate::recorder::RecordOptions,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

impl UpArgs {
    /// The run file with every flag over it.
    pub fn run_file(&self) -> Result<RunFile> {
        let mut run = self.run.run_file()?;
        if let Some(g) = self.goals {
            run.goals = Some(Count::new(g).map_err(|e| anyhow::anyhow!("--goals {e}"))?);
        }
        if let Some(c) = self.controller {
            run.controller.policy = c;
        }
        if let Some(at) = self.rotate_camera_at {
            if run.setup != SetupArg::Reach {
                bail!("--rotate-camera-at is Setup I's (reach); this run is Setup II (land)");
            }
            run.reach.experiment.rotate_camera_at = at;
        }
        if let Some(l) = self.noise_level {
            if run.setup != SetupArg::Land {
                bail!(
                    "--noise-level is Setup II's (land); Setup I's noise is \
                     reach.experiment.noise_px and noise_area in the run file"
                );
            }
            run.land.experiment.noise_level =
                NonNegative::new(l).map_err(|e| anyhow::anyhow!("--noise-level {e}"))?;
        }
        if self.noise_sweep.is_some() && run.setup != SetupArg::Land {
            bail!("--noise-sweep is Setup II's (land): add --setup land");
        }
        run.check()?;
        Ok(run)
    }

    pub fn how(&self) -> How {
        How {
            no_bus: self.no_bus,
            listen: self.listen.clone(),
            quiet: self.quiet,
            multi: None,
            secure: self.secure.clone(),
            record: None,
        }
    }

    /// [`UpArgs::how`], recording into `out`/run.mcap with `--record`.
    pub fn how_in(&self, out: &std::path::Path) -> How {
        How {
            record: self
                .record
                .then(|| (out.join("run.mcap"), self.recording.clone())),
            ..self.how()
        }
    }
}

pub async fn up(a: UpArgs) -> Result<()> {
    let run = a.run_file()?;
    let setup = Setup::load(&run)?;
    if let (_, Some(line)) = crate::robot_check::quick(&setup) {
        tracing::warn!("{line}");
    }
    let out = a.out.clone().unwrap_or_else(default_run_folder);
    prepare_run_folder(&out)?;
    match run.setup {
        SetupArg::Reach => reaching::up(&a.how_in(&out), &setup, &out).await,
        SetupArg::Land => {
            let sweep = a.noise_sweep.as_deref().map(|levels| landing::Sweep {
                levels,
                jobs: match (a.jobs, a.listen.is_empty()) {
                    (_, false) => 1,
                    (Some(j), true) => j.get(),
                    (None, true) => std::thread::available_parallelism().map_or(1, |n| n.get()),
                },
            });
            landing::up(&a.how_in(&out), &setup, sweep, &out).await
        }
    }
}
