//! `gannet up`: the five services in one process, each with its own Zenoh session, talking
//! through an in-process Zenoh router on a loopback port (multicast scouting off).

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{anyhow, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};

use gannet_bus::{free_port, shutdown, Bus, ZenohOptions};
use gannet_experiment::report::{figures, mean_errors, summary_table, write_run_folder};
use gannet_experiment::{Floor, GoalRecord, Report, Timing};

use crate::lockstep;
use crate::setup::{ControllerArg, Setup, Tuning};

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SetupArg {
    Reach,
    Land,
}

#[derive(Debug, Clone, clap::Args)]
pub struct UpArgs {
    /// Goals to play.
    #[arg(long, default_value_t = 1200)]
    pub goals: u32,
    /// Seed of the run: the same seed gives the same report.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Turn the camera about its optical axis from this goal (0-based index) on.
    #[arg(long, default_value_t = 800)]
    pub rotate_camera_at: u32,
    /// By how many degrees the camera turns.
    #[arg(long, default_value_t = 45.0)]
    pub rotate_camera_deg: f64,
    /// The robot's URDF; its profile is the .toml beside it or deploy/robots/<name>.toml.
    #[arg(long, default_value = "deploy/robots/oscar6.urdf")]
    pub robot: PathBuf,
    /// The robot profile, instead of looking for one.
    #[arg(long)]
    pub profile: Option<PathBuf>,
    /// Which controller drives the arm: the learned network, or the oracle that knows the
    /// true kinematics and camera (the floor perception allows).
    #[arg(long, value_enum, default_value_t = ControllerArg::Learned)]
    pub controller: ControllerArg,
    /// Run folder (default runs/<timestamp>/).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Goals the oracle plays after a learned run to measure the floor (0: skip).
    #[arg(long, default_value_t = 100)]
    pub oracle_goals: u32,
    /// Zenoh endpoint the in-process router listens on, so tools can attach
    /// (default: a free port on 127.0.0.1).
    #[arg(short = 'l', long = "listen")]
    pub listen: Vec<String>,
    /// Run the same logic without Zenoh, in one thread (for quick sweeps of the levers).
    #[arg(long)]
    pub no_bus: bool,
    /// Which task: Setup I, reaching a chosen view of the object (look and move), or Setup II,
    /// landing on objects of unknown size at a chosen time (stream mode).
    #[arg(long, value_enum, default_value_t = SetupArg::Reach)]
    pub setup: SetupArg,
    /// Setup II: noise on the observations, in units of the camera's own quantisation noise
    /// at mid-range (measured and printed at the start of the run).
    #[arg(long, default_value_t = 0.0)]
    pub noise_level: f64,
    /// Setup II: run every noise level FROM:TO (whole levels), `--goals` goals each, and write
    /// noise.json and fig12.svg.
    #[arg(long, value_name = "FROM:TO")]
    pub noise_sweep: Option<String>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    #[command(flatten)]
    pub tuning: Tuning,
}

fn bar(total: u32, quiet: bool, label: &str) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new(u64::from(total));
    pb.set_style(
        ProgressStyle::with_template(
            "{prefix:>8} [{elapsed_precise}] {bar:40} {pos}/{len} goals, eta {eta} {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    pb.set_prefix(label.to_string());
    pb
}

fn recent_msg(recs: &[GoalRecord]) -> String {
    let last: Vec<&GoalRecord> = recs.iter().rev().take(50).collect();
    match mean_errors(&last) {
        Some(e) => format!(
            "last 50: {:.2} / {:.2} / {:.2} mm",
            e[0] * 1e3,
            e[1] * 1e3,
            e[2] * 1e3
        ),
        None => String::new(),
    }
}

/// A goal record, as the experiment writes it.
pub type Record = GoalRecord;

/// Runs one Setup I experiment over Zenoh: router, five services, each its own session.
/// `listen` adds endpoints to the router so tools can attach; `state_dir` keeps the learner's
/// state.
#[allow(clippy::too_many_arguments)]
pub async fn run_over_zenoh(
    setup: &Setup,
    which: ControllerArg,
    goals: u32,
    rotate_at: u32,
    rotate_deg: f64,
    listen: &[String],
    state_dir: Option<PathBuf>,
    progress: impl FnMut(&GoalRecord),
) -> Result<Vec<GoalRecord>> {
    let services = Services {
        controller: setup.controller(which),
        learner: setup.learner(),
        state_dir,
    };
    let exp = setup.experiment(goals, rotate_at, rotate_deg);
    serve(setup, services, exp, listen, progress).await
}

/// Runs Setup II's landing goals over Zenoh, the same way.
pub async fn run_land_over_zenoh(
    setup: &Setup,
    goals: u32,
    listen: &[String],
    progress: impl FnMut(&gannet_experiment::LandRecord),
) -> Result<Vec<gannet_experiment::LandRecord>> {
    let services = Services {
        controller: setup.land_controller(),
        learner: setup.land_learner_service(),
        state_dir: None,
    };
    serve(setup, services, setup.landing(goals), listen, progress).await
}

/// How the controller and learner of a run are configured.
#[derive(Debug)]
pub struct Services {
    pub controller: gannet_controller::ControllerConfig,
    pub learner: gannet_learner::LearnerConfig,
    pub state_dir: Option<PathBuf>,
}

/// Plays `exp` over Zenoh: router, five services, each its own session.
pub async fn serve<T: gannet_experiment::Task>(
    setup: &Setup,
    services: Services,
    exp: T,
    listen: &[String],
    mut progress: impl FnMut(&T::Record),
) -> Result<Vec<T::Record>> {
    // Not a port the caller asked the router to listen on as well (a free port handed out
    // just before can come back).
    let port = loop {
        let p = free_port().context("finding a free loopback port")?;
        if !listen.iter().any(|l| l.ends_with(&format!(":{p}"))) {
            break p;
        }
    };
    let mut router_opts = ZenohOptions::loopback_router(port);
    router_opts.listen.extend(listen.iter().cloned());
    let router = zenoh::open(router_opts.to_config()?)
        .await
        .map_err(|e| anyhow!("opening the router on 127.0.0.1:{port}: {e}"))?;
    let client = ZenohOptions::loopback_client(port);
    let robot = setup.robot.as_str();
    let (stop, stopped) = shutdown();
    let plant_bus = Bus::open(&client, robot, "plant").await?;
    let vision_bus = Bus::open(&client, robot, "vision").await?;
    let ctl_bus = Bus::open(&client, robot, "controller").await?;
    let learner_bus = Bus::open(&client, robot, "learner").await?;
    let exp_bus = Bus::open(&client, robot, "experiment").await?;
    let plant = tokio::spawn(gannet_plant::run(plant_bus, setup.plant(), stopped.clone()));
    let vision = tokio::spawn(gannet_vision::run(
        vision_bus,
        setup.tuning.observation_cache,
        stopped.clone(),
    ));
    let ctl = tokio::spawn(gannet_controller::run(
        ctl_bus,
        services.controller,
        stopped.clone(),
    ));
    let learner = tokio::spawn(gannet_learner::run(
        learner_bus,
        services.learner,
        services.state_dir,
        stopped.clone(),
    ));
    let result = gannet_experiment::run(exp_bus, exp, &mut progress, stopped.clone()).await;
    stop.fire();
    for (name, h) in [("plant", plant), ("vision", vision), ("controller", ctl)] {
        match tokio::time::timeout(Duration::from_secs(10), h).await {
            Ok(Ok(Ok(()))) => {}
            Ok(Ok(Err(e))) => tracing::warn!("{name} ended with: {e}"),
            Ok(Err(e)) => tracing::warn!("{name} task failed: {e}"),
            Err(_) => tracing::warn!("{name} did not stop within 10 s"),
        }
    }
    match tokio::time::timeout(Duration::from_secs(30), learner).await {
        Ok(Ok(Err(e))) => tracing::warn!("learner ended with: {e}"),
        Ok(Err(e)) => tracing::warn!("learner task failed: {e}"),
        Err(_) => tracing::warn!("learner did not stop within 30 s"),
        _ => {}
    }
    router.close().await.ok();
    Ok(result?)
}

/// Creates the run folder, refusing one that holds a report already.
pub fn prepare_run_folder(out: &Path) -> Result<()> {
    std::fs::create_dir_all(out)
        .with_context(|| format!("creating the run folder {}", out.display()))?;
    if out.join("report.json").exists() {
        anyhow::bail!(
            "{} already holds a report.json; pick another --out",
            out.display()
        );
    }
    Ok(())
}

/// The default run folder: runs/<UTC date-time>/, e.g. runs/20261213-082900/.
pub fn default_run_folder() -> PathBuf {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    PathBuf::from(format!("runs/{}", utc_stamp(secs)))
}

/// YYYYMMDD-HHMMSS of a Unix time (days to civil date after H. Hinnant).
pub fn utc_stamp(secs: u64) -> String {
    let (days, rem) = ((secs / 86_400) as i64, secs % 86_400);
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1_460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}{m:02}{d:02}-{:02}{:02}{:02}",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

/// Plays one experiment the way the flags ask (over Zenoh unless --no-bus).
async fn play(
    a: &UpArgs,
    setup: &Setup,
    which: ControllerArg,
    goals: u32,
    label: &str,
    out: &std::path::Path,
) -> Result<(Vec<GoalRecord>, f64)> {
    let pb = bar(goals, a.quiet, label);
    let t0 = Instant::now();
    let mut recs: Vec<GoalRecord> = Vec::new();
    let progress = |r: &GoalRecord| {
        recs.push(r.clone());
        pb.inc(1);
        if r.index % 10 == 0 {
            pb.set_message(recent_msg(&recs));
        }
    };
    let records = if a.no_bus {
        lockstep::run(
            setup,
            which,
            goals,
            a.rotate_camera_at,
            a.rotate_camera_deg,
            progress,
        )?
    } else {
        let state = (which == ControllerArg::Learned).then(|| out.join(format!("{label}-learner")));
        run_over_zenoh(
            setup,
            which,
            goals,
            a.rotate_camera_at,
            a.rotate_camera_deg,
            &a.listen,
            state,
            progress,
        )
        .await?
    };
    pb.finish_and_clear();
    Ok((records, t0.elapsed().as_secs_f64()))
}

pub async fn up(a: UpArgs) -> Result<()> {
    if a.rotate_camera_deg.is_nan() || a.rotate_camera_deg.abs() > 360.0 {
        anyhow::bail!(
            "--rotate-camera-deg {}: want an angle within ±360",
            a.rotate_camera_deg
        );
    }
    let setup = Setup::load(&a.robot, a.profile.as_deref(), a.seed, a.tuning.clone())?;
    let out = a.out.clone().unwrap_or_else(default_run_folder);
    prepare_run_folder(&out)?;
    if a.setup == SetupArg::Land {
        return crate::land::up_land(&a, &setup, &out).await;
    }
    let label = match a.controller {
        ControllerArg::Learned => "learned",
        ControllerArg::Oracle => "oracle",
    };
    let (records, wall_s) = play(&a, &setup, a.controller, a.goals, label, &out).await?;
    let oracle = if a.controller == ControllerArg::Learned && a.oracle_goals > 0 {
        let n = a.oracle_goals.min(a.rotate_camera_at.max(1));
        let (o, _) = play(&a, &setup, ControllerArg::Oracle, n, "oracle", &out).await?;
        let refs: Vec<&GoalRecord> = o.iter().collect();
        mean_errors(&refs).map(|e| Floor {
            goals: o.len(),
            mean_error_after_step_m: e,
        })
    } else if a.controller == ControllerArg::Oracle {
        let refs: Vec<&GoalRecord> = records.iter().collect();
        mean_errors(&refs).map(|e| Floor {
            goals: records.len(),
            mean_error_after_step_m: e,
        })
    } else {
        None
    };
    finish(
        &out,
        &setup,
        label,
        a.rotate_camera_at,
        a.rotate_camera_deg,
        records,
        oracle,
        wall_s,
    )
}

/// Builds the report of a run, writes the run folder and prints the summary.
#[allow(clippy::too_many_arguments)]
pub fn finish(
    out: &Path,
    setup: &Setup,
    label: &str,
    rotate_camera_at: u32,
    rotate_camera_deg: f64,
    records: Vec<GoalRecord>,
    oracle: Option<Floor>,
    wall_s: f64,
) -> Result<()> {
    let steps: u64 = records.iter().map(|r| u64::from(r.steps)).sum();
    let frames: u64 = records.iter().map(|r| u64::from(r.frames)).sum();
    let report = Report {
        robot: setup.robot.clone(),
        controller: label.into(),
        seed: setup.seed,
        rotate_camera_at,
        rotate_camera_deg,
        max_steps: setup.spec.max_steps,
        figures: figures(&records, setup.spec.max_steps),
        goals: records,
        oracle,
        timing: Timing {
            wall_s,
            steps,
            steps_per_s: steps as f64 / wall_s.max(1e-9),
            frames,
        },
    };
    write_run_folder(out, &report).map_err(|e| anyhow!(e))?;
    println!("{}", summary_table(&report, 100));
    let f = &report.figures;
    if let Some(e) = f.mean_error_701_800_m {
        println!(
            "goals 701-800: mean error after step 1 {:.2} mm, step 2 {:.3} mm, step 3 {:.3} mm",
            e[0] * 1e3,
            e[1] * 1e3,
            e[2] * 1e3
        );
    }
    if let Some(m) = f.median_steps_to_5mm_11_50 {
        println!("goals 11-50: median steps to 0.5 cm {m}");
    }
    if let Some(e) = f.mean_error_step2_851_900_m {
        println!(
            "goals 851-900 (camera turned): mean error after step 2 {:.3} mm",
            e * 1e3
        );
    }
    println!(
        "{} goals, {} steps in {:.1} s ({:.1} steps/s); run folder {}",
        report.goals.len(),
        steps,
        wall_s,
        report.timing.steps_per_s,
        out.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn utc_stamps() {
        assert_eq!(super::utc_stamp(0), "19700101-000000");
        assert_eq!(super::utc_stamp(951_782_400), "20000229-000000");
        assert_eq!(super::utc_stamp(1_797_150_633), "20261213-083033");
    }
}
