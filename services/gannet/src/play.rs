//! Playing one run of any setup: over Zenoh (the five services in this process, each with its
//! own session, through an in-process router on a loopback port, multicast scouting off) or
//! in lockstep without a bus ([`crate::lockstep`]); the progress bar; the run folder.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{anyhow, bail, Context, Result};
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};

use gannet_bus::{free_port, shutdown, Bus, ZenohOptions};
use gannet_experiment::Task;

use crate::lockstep;
use crate::setup::{Services, Setup};

/// How a run is played: over Zenoh (with extra router endpoints for tools to attach) or in
/// lockstep without a bus; with a progress bar or quietly.
#[derive(Debug, Clone, Default)]
pub struct How {
    pub no_bus: bool,
    pub listen: Vec<String>,
    pub quiet: bool,
    /// Where the bar goes when several runs play at once.
    pub multi: Option<MultiProgress>,
    /// Over mutual TLS with access control, with the certificates of this folder
    /// ([`crate::certs`]).
    pub secure: Option<std::path::PathBuf>,
    /// Record the bus into this file as the run plays ([`crate::recorder`]).
    pub record: Option<(PathBuf, crate::recorder::RecordOptions)>,
}

/// A progress bar over `total` goals, `label` before it; hidden when `quiet`.
pub fn bar(total: u32, quiet: bool, label: &str) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new(u64::from(total));
    pb.set_style(
        ProgressStyle::with_template(
            "{prefix:>10} [{elapsed_precise}] {bar:40} {pos}/{len} goals, eta {eta} {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    pb.set_prefix(label.to_string());
    pb
}

/// What a run played: the records, its wall time, why it stopped early if it stalled, and what
/// the plant refused (over the bus).
#[derive(Debug)]
pub struct Run<R> {
    pub records: Vec<R>,
    pub wall_s: f64,
    pub stalled: Option<String>,
    pub plant_refused: Option<gannet_schema::Refused>,
}

impl<R> Run<R> {
    /// An error naming the stall, if the run stalled (once its report is written).
    pub fn check(&self, out: &Path) -> Result<()> {
        match &self.stalled {
            Some(why) => bail!(
                "{why}; the report of the {} goals played is in {}",
                self.records.len(),
                out.display()
            ),
            None => Ok(()),
        }
    }
}

/// Plays `task` as `how` says, with a bar labelled `label`; `message` says what the bar shows
/// beside it after each record.
pub async fn play<T: Task>(
    how: &How,
    setup: &Setup,
    services: Services,
    task: T,
    label: &str,
    mut message: impl FnMut(&T::Record) -> Option<String>,
) -> Result<Run<T::Record>> {
    let mut pb = bar(task.total(), how.quiet, label);
    if let Some(m) = &how.multi {
        pb = m.add(pb);
    }
    let t0 = Instant::now();
    let progress = |r: &T::Record| {
        pb.inc(1);
        if let Some(m) = message(r) {
            pb.set_message(m);
        }
    };
    let played = if how.no_bus {
        gannet_experiment::Played {
            records: lockstep::run(setup, services, task, progress)?,
            stalled: None,
            plant_refused: None,
        }
    } else {
        over_zenoh(setup, services, task, how, progress).await?
    };
    pb.finish_and_clear();
    Ok(Run {
        records: played.records,
        wall_s: t0.elapsed().as_secs_f64(),
        stalled: played.stalled,
        plant_refused: played.plant_refused,
    })
}

/// Plays `task` over Zenoh: router, five services, each its own session. `how.listen` adds
/// endpoints to the router so tools can attach; with `how.secure`, the router takes only
/// clients of its certificates' authority, each service holds its own certificate, and the
/// router's access policy holds.
pub async fn over_zenoh<T: Task>(
    setup: &Setup,
    services: Services,
    task: T,
    how: &How,
    mut progress: impl FnMut(&T::Record),
) -> Result<gannet_experiment::Played<T::Record>> {
    let listen = &how.listen;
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
    if let Some(certs) = &how.secure {
        let mut at = vec![format!("tls/127.0.0.1:{port}")];
        at.extend(listen.iter().cloned());
        router_opts = ZenohOptions {
            inline: Some(crate::secure::router(certs, &at).to_string()),
            ..ZenohOptions::default()
        };
    }
    if listen.iter().any(|l| {
        matches!(
            gannet_bus::exposure::exposure(l),
            gannet_bus::exposure::Exposure::Open { .. }
        )
    }) {
        tracing::warn!(
            "the run's router listens on {}",
            gannet_bus::exposure::notice(listen)
        );
    }
    let router = zenoh::open(router_opts.to_config()?)
        .await
        .map_err(|e| anyhow!("opening the router on 127.0.0.1:{port}: {e}"))?;
    let client = |name: &str| match &how.secure {
        Some(certs) => ZenohOptions {
            inline: Some(
                crate::secure::client(certs, name, &[format!("tls/localhost:{port}")]).to_string(),
            ),
            ..ZenohOptions::default()
        },
        None => ZenohOptions::loopback_client(port),
    };
    // The recorder subscribes before any service starts, so it misses nothing.
    let recorder = match &how.record {
        Some((path, opts)) => {
            let keyexpr = format!("gannet/{}/**", setup.robot);
            let rec =
                gannet_recording::Recorder::create(path, opts.recorder(&keyexpr, Some(setup)))?;
            let session = zenoh::open(client("monitor").to_config()?)
                .await
                .map_err(|e| anyhow!("opening the recorder's session: {e}"))?;
            let attached = crate::recorder::attach(&session, &keyexpr, rec).await?;
            Some((session, attached))
        }
        None => None,
    };
    let robot = setup.robot.as_str();
    let (stop, stopped) = shutdown();
    let open = |name: &'static str| {
        let c = client(name);
        async move { Bus::open(&c, robot, name).await }
    };
    let (plant_bus, vision_bus, ctl_bus, learner_bus, exp_bus) = (
        open("plant").await?,
        open("vision").await?,
        open("controller").await?,
        open("learner").await?,
        open("experiment").await?,
    );
    let (plant, stopped2) = (setup.plant(), stopped.clone());
    let plant = tokio::spawn(async move {
        gannet_plant::run(plant_bus, plant, None, stopped2)
            .await
            .map_err(anyhow::Error::from)
    });
    let cache = setup.run.vision.observation_cache.get();
    let stopped2 = stopped.clone();
    let vision = tokio::spawn(async move {
        gannet_vision::run(vision_bus, cache, stopped2)
            .await
            .map_err(anyhow::Error::from)
    });
    let (cfg, stopped2) = (services.controller, stopped.clone());
    let ctl = tokio::spawn(async move {
        gannet_controller::run(ctl_bus, cfg, stopped2)
            .await
            .map_err(anyhow::Error::from)
    });
    let learner = tokio::spawn(gannet_learner::run(
        learner_bus,
        services.learner,
        services.state_dir,
        stopped.clone(),
    ));
    let opts = gannet_experiment::Options {
        keep: None,
        stall_timeout: setup.run.stall_timeout_s.duration(),
    };
    let result = gannet_experiment::run(exp_bus, task, opts, &mut progress, stopped.clone()).await;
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
    if let Some((session, attached)) = recorder {
        let summary = attached.finish().await?;
        if !how.quiet {
            print!("{}", crate::recorder::table(&summary));
        }
        session.close().await.ok();
    }
    router.close().await.ok();
    Ok(result?)
}

/// Creates the run folder, refusing one that holds a report already.
pub fn prepare_run_folder(out: &Path) -> Result<()> {
    claim_folder(out, "report.json")
}

/// Creates `out`, refusing one that holds `marker` already (the file a command writes last,
/// so that a finished run is never written over).
pub fn claim_folder(out: &Path, marker: &str) -> Result<()> {
    if out.join(marker).exists() {
        anyhow::bail!(
            "{} already holds a {marker}; pick another --out",
            out.display()
        );
    }
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))
}

/// `out`, or else a new folder runs/<prefix>-<UTC date-time>/; created, and refused when it
/// holds `marker` already (see [`claim_folder`]).
pub fn named_folder(out: Option<&Path>, prefix: &str, marker: &str) -> Result<PathBuf> {
    let out = out.map(Path::to_path_buf).unwrap_or_else(|| {
        let mut p = default_run_folder();
        let stamp = p.file_name().and_then(|n| n.to_str()).unwrap_or("run");
        let name = format!("{prefix}-{stamp}");
        p.set_file_name(name);
        p
    });
    claim_folder(&out, marker)?;
    Ok(out)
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

#[cfg(test)]
mod tests {
    #[test]
    fn utc_stamps() {
        assert_eq!(super::utc_stamp(0), "19700101-000000");
        assert_eq!(super::utc_stamp(951_782_400), "20000229-000000");
        assert_eq!(super::utc_stamp(1_797_150_633), "20261213-083033");
    }
}
