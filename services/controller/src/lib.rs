//! gannet-controller: maps (ξ[i], ξd, θ[i]) to a joint command with the current network.
//!
//! The logic is pure: a [`Controller`] ([`controller`], the shell) takes goals, weights and
//! observations and returns commands, made by one [`Policy`] per setup ([`policy`]): Setup
//! I's [`reaching`] (before any weights exist, the paper's small random move) and [`oracle`],
//! Setup II's [`landing`] over the [`Lander`] ([`lander`], and its [`blind_finish`]). It swaps in new weights between
//! steps and refuses weights of the wrong shape or with non-finite values, keeping the old. In lockstep, goal k runs on the weights trained through goal
//! k − 2, so the run is deterministic while training overlaps the next goal. It never trains
//! and never reads ground truth. The service ([`run`]) wires it to the bus and watches the
//! learner's liveliness: with no learner alive for `learner_grace_s` (it never came, or it
//! died) the loop goes on with the newest weights held instead of waiting; when a learner is
//! back, goals wait for their lagged weights again. A learner that is alive but sends none of
//! the weights an observation waits for in `learner_stall_s` (one given other settings) is
//! warned of and treated as gone until its liveliness changes.

pub mod blind_finish;
pub mod controller;
pub mod lander;
pub mod landing;
pub mod oracle;
pub mod policy;
pub mod reaching;

pub use controller::{Controller, ControllerConfig, PolicyConfig, Rejected};
pub use lander::{Lander, LanderConfig, Phase};
pub use landing::LandPolicy;
pub use oracle::OraclePolicy;
pub use policy::Policy;
pub use reaching::ReachPolicy;

use gannet_bus::throttle::Throttle;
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
    let grace = patience(cfg.learner_grace_s);
    let stall = patience(cfg.learner_stall_s);
    let mut ctl = Controller::new(cfg);
    // The weights an observation waits for with a learner alive, and since when.
    let mut awaited: Option<((u32, Option<u32>), tokio::time::Instant)> = None;
    // No learner seen yet: wait for one this long.
    let mut give_up = Some(tokio::time::Instant::now() + grace);
    take_latest(&bus, &mut ctl).await?;
    let (refusals, weight_refusals) = (Throttle::default(), Throttle::default());
    loop {
        let cmds = tokio::select! {
            _ = shutdown.wait() => break,
            g = goals.recv() => match g { Some(g) => ctl.on_goal(g), None => break },
            w = weights.recv() => match w {
                Some(w) => {
                    let v = w.version;
                    ctl.on_weights(w).unwrap_or_else(|e| {
                        if let Some(held) = weight_refusals.check(std::time::Instant::now()) {
                            tracing::warn!(version = v, held_back = held, "controller refused weights: {e:?}; keeping the old ones");
                        }
                        Vec::new()
                    })
                }
                None => break,
            },
            o = obs.recv() => match o { Some(o) => observe(&mut ctl, o, &refusals), None => break },
            p = learner.recv() => match p {
                Some(true) => {
                    give_up = None;
                    ctl.learner_appeared();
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
            _ = tokio::time::sleep_until(awaited.map_or_else(tokio::time::Instant::now, |(_, t)| t + stall)), if awaited.is_some() && give_up.is_none() => {
                let ((goal, frame), _) = awaited.take().expect("guarded");
                tracing::warn!(
                    goal,
                    frame,
                    "the learner is alive but sent no weights trained through this goal (and \
                     frame) in {stall:?}: is it given the same run file (land.learn_every, \
                     land.learn_within) as this controller? Going on with the newest weights held"
                );
                ctl.set_learner_present(false)
            }
        };
        awaited = match (ctl.awaited(), awaited) {
            (Some(a), Some((b, since))) if a == b => Some((b, since)),
            (a, _) => a.map(|a| (a, tokio::time::Instant::now())),
        };
        for mut c in cmds {
            c.header = bus.header();
            out.put(&c).await?;
        }
    }
    Ok(())
}

/// The controller takes `o`; a refusal is logged, at most once a period.
fn observe(ctl: &mut Controller, o: Observation, refusals: &Throttle) -> Vec<JointCommand> {
    let (goal, before) = (o.goal, (ctl.refused_ahead, ctl.held_still));
    let cmds = ctl.on_observation(o);
    if (ctl.refused_ahead, ctl.held_still) != before {
        if let Some(held) = refusals.check(std::time::Instant::now()) {
            tracing::warn!(
                goal,
                refused_ahead = ctl.refused_ahead,
                held_still = ctl.held_still,
                held_back = held,
                "controller refused an observation for a goal beyond the next, or held the \
                 arm still for a command that was not finite"
            );
        }
    }
    cmds
}

/// A controller that starts late asks for the learner's latest weights at once.
async fn take_latest(bus: &Bus, ctl: &mut Controller) -> Result<(), BusError> {
    let latest = bus
        .query::<Weights>(&bus.keys().weights(), std::time::Duration::from_secs(2))
        .await?;
    for w in latest {
        let v = w.version;
        if let Err(e) = ctl.on_weights(w) {
            tracing::warn!(version = v, "controller refused the queried weights: {e:?}");
        }
    }
    Ok(())
}

/// A patience in seconds as a duration: none for NaN or less, about ten years for infinity.
fn patience(s: f64) -> std::time::Duration {
    let s = if s.is_nan() { 0.0 } else { s.clamp(0.0, 3.0e8) };
    std::time::Duration::from_secs_f64(s)
}

#[cfg(test)]
mod tests {
    use super::patience;
    use std::time::Duration;

    #[test]
    fn a_patience_is_a_duration_for_any_number() {
        assert_eq!(patience(1.5), Duration::from_millis(1500));
        assert_eq!(patience(-2.0), Duration::ZERO);
        assert_eq!(patience(f64::NAN), Duration::ZERO);
        // Infinite: about ten years, and a deadline that far off can still be computed.
        let forever = patience(f64::INFINITY);
        assert!(forever >= Duration::from_secs(300_000_000), "{forever:?}");
        assert!(tokio::time::Instant::now().checked_add(forever).is_some());
    }
}
