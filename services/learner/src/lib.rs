//! gannet-learner: turns the observation stream into learning samples, keeps them in the
//! hypercube of bins, retrains after every goal and publishes versioned weights.
//!
//! Learning by interpolation: every pair of usable frames j < k of one goal, settled or
//! grabbed during a move, gives the sample (ξ[j], ξ[k], θ[j]) → θ[k] − θ[j]. A goal is over
//! for the learner when the first observation of the next one arrives (observations come from
//! one publisher, in order), so the learner needs nothing but the observation stream. Training
//! warm-starts from the current weights. The state (bins, weights) lives in a state directory,
//! written atomically after every retrain, and a restarted learner resumes from it.
//!
//! Observations come through a recovering subscriber (a short disconnect is repaired from
//! vision's cache), and on start the learner reads that cache whole (a restarted learner
//! catches up on what came while it was down). Replays are taken once; gaps in the goal and
//! frame numbers are counted in the state (`missed_frames`, `missed_goals`) and logged.
//!
//! The latest weights are also answered on query, so a controller that starts late gets them
//! at once.
//!
//! - [`learner`]: the shell, pure — goals, replays, gaps, versions, the state — over a
//!   [`Retrainer`] per setup ([`retrain`]): Setup I's [`reaching`] (samples by
//!   [`interpolation`], [`change`] detection, by surprise, by steps gone [`askew`] and by
//!   first goals that fit a [`turned`] camera better; no network while the samples' moves
//!   span too few joints, [`excitation`]) and
//!   Setup II's [`landing`].
//! - [`store`]: the state directory; [`run`]: the service.

pub mod askew;
pub mod change;
pub use change::{Surprise, Thresholds};
pub mod excitation;
pub mod interpolation;
pub mod landing;
pub mod learner;
pub mod reaching;
pub mod retrain;
pub mod store;
pub mod turned;

pub use landing::{LandLearner, LandLearnerConfig};
pub use learner::{Learner, LearnerConfig, LearnerState, Mismatch};
pub use reaching::{BinKey, LateDecay, ReachLearner, ReachLearnerConfig, SetpointLimit, StepLimit};
pub use retrain::{Kept, Limits, Retrain, Retrainer};

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::time::Duration;

use gannet_bus::{Bus, BusError, Shutdown};
use gannet_schema::{Observation, Weights};

#[derive(Debug, thiserror::Error)]
pub enum LearnerError {
    #[error(transparent)]
    Bus(#[from] BusError),
    #[error(transparent)]
    Store(#[from] store::StoreError),
    #[error("training task failed: {0}")]
    Task(String),
    #[error("{0}")]
    State(String),
}

/// Weights a restarted controller can get again: enough for the lagged goals' and a landing
/// goal's retrains within it.
pub const WEIGHTS_CACHE: usize = 256;

/// Runs the learner service until `shutdown` fires. With a state directory, resumes from it
/// and saves to it after every retrain.
pub async fn run(
    bus: Bus,
    cfg: LearnerConfig,
    state_dir: Option<PathBuf>,
    mut shutdown: Shutdown,
) -> Result<(), LearnerError> {
    let keys = bus.keys().clone();
    let id = cfg.identity(keys.robot());
    let (mut learner, was_resumed) = resume(cfg, &id, state_dir.as_deref())?;
    if !was_resumed {
        learner.state.epoch = fresh_epoch();
    }
    // History from vision's cache on start (what came while this learner was down), and
    // recovery of what a short disconnect loses.
    let mut obs = bus
        .subscribe_recovering::<Observation>(&keys.observation())
        .await?;
    let out = bus
        .cached_publisher::<Weights>(&keys.weights(), WEIGHTS_CACHE)
        .await?;
    let latest = bus.latest::<Weights>(&keys.weights()).await?;
    let _alive = bus.alive().await?;
    let publish = |mut w: Weights| {
        w.header = bus.header();
        let served = latest.set(&w);
        let out = &out;
        async move {
            served?;
            out.put(&w).await
        }
    };
    if was_resumed {
        tracing::info!(
            version = learner.state.version,
            samples = learner.state.kept.bins.len(),
            "learner resumed from its state directory"
        );
        publish(learner.weights()).await?;
    }
    let mut backlog = backlog(&bus).await?;
    loop {
        let o = match backlog.pop_front() {
            Some(o) => o,
            None => tokio::select! {
                _ = shutdown.wait() => break,
                o = obs.recv() => match o { Some(o) => o, None => break },
            },
        };
        if let Some((goal, frames)) = learner.on_observation(o) {
            let w;
            (learner, w) = retrain(learner, goal, frames, state_dir.clone(), id.clone()).await?;
            if goal % 100 == 0 {
                log_counts(&learner.state, obs.missed(), "learner");
            }
            publish(w).await?;
        }
        // Learning within a landing goal: the controller waits for these weights.
        if learner.within_due().is_some() {
            let within;
            (learner, within) = blocking(learner, |l| l.learn_within()).await?;
            if let Some((w, _)) = within {
                publish(w).await?;
            }
        }
        if let Some(w) = learner.close_missing() {
            save(state_dir.as_deref(), &id, &learner.state);
            publish(w).await?;
        }
    }
    log_counts(&learner.state, obs.missed(), "learner stops");
    Ok(())
}

/// The learner's counts in the log: what it learned, missed, and lost in transport.
fn log_counts(s: &LearnerState, lost_in_transport: u64, what: &str) {
    tracing::info!(
        version = s.version,
        trained_through_goal = ?s.trained_through_goal,
        observations = s.observations,
        missed_frames = s.missed_frames,
        missed_goals = s.missed_goals,
        lost_in_transport,
        "{what}"
    );
}

/// A new learner incarnation's epoch: the wall clock's nanoseconds and the process id, so two
/// learners started afresh never share one.
fn fresh_epoch() -> u64 {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0);
    nanos ^ (u64::from(std::process::id()) << 48)
}

/// A learner of `cfg`, going on from the state in `dir` if there is one; and whether it did.
fn resume(
    cfg: LearnerConfig,
    id: &store::Identity,
    dir: Option<&Path>,
) -> Result<(Learner, bool), LearnerError> {
    let resumed = match dir {
        Some(d) => store::load_for(d, id)?,
        None => None,
    };
    let was_resumed = resumed.is_some();
    let learner = Learner::new(cfg, resumed).map_err(|e| {
        let dir = dir.unwrap_or(Path::new("?"));
        LearnerError::State(format!(
            "{}: {e}; give this learner another --state-dir",
            dir.display()
        ))
    })?;
    Ok((learner, was_resumed))
}

/// What vision still holds of the past (all of it when this learner comes late or back after
/// a crash), in order, to be taken before the live stream; overlaps are dropped as replays.
async fn backlog(bus: &Bus) -> Result<VecDeque<Observation>, LearnerError> {
    let mut h = bus
        .history::<Observation>(&bus.keys().observation(), None, Duration::from_secs(10))
        .await?;
    h.sort_by_key(|o| (o.goal, o.frame));
    if !h.is_empty() {
        tracing::info!(
            cached = h.len(),
            "learner: took vision's cached observations"
        );
    }
    Ok(h.into())
}

/// Runs `f` on the learner on a blocking thread (training takes its time) and hands both back.
async fn blocking<T: Send + 'static>(
    mut learner: Learner,
    f: impl FnOnce(&mut Learner) -> T + Send + 'static,
) -> Result<(Learner, T), LearnerError> {
    tokio::task::spawn_blocking(move || {
        let t = f(&mut learner);
        (learner, t)
    })
    .await
    .map_err(|e| LearnerError::Task(e.to_string()))
}

/// Learns a finished goal and saves the state; returns the learner and the new weights.
async fn retrain(
    learner: Learner,
    goal: u32,
    frames: Vec<Observation>,
    dir: Option<PathBuf>,
    id: store::Identity,
) -> Result<(Learner, Weights), LearnerError> {
    let (learner, (w, r)) = blocking(learner, move |l| {
        let learned = l.learn(goal, &frames);
        save(dir.as_deref(), &id, &l.state);
        learned
    })
    .await?;
    tracing::debug!(?r, "retrained");
    Ok((learner, w))
}

/// Saves the state into `dir`, if any; a failure is logged loudly, and the old file stays.
fn save(dir: Option<&Path>, id: &store::Identity, state: &LearnerState) {
    if let Some(Err(e)) = dir.map(|d| store::save(d, id, state)) {
        tracing::error!("learner could not save its state: {e}");
    }
}
