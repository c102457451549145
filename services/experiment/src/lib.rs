//! gannet-experiment: the task layer. It places targets (in simulation), sets ξd, decides when
//! a goal ends, scores every step against the truth, turns the camera at a chosen goal, and
//! writes the report.
//!
//! - [`scene`]: seeded goals, a reachable start pose and a target in view.
//! - [`score`]: settled observation + ground truth of each step → the true error; the end of
//!   a goal ([`gannet_schema::Goal::verdict`], the same rule the controller applies).
//! - [`task`]: the shell — an [`Experiment`] of goals over one [`Part`] per setup.
//! - [`reaching`]: Setup I's part (scenes from [`scene`], scoring from [`score`]).
//! - [`landing`]: Setup II's part: landing goals and their score at τd.
//! - [`land_report`]: Setup II's report, Fig. 11 and the noise sweep's Fig. 12.
//! - [`report`]: headline figures, the summary table, and the run folder.
//! - [`stall`]: who the loop waits on when it stops.
//! - [`sweep`]: many seeds' figures, across seeds, and their curves in one plot.
//! - [`compare`]: the controllers side by side, clean and under noise.
//! - [`run`]: the service.

pub mod compare;
pub mod land_report;
pub mod landing;
pub mod reaching;
pub mod report;
pub mod robot_check;
pub mod scene;
pub mod score;
pub mod stall;
pub mod sweep;
pub mod task;

pub use land_report::{LandReport, NoiseLevel, NoiseReport};
pub use landing::{LandMaker, LandRecord, LandScoring, LandSpec, LandTask};
pub use reaching::ReachTask;
pub use report::{ChangeFound, Floor, Report, Timing};
pub use robot_check::{check_robot, RobotCheck};
pub use scene::{GoalMaker, GoalSpec};
pub use score::{GoalRecord, Scoring};
pub use task::{Experiment, Part, Progress, Task};

use std::path::PathBuf;
use std::time::Duration;

use gannet_bus::{Bus, BusError, Reask, Shutdown};
use gannet_schema::{
    Goal, GoalResult, GroundTruth, JointCommand, JointState, Observation, Refused, Weights,
    SERVICES,
};
pub use gannet_store::Keep;
use gannet_store::{StateFile, StoreError};

/// Why a task could not go on.
#[derive(Debug, thiserror::Error)]
pub enum TaskError {
    #[error("goal {index}: {why}")]
    NoScene { index: u32, why: String },
}

/// Why a report could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error("writing {path}: {source}")]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("encoding the report: {0}")]
    Json(#[from] serde_json::Error),
    #[error("drawing {path}: {detail}")]
    Plot { path: PathBuf, detail: String },
}

/// Writes `text` to `path`, naming the path if it cannot.
pub(crate) fn write(path: &std::path::Path, text: impl AsRef<[u8]>) -> Result<(), ReportError> {
    std::fs::write(path, text).map_err(|source| ReportError::Write {
        path: path.to_path_buf(),
        source,
    })
}

/// A figure drawn to `path`, its error named with the path.
pub(crate) fn plot(
    path: &std::path::Path,
    draw: impl FnOnce(&std::path::Path) -> Result<(), Box<dyn std::error::Error>>,
) -> Result<(), ReportError> {
    draw(path).map_err(|e| ReportError::Plot {
        path: path.to_path_buf(),
        detail: e.to_string(),
    })
}

#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    #[error(transparent)]
    Bus(#[from] BusError),
    #[error("experiment: {0}")]
    Task(#[from] TaskError),
    #[error(transparent)]
    Store(#[from] StoreError),
    #[error("experiment stopped before the run finished ({done} of {total} goals)")]
    Stopped { done: usize, total: u32 },
}

/// Waits until every other service of the robot has declared its liveliness token.
pub async fn wait_for_services(bus: &Bus, timeout: Duration) -> Result<(), BusError> {
    let keys = bus.keys().clone();
    let deadline = tokio::time::Instant::now() + timeout;
    loop {
        let mut seen = Vec::new();
        let replies = bus
            .session()
            .liveliness()
            .get(format!("gannet/{}/alive/*", keys.robot()))
            .await
            .map_err(|e| BusError::Zenoh(e.to_string()))?;
        while let Ok(r) = replies.recv_async().await {
            if let Ok(s) = r.result() {
                seen.push(s.key_expr().as_str().to_string());
            }
        }
        let missing: Vec<&str> = SERVICES
            .iter()
            .filter(|s| **s != "experiment" && !seen.contains(&keys.alive(s)))
            .copied()
            .collect();
        if missing.is_empty() {
            return Ok(());
        }
        if tokio::time::Instant::now() > deadline {
            return Err(BusError::Zenoh(format!(
                "services not alive after {timeout:?}: {}",
                missing.join(", ")
            )));
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

/// The experiment's state file: the records of the goals played so far. It needs only to
/// survive the experiment's process, so saves do not wait for the disk.
pub const STATE: StateFile = StateFile {
    file: "experiment-state.postcard",
    what: "experiment",
    // 2: a reaching record ends with what the learner had found of the world.
    format: 2,
    sync: false,
};

/// Goals a restarted plant or controller can get again.
pub const GOAL_CACHE: usize = 4;
/// Observations and truths a restarted experiment asks for: more than a goal's.
const RESUME_HISTORY: u32 = 4096;
/// Observations and truths a waiting experiment asks for again.
const REASK_HISTORY: u32 = 256;

/// How the experiment service runs, beyond its task.
#[derive(Debug, Clone)]
pub struct Options {
    /// Where it keeps its records, and resumes from.
    pub keep: Option<Keep>,
    /// No progress (no new observation or truth) for this long ends the run as stalled.
    pub stall_timeout: Duration,
}

/// What a run played: the records, and why it stopped early if it stalled.
#[derive(Debug)]
pub struct Played<R> {
    pub records: Vec<R>,
    /// Who the loop was waiting on when it stalled.
    pub stalled: Option<String>,
    /// What the plant said it refused, last.
    pub plant_refused: Option<Refused>,
}

/// Runs the experiment service: waits for the other services, plays every goal and returns
/// the records. `progress` sees each record as its goal ends (and those a resumed run had).
/// With a state directory, it saves the records at the end of every goal and, restarted on
/// them, goes on from the goal under way. It asks the caches of observations and truth for
/// what it missed when it starts and whenever nothing came for a while; when nothing comes
/// for the stall timeout, it stops and says who the loop waits on.
pub async fn run<T: Task>(
    bus: Bus,
    mut exp: T,
    opts: Options,
    mut progress: impl FnMut(&T::Record),
    mut shutdown: Shutdown,
) -> Result<Played<T::Record>, ExperimentError> {
    let keys = bus.keys().clone();
    let mut obs = bus
        .subscribe_ordered::<Observation>(&keys.acted_on(exp.stream()))
        .await?;
    let mut truth = bus.subscribe_ordered::<GroundTruth>(&keys.truth()).await?;
    let mut cmds = bus.subscribe::<JointCommand>(&keys.command()).await?;
    let mut alive = bus
        .presence(&format!("gannet/{}/alive/*", keys.robot()))
        .await?;
    let mut states = bus.subscribe::<JointState>(&keys.state()).await?;
    let mut weights = bus.subscribe::<Weights>(&keys.weights()).await?;
    let mut refused = None;
    let goals = bus
        .cached_publisher::<Goal>(&keys.goal(), GOAL_CACHE)
        .await?;
    let results = bus.publisher::<GoalResult>(&keys.result()).await?;
    let _alive = bus.alive().await?;
    wait_for_services(&bus, Duration::from_secs(30)).await?;
    let played = |exp: &T, stalled, plant_refused| Played {
        records: exp.records().to_vec(),
        stalled,
        plant_refused,
    };
    if exp.total() == 0 {
        return Ok(played(&exp, None, refused));
    }
    let saved = match &opts.keep {
        Some(k) => STATE.load_for::<Vec<T::Record>>(&k.dir, &k.id)?,
        None => None,
    };
    let first = match saved {
        Some(records) => {
            records.iter().for_each(&mut progress);
            tracing::info!(goals = records.len(), "experiment resumed from its state");
            let next = exp.resume(records)?;
            // The weights that came while no experiment listened: their worlds, for the
            // records of the goals from here on.
            let mut cached = bus
                .history::<Weights>(&keys.weights(), None, Reask::TIMEOUT)
                .await?;
            cached.sort_by_key(|w| (w.epoch, w.version));
            for w in cached {
                exp.on_world(w.trained_through_goal, w.world);
            }
            next
        }
        None => Some(exp.start()?),
    };
    let Some(mut g) = first else {
        return Ok(played(&exp, None, refused));
    };
    let mut under_way = g.index;
    g.header = bus.header();
    goals.put(&g).await?;
    let mut reask = Reask::new();
    let mut watch = stall::Watch::default();
    let mut stall_at = tokio::time::Instant::now() + opts.stall_timeout;
    // What a restarted experiment missed of its goal comes before the live messages.
    let mut inputs = history(&bus, RESUME_HISTORY, exp.stream()).await?;
    loop {
        for input in inputs {
            let p = match input {
                Seen::Observation(o) => exp.on_observation(o),
                Seen::Truth(t) => exp.on_truth(t),
            }?;
            let Progress::Ended(rec, next) = p else {
                continue;
            };
            reask.progressed();
            progress(&rec);
            if let Some(k) = &opts.keep {
                STATE.save(&k.dir, &k.id, &exp.records())?;
            }
            let mut result = exp.result(&rec);
            result.header = bus.header();
            results.put(&result).await?;
            match next {
                Some(mut g) => {
                    under_way = g.index;
                    g.header = bus.header();
                    goals.put(&g).await?;
                }
                None => return Ok(played(&exp, None, refused)),
            }
        }
        inputs = tokio::select! {
            _ = shutdown.wait() => return Err(ExperimentError::Stopped { done: exp.records().len(), total: exp.total() }),
            o = obs.recv() => match o {
                Some(o) => {
                    watch.on_observation(&o);
                    stall_at = tokio::time::Instant::now() + opts.stall_timeout;
                    vec![Seen::Observation(o)]
                }
                None => break,
            },
            t = truth.recv() => match t {
                Some(t) => {
                    watch.on_truth(&t);
                    stall_at = tokio::time::Instant::now() + opts.stall_timeout;
                    vec![Seen::Truth(t)]
                }
                None => break,
            },
            c = cmds.recv() => match c { Some(c) => { watch.on_command(&c); Vec::new() } None => break },
            s = states.recv() => match s { Some(s) => { refused = Some(s.refused); Vec::new() } None => break },
            w = weights.recv() => match w {
                Some(w) => {
                    // A record mended by weights that came after its goal ended is saved again.
                    if exp.on_world(w.trained_through_goal, w.world) {
                        if let Some(k) = &opts.keep {
                            STATE.save(&k.dir, &k.id, &exp.records())?;
                        }
                    }
                    Vec::new()
                }
                None => break,
            },
            a = alive.recv_keyed() => match a {
                Some((key, up)) => {
                    watch.on_alive(key.rsplit('/').next().unwrap_or(""), up);
                    Vec::new()
                }
                None => break,
            },
            _ = reask.due() => {
                reask.asked();
                history(&bus, REASK_HISTORY, exp.stream()).await?
            }
            _ = tokio::time::sleep_until(stall_at) => {
                let why = format!(
                    "the loop made no progress for {:.0} s: {}",
                    opts.stall_timeout.as_secs_f64(),
                    watch.waiting_on(&keys, under_way)
                );
                return Ok(played(&exp, Some(why), refused));
            }
        };
    }
    Err(ExperimentError::Stopped {
        done: exp.records().len(),
        total: exp.total(),
    })
}

/// What the experiment reads.
enum Seen {
    Observation(Observation),
    Truth(GroundTruth),
}

/// The `recent` newest observations and truths of the caches, each stream in order.
async fn history(bus: &Bus, recent: u32, stream: bool) -> Result<Vec<Seen>, BusError> {
    let keys = bus.keys();
    let mut os = bus
        .history::<Observation>(&keys.acted_on(stream), Some(recent), Reask::TIMEOUT)
        .await?;
    os.sort_by_key(|o| (o.goal, o.frame));
    let mut ts = bus
        .history::<GroundTruth>(&keys.truth(), Some(recent), Reask::TIMEOUT)
        .await?;
    ts.sort_by_key(|t| (t.goal, t.step));
    Ok(os
        .into_iter()
        .map(Seen::Observation)
        .chain(ts.into_iter().map(Seen::Truth))
        .collect())
}
