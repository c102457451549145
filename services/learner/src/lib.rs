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
//!   [`Retrainer`] per setup ([`retrain`]): Setup I's [`reach`] (samples by
//!   [`interpolation`], [`change`] detection) and Setup II's [`landing`].
//! - [`store`]: the state directory; [`run`]: the service.

pub mod change;
pub mod interpolation;
pub mod landing;
pub mod learner;
pub mod reach;
pub mod retrain;
pub mod store;

pub use landing::{LandLearner, LandLearnerConfig};
pub use learner::{Learner, LearnerConfig, LearnerState, Mismatch};
pub use reach::{BinKey, ReachLearner, ReachLearnerConfig, SetpointLimit, StepLimit};
pub use retrain::{Kept, Limits, Retrain, Retrainer};

use std::path::PathBuf;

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

/// Runs the learner service until `shutdown` fires. With a state directory, resumes from it
/// and saves to it after every retrain.
pub async fn run(
    bus: Bus,
    cfg: LearnerConfig,
    state_dir: Option<PathBuf>,
    mut shutdown: Shutdown,
) -> Result<(), LearnerError> {
    let keys = bus.keys().clone();
    let resumed = match &state_dir {
        Some(d) => store::load(d)?,
        None => None,
    };
    let was_resumed = resumed.is_some();
    let mut learner = Learner::new(cfg, resumed).map_err(|e| {
        let dir = state_dir.as_deref().unwrap_or(std::path::Path::new("?"));
        LearnerError::State(format!(
            "{}: {e}; give this learner another --state-dir",
            dir.display()
        ))
    })?;
    // History from vision's cache on start (what came while this learner was down), and
    // recovery of what a short disconnect loses.
    let mut obs = bus
        .subscribe_recovering::<Observation>(&keys.observation())
        .await?;
    let out = bus.publisher::<Weights>(&keys.weights()).await?;
    let latest = bus.latest::<Weights>(&keys.weights()).await?;
    let _alive = bus.alive().await?;
    let publish = |mut w: Weights| {
        w.header = bus.header();
        latest.set(&w);
        let out = &out;
        async move { out.put(&w).await }
    };
    if was_resumed {
        tracing::info!(
            version = learner.state.version,
            samples = learner.state.kept.bins.len(),
            "learner resumed from its state directory"
        );
        publish(learner.weights()).await?;
    }
    // What vision still holds of the past (all of it when this learner comes late or back
    // after a crash), in order, before the live stream; overlaps are dropped as replays.
    let mut backlog: std::collections::VecDeque<Observation> = {
        let mut h = bus
            .history::<Observation>(&keys.observation(), std::time::Duration::from_secs(10))
            .await?;
        h.sort_by_key(|o| (o.goal, o.frame));
        h.into()
    };
    if !backlog.is_empty() {
        tracing::info!(
            cached = backlog.len(),
            "learner: took vision's cached observations"
        );
    }
    loop {
        let o = match backlog.pop_front() {
            Some(o) => o,
            None => tokio::select! {
                _ = shutdown.wait() => break,
                o = obs.recv() => match o { Some(o) => o, None => break },
            },
        };
        if let Some((goal, frames)) = learner.on_observation(o) {
            let dir = state_dir.clone();
            let (back, w, r) = tokio::task::spawn_blocking(move || {
                let (w, r) = learner.learn(goal, &frames);
                let saved = dir.as_deref().map(|d| store::save(d, &learner.state));
                (learner, w, (r, saved))
            })
            .await
            .map_err(|e| LearnerError::Task(e.to_string()))?;
            learner = back;
            let (r, saved) = r;
            if let Some(Err(e)) = saved {
                tracing::error!("learner could not save its state: {e}");
            }
            tracing::debug!(?r, "retrained");
            if goal % 100 == 0 {
                tracing::info!(
                    goal,
                    version = learner.state.version,
                    observations = learner.state.observations,
                    missed_frames = learner.state.missed_frames,
                    missed_goals = learner.state.missed_goals,
                    lost_in_transport = obs.missed(),
                    "learner"
                );
            }
            publish(w).await?;
        }
        // Learning within a landing goal: the controller waits for these weights.
        if learner.within_due().is_some() {
            let (back, within) = tokio::task::spawn_blocking(move || {
                let w = learner.learn_within();
                (learner, w)
            })
            .await
            .map_err(|e| LearnerError::Task(e.to_string()))?;
            learner = back;
            if let Some((w, _)) = within {
                publish(w).await?;
            }
        }
        if let Some(w) = learner.close_missing() {
            if let Some(Err(e)) = state_dir.as_deref().map(|d| store::save(d, &learner.state)) {
                tracing::error!("learner could not save its state: {e}");
            }
            publish(w).await?;
        }
    }
    tracing::info!(
        version = learner.state.version,
        trained_through_goal = ?learner.state.trained_through_goal,
        observations = learner.state.observations,
        missed_frames = learner.state.missed_frames,
        missed_goals = learner.state.missed_goals,
        lost_in_transport = obs.missed(),
        "learner stops"
    );
    Ok(())
}
