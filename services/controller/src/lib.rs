//! gannet-controller: maps (ξ[i], ξd, θ[i]) to a joint command with the current network.
//!
//! The logic is pure: a [`Controller`] ([`controller`], the shell) takes goals, weights and
//! observations and returns commands, made by one [`Policy`] per setup ([`policy`]): Setup
//! I's [`reaching`] (before any weights exist, the paper's small random move), [`oracle`], and
//! the peers a user would pick instead, [`broyden`] and [`ibvs`] (stepping by [`servo`]),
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
pub mod broyden;
pub mod controller;
pub mod ibvs;
pub mod lander;
pub mod landing;
pub mod oracle;
pub mod policy;
pub mod reaching;
pub mod servo;

pub use broyden::BroydenPolicy;
pub use controller::{Controller, ControllerConfig, PolicyConfig, Rejected};
pub use ibvs::{IbvsPolicy, Interaction};
pub use lander::{Lander, LanderConfig, Phase};
pub use landing::LandPolicy;
pub use oracle::OraclePolicy;
pub use policy::Policy;
pub use reaching::ReachPolicy;

use gannet_bus::throttle::Throttle;
use gannet_bus::{Bus, BusError, Reask, Shutdown};
use gannet_schema::{Goal, JointCommand, Observation, Weights};

/// Commands a restarted plant can get again.
pub const COMMAND_CACHE: usize = 16;
/// Observations a restarted controller asks for: more than a goal's in either setup, so it
/// can take its goal from the start again.
const RESUME_OBSERVATIONS: u32 = 4096;
/// Observations a waiting controller asks for again.
const REASK_OBSERVATIONS: u32 = 256;

/// Runs the controller service until `shutdown` fires. It asks the caches of goals, weights
/// and observations for what it missed when it starts (so a restarted controller takes its
/// goal from the start again, on the same weights) and whenever nothing came for a while.
pub async fn run(bus: Bus, cfg: ControllerConfig, mut shutdown: Shutdown) -> Result<(), BusError> {
    let keys = bus.keys().clone();
    let mut goals = bus.subscribe_ordered::<Goal>(&keys.goal()).await?;
    let mut weights = bus.subscribe_ordered::<Weights>(&keys.weights()).await?;
    let acted_on = keys.acted_on(cfg.policy.stream());
    let mut obs = bus.subscribe_ordered::<Observation>(&acted_on).await?;
    let out = bus
        .cached_publisher::<JointCommand>(&keys.command(), COMMAND_CACHE)
        .await?;
    let mut learner = bus.presence(&keys.alive("learner")).await?;
    let _alive = bus.alive().await?;
    let grace = patience(cfg.learner_grace_s);
    let stall = patience(cfg.learner_stall_s);
    let mut ctl = Controller::new(cfg);
    // The weights an observation waits for with a learner alive, and since when.
    let mut awaited: Option<((u32, Option<u32>), tokio::time::Instant)> = None;
    // No learner seen yet: wait for one this long.
    let mut give_up = Some(tokio::time::Instant::now() + grace);
    let (refusals, weight_refusals) = (Throttle::default(), Throttle::default());
    let mut reask = Reask::new();
    // What a restarted controller missed comes before the live messages waiting for it.
    let mut cmds = recover(
        &bus,
        &mut ctl,
        RESUME_OBSERVATIONS,
        (&refusals, &weight_refusals),
    )
    .await?;
    loop {
        for mut c in cmds {
            c.header = bus.header();
            out.put(&c).await?;
        }
        cmds = tokio::select! {
            _ = shutdown.wait() => break,
            _ = reask.due() => {
                reask.asked();
                recover(&bus, &mut ctl, REASK_OBSERVATIONS, (&refusals, &weight_refusals)).await?
            }
            g = goals.recv() => match g { Some(g) => ctl.on_goal(g), None => break },
            w = weights.recv() => match w {
                Some(w) => take_weights(&mut ctl, w, &weight_refusals),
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
        reask.progressed();
        awaited = match (ctl.awaited(), awaited) {
            (Some(a), Some((b, since))) if a == b => Some((b, since)),
            (a, _) => a.map(|a| (a, tokio::time::Instant::now())),
        };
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

/// What the caches hold that this controller has not taken: goals, weights (in version
/// order) and the `recent` newest observations, in order.
async fn recover(
    bus: &Bus,
    ctl: &mut Controller,
    recent: u32,
    (refusals, weight_refusals): (&Throttle, &Throttle),
) -> Result<Vec<JointCommand>, BusError> {
    let keys = bus.keys();
    let mut cmds = Vec::new();
    let mut goals = bus
        .history::<Goal>(&keys.goal(), Some(4), Reask::TIMEOUT)
        .await?;
    goals.sort_by_key(|g| g.index);
    for g in goals {
        if ctl.newest_goal().is_none_or(|n| g.index > n) {
            cmds.extend(ctl.on_goal(g));
        }
    }
    let mut ws = bus
        .history::<Weights>(&keys.weights(), None, Reask::TIMEOUT)
        .await?;
    ws.sort_by_key(|w| w.version);
    for w in ws {
        // The cache holds the weights taken already: older ones are expected here, and only
        // those lost on the way are taken.
        match ctl.on_weights(w) {
            Ok(c) => cmds.extend(c),
            Err(Rejected::Older { .. }) => {}
            Err(e) => {
                if let Some(held) = weight_refusals.check(std::time::Instant::now()) {
                    tracing::warn!(held_back = held, "controller refused cached weights: {e:?}");
                }
            }
        }
    }
    let mut os = bus
        .history::<Observation>(&keys.acted_on(ctl.stream()), Some(recent), Reask::TIMEOUT)
        .await?;
    os.sort_by_key(|o| (o.goal, o.frame));
    for o in os {
        cmds.extend(observe(ctl, o, refusals));
    }
    Ok(cmds)
}

/// The controller takes `w`; a refusal is logged, at most once a period.
fn take_weights(ctl: &mut Controller, w: Weights, refusals: &Throttle) -> Vec<JointCommand> {
    let v = w.version;
    ctl.on_weights(w).unwrap_or_else(|e| {
        if let Some(held) = refusals.check(std::time::Instant::now()) {
            tracing::warn!(
                version = v,
                held_back = held,
                "controller refused weights: {e:?}; keeping the old ones"
            );
        }
        Vec::new()
    })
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
