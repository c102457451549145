//! gannet-experiment: the task layer. It places targets (in simulation), sets ξd, decides when
//! a goal ends, scores every step against the truth, turns the camera at a chosen goal, and
//! writes the report.
//!
//! - [`scene`]: seeded goals, a reachable start pose and a target in view.
//! - [`score`]: settled observation + ground truth of each step → the true error; the end of
//!   a goal ([`gannet_schema::Goal::verdict`], the same rule the controller applies).
//! - [`land`]: Setup II's landing goals and their score at τd.
//! - [`land_report`]: Setup II's report, Fig. 11 and the noise sweep's Fig. 12.
//! - [`report`]: headline figures, the summary table, and the run folder.
//! - [`run`]: the service.

pub mod land;
pub mod land_report;
pub mod report;
pub mod scene;
pub mod score;

pub use land::{LandMaker, LandRecord, LandScoring, LandSpec, Landing};
pub use land_report::{LandReport, NoiseLevel, NoiseReport};
pub use report::{Floor, Report, Timing};
pub use scene::{GoalMaker, GoalSpec};
pub use score::{GoalRecord, Scoring};

use std::time::Duration;

use gannet_bus::{Bus, BusError, Shutdown};
use gannet_schema::{Goal, GoalResult, GroundTruth, Observation, SERVICES};

#[derive(Debug, Clone)]
pub struct ExperimentConfig {
    pub goals: u32,
    pub rotate_camera_at: u32,
    pub rotate_camera_deg: f64,
}

/// The experiment's logic: goals out, records in.
#[derive(Debug)]
pub struct Experiment {
    pub cfg: ExperimentConfig,
    maker: GoalMaker,
    scoring: Option<Scoring>,
    pub records: Vec<GoalRecord>,
}

/// What an input did.
#[derive(Debug)]
pub enum Progress<R = GoalRecord> {
    Nothing,
    /// A goal ended; the next one, unless the run is over.
    Ended(R, Option<Box<Goal>>),
}

/// A goal ended with `rec`; `next` is the next goal, `None` when the run is over.
pub(crate) fn ended<R>(rec: R, next: Option<Goal>) -> Progress<R> {
    Progress::Ended(rec, next.map(Box::new))
}

/// A run of goals as the experiment service plays it: Setup I's [`Experiment`] or Setup II's
/// [`Landing`]. Goals out, observations and truth in, one record per goal.
pub trait Task {
    type Record: Clone;
    /// Goals in the run.
    fn total(&self) -> u32;
    /// The first goal.
    fn start(&mut self) -> Result<Goal, String>;
    fn on_observation(&mut self, o: Observation) -> Result<Progress<Self::Record>, String>;
    fn on_truth(&mut self, t: GroundTruth) -> Result<Progress<Self::Record>, String>;
    /// What monitors see of a record, on the result key (header filled in by the caller).
    fn result(&self, rec: &Self::Record) -> GoalResult;
    fn records(&self) -> &[Self::Record];
}

impl Task for Experiment {
    type Record = GoalRecord;
    fn total(&self) -> u32 {
        self.cfg.goals
    }
    fn start(&mut self) -> Result<Goal, String> {
        Experiment::start(self)
    }
    fn on_observation(&mut self, o: Observation) -> Result<Progress, String> {
        Experiment::on_observation(self, o)
    }
    fn on_truth(&mut self, t: GroundTruth) -> Result<Progress, String> {
        Experiment::on_truth(self, t)
    }
    fn result(&self, rec: &GoalRecord) -> GoalResult {
        GoalResult {
            header: gannet_schema::Header::now(0),
            index: rec.index,
            steps: rec.steps,
            errors_m: rec.errors_m.clone(),
            end: rec.end,
        }
    }
    fn records(&self) -> &[GoalRecord] {
        &self.records
    }
}

impl Experiment {
    pub fn new(cfg: ExperimentConfig, maker: GoalMaker) -> Self {
        Self {
            cfg,
            maker,
            scoring: None,
            records: Vec::new(),
        }
    }

    fn goal(&mut self, index: u32) -> Result<Goal, String> {
        let rot = if index >= self.cfg.rotate_camera_at {
            self.cfg.rotate_camera_deg.to_radians()
        } else {
            0.0
        };
        let g = self.maker.next(index, rot)?;
        self.scoring = Some(Scoring::new(g.clone(), self.maker.profile.camera.focal_px));
        Ok(g)
    }

    /// The first goal of the run.
    pub fn start(&mut self) -> Result<Goal, String> {
        self.goal(0)
    }

    fn after(&mut self, rec: Option<GoalRecord>) -> Result<Progress, String> {
        let Some(rec) = rec else {
            return Ok(Progress::Nothing);
        };
        self.records.push(rec.clone());
        let next = (rec.index + 1 < self.cfg.goals)
            .then(|| self.goal(rec.index + 1))
            .transpose()?;
        if next.is_none() {
            self.scoring = None;
        }
        Ok(ended(rec, next))
    }

    pub fn on_observation(&mut self, o: Observation) -> Result<Progress, String> {
        let rec = self.scoring.as_mut().and_then(|s| s.on_observation(o));
        self.after(rec)
    }

    pub fn on_truth(&mut self, t: GroundTruth) -> Result<Progress, String> {
        let rec = self.scoring.as_mut().and_then(|s| s.on_truth(t));
        self.after(rec)
    }
}

#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    #[error(transparent)]
    Bus(#[from] BusError),
    #[error("experiment: {0}")]
    Goal(String),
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

/// Runs the experiment service: waits for the other services, plays every goal and returns
/// the records. `progress` sees each record as its goal ends.
pub async fn run<T: Task>(
    bus: Bus,
    mut exp: T,
    mut progress: impl FnMut(&T::Record),
    mut shutdown: Shutdown,
) -> Result<Vec<T::Record>, ExperimentError> {
    let keys = bus.keys().clone();
    let mut obs = bus.subscribe::<Observation>(&keys.observation()).await?;
    let mut truth = bus.subscribe::<GroundTruth>(&keys.truth()).await?;
    let goals = bus.publisher::<Goal>(&keys.goal()).await?;
    let results = bus.publisher::<GoalResult>(&keys.result()).await?;
    let _alive = bus.alive().await?;
    wait_for_services(&bus, Duration::from_secs(30)).await?;
    let total = exp.total();
    if total == 0 {
        return Ok(Vec::new());
    }
    let mut g = exp.start().map_err(ExperimentError::Goal)?;
    g.header = bus.header();
    goals.put(&g).await?;
    loop {
        let p = tokio::select! {
            _ = shutdown.wait() => return Err(ExperimentError::Stopped { done: exp.records().len(), total }),
            o = obs.recv() => match o {
                Some(o) => exp.on_observation(o),
                None => break,
            },
            t = truth.recv() => match t {
                Some(t) => exp.on_truth(t),
                None => break,
            },
        }
        .map_err(ExperimentError::Goal)?;
        if let Progress::Ended(rec, next) = p {
            progress(&rec);
            let mut result = exp.result(&rec);
            result.header = bus.header();
            results.put(&result).await?;
            match next {
                Some(mut g) => {
                    g.header = bus.header();
                    goals.put(&g).await?;
                }
                None => return Ok(exp.records().to_vec()),
            }
        }
    }
    Err(ExperimentError::Stopped {
        done: exp.records().len(),
        total,
    })
}
