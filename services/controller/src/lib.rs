//! gannet-controller: maps (ξ[i], ξd, θ[i]) to a joint command with the current network.
//!
//! The logic ([`policy`]) is pure: a [`Controller`] takes goals, weights and observations and
//! returns commands. Before any weights exist it makes the paper's small random move; it swaps
//! in new weights between steps and refuses weights of the wrong shape or with non-finite
//! values, keeping the old. In lockstep, goal k runs on the weights trained through goal
//! k − 2, so the run is deterministic while training overlaps the next goal. It never trains
//! and never reads ground truth. The service ([`run`]) wires it to the bus and watches the
//! learner's liveliness: with no learner alive for `learner_grace_s` (it never came, or it
//! died) the loop goes on with the newest weights held instead of waiting; when a learner is
//! back, goals wait for their lagged weights again.

pub mod land;
pub mod policy;

pub use land::{Lander, LanderConfig, Phase};
pub use policy::{Controller, ControllerConfig, Policy, Rejected};

use gannet_bus::{Bus, BusError, Shutdown};
use gannet_schema::{Goal, JointCommand, Observation, Weights};

/// Runs the controller service until `shutdown` fires.
pub async fn run(bus: Bus, cfg: ControllerConfig, mut shutdown: Shutdown) -> Result<(), BusError> {
    let keys = bus.keys().clone();
    let mut goals = bus.subscribe::<Goal>(&keys.goal()).await?;
    let mut weights = bus.subscribe::<Weights>(&keys.weights()).await?;
    let mut obs = bus.subscribe::<Observation>(&keys.observation()).await?;
    let out = bus.publisher::<JointCommand>(&keys.command()).await?;
    let mut learner = bus.presence(&keys.alive("learner")).await?;
    let _alive = bus.alive().await?;
    let grace = std::time::Duration::from_secs_f64(cfg.learner_grace_s.max(0.0));
    let mut ctl = Controller::new(cfg);
    // No learner seen yet: wait for one this long.
    let mut give_up = Some(tokio::time::Instant::now() + grace);
    // A controller that starts late asks for the learner's latest weights at once.
    for w in bus
        .query::<Weights>(&keys.weights(), std::time::Duration::from_secs(2))
        .await?
    {
        let v = w.version;
        if let Err(e) = ctl.on_weights(w) {
            tracing::warn!(version = v, "controller refused the queried weights: {e:?}");
        }
    }
    loop {
        let cmds = tokio::select! {
            _ = shutdown.wait() => break,
            g = goals.recv() => match g { Some(g) => ctl.on_goal(g), None => break },
            w = weights.recv() => match w {
                Some(w) => {
                    let v = w.version;
                    ctl.on_weights(w).unwrap_or_else(|e| {
                        tracing::warn!(version = v, "controller refused weights: {e:?}; keeping the old ones");
                        Vec::new()
                    })
                }
                None => break,
            },
            o = obs.recv() => match o { Some(o) => ctl.on_observation(o), None => break },
            p = learner.recv() => match p {
                Some(true) => {
                    give_up = None;
                    ctl.set_learner_present(true)
                }
                Some(false) => {
                    tracing::warn!("the learner went; waiting {grace:?} for it");
                    give_up = Some(tokio::time::Instant::now() + grace);
                    Vec::new()
                }
                None => break,
            },
            _ = tokio::time::sleep_until(give_up.unwrap_or_else(tokio::time::Instant::now)), if give_up.is_some() => {
                give_up = None;
                tracing::warn!(
                    weights = ?ctl.weights_version(),
                    "no learner for {grace:?}: going on with the newest weights held"
                );
                ctl.set_learner_present(false)
            }
        };
        for mut c in cmds {
            c.header = bus.header();
            out.put(&c).await?;
        }
    }
    Ok(())
}
