//! The loop without a bus: the same service logic called in the lockstep order, in one
//! thread. `gannet up` runs over Zenoh; this is for tests that check the Zenoh run against
//! it and for quick sweeps of the learning levers (`gannet up --no-bus`).

use std::collections::VecDeque;

use anyhow::{anyhow, Result};

use gannet_controller::Controller;
use gannet_experiment::{GoalRecord, Progress};
use gannet_learner::Learner;
use gannet_plant::Out;
use gannet_schema::{Goal, Observation};
use gannet_vision::observe;

use crate::setup::{ControllerArg, Setup};

/// Runs `goals` goals and returns their records; `progress` sees each.
pub fn run(
    setup: &Setup,
    which: ControllerArg,
    goals: u32,
    rotate_at: u32,
    rotate_deg: f64,
    mut progress: impl FnMut(&GoalRecord),
) -> Result<Vec<GoalRecord>> {
    let mut plant = setup.plant();
    let mut ctl = Controller::new(setup.controller(which));
    let mut learner = Learner::new(setup.learner(), None);
    let mut exp = setup.experiment(goals, rotate_at, rotate_deg);
    if goals == 0 {
        return Ok(Vec::new());
    }
    let mut queue: VecDeque<Goal> = VecDeque::from([exp.start().map_err(|e| anyhow!(e))?]);
    while let Some(goal) = queue.pop_front() {
        ctl.on_goal(goal.clone());
        let mut outs: VecDeque<Out> = plant.on_goal(&goal)?.into();
        while let Some(o) = outs.pop_front() {
            let p = match o {
                Out::State(_) => continue,
                Out::Truth(t) => exp.on_truth(t).map_err(|e| anyhow!(e))?,
                Out::Frame(f) => {
                    let obs: Observation = observe(&f, f.header);
                    if let Some((g, frames)) = learner.on_observation(obs.clone()) {
                        let (w, r) = learner.learn(g, &frames);
                        tracing::debug!(?r, step_limit = ?w.step_limit_rad, setpoint_limit = ?w.setpoint_limit, "retrained");
                        for c in ctl.on_weights(w).map_err(|e| anyhow!("{e:?}"))? {
                            outs.extend(plant.on_command(&c).unwrap_or_default());
                        }
                    }
                    for c in ctl.on_observation(obs.clone()) {
                        outs.extend(plant.on_command(&c).unwrap_or_default());
                    }
                    exp.on_observation(obs).map_err(|e| anyhow!(e))?
                }
            };
            if let Progress::Ended(rec, next) = p {
                progress(&rec);
                if let Some(g) = next {
                    queue.push_back(*g);
                }
            }
        }
    }
    Ok(exp.records)
}

/// Setup II in lockstep: `goals` landing goals; returns their records. `progress` sees each.
///
/// The learner takes every frame as over the bus: a goal is retrained on when the first frame
/// of the next arrives, and, learning within goals (`--land-learn-every`), on its frames so
/// far every so many frames, whose weights then fly the rest of the goal. Without it, goal k
/// flies on the network trained through goal k − 2.
pub fn run_land(
    setup: &Setup,
    goals: u32,
    mut progress: impl FnMut(&gannet_experiment::LandRecord),
) -> Result<Vec<gannet_experiment::LandRecord>> {
    use gannet_controller::Lander;
    use gannet_experiment::LandScoring;

    let mut plant = setup.plant();
    let mut maker = setup.land_maker();
    let mut lander = Lander::new(setup.lander());
    // The learner service's logic, so that both learn the same.
    let mut learner = gannet_learner::Learner::new(setup.land_learner_service(), None);
    let mut records = Vec::new();
    let within = setup.within();
    let net_of = |w: &gannet_schema::Weights| {
        w.net
            .as_ref()
            .and_then(|p| gannet_neural::Mlp::from_wire(p).ok())
    };
    // Without learning within goals, as over the bus: goal k runs on the network trained
    // through goal k − 2.
    let mut nets: std::collections::BTreeMap<u32, gannet_neural::Mlp> = Default::default();
    for index in 0..goals {
        let goal = maker.next(index).map_err(|e| anyhow!(e))?;
        if let (false, Some(net)) = (
            within.applies(index),
            index.checked_sub(2).and_then(|k| nets.remove(&k)),
        ) {
            lander.set_network(Some(net));
        }
        lander.on_goal(goal.clone());
        let mut scoring = LandScoring::new(goal.clone());
        let mut outs: VecDeque<Out> = plant.on_goal(&goal)?.into();
        let mut record = None;
        let mut phases = Vec::new();
        while let Some(o) = outs.pop_front() {
            match o {
                Out::State(_) => {}
                Out::Truth(t) => {
                    if record.is_none() {
                        record = scoring.on_truth(&t);
                    }
                }
                Out::Frame(f) => {
                    let obs = observe(&f, f.header);
                    if let Some((g, frames)) = learner.on_observation(obs.clone()) {
                        let (w, _) = learner.learn(g, &frames);
                        if let Some(net) = net_of(&w) {
                            nets.insert(g, net);
                            nets.retain(|&k, _| k + 2 >= g);
                        }
                    }
                    if let Some((w, _)) = learner.learn_within() {
                        lander.set_network(net_of(&w));
                    }
                    if record.is_none() {
                        record = scoring.on_observation(&obs);
                    }
                    if record.is_some() {
                        continue;
                    }
                    if let Some((c, phase)) = lander.on_observation(&obs) {
                        phases.push(phase);
                        outs.extend(plant.on_command(&c).unwrap_or_default());
                    }
                }
            }
        }
        let record =
            record.ok_or_else(|| anyhow!("landing goal {index} ended without a record"))?;
        let count = |p| phases.iter().filter(|&&q| q == p).count();
        tracing::debug!(
            goal = index,
            explore = count(gannet_controller::Phase::Explore),
            track = count(gannet_controller::Phase::Track),
            finish = count(gannet_controller::Phase::Finish),
            distance_mm = record.distance_at_tau_m * 1e3,
            speed_mm_per_tick = record.speed_at_tau_m_per_tick * 1e3,
            "landing goal"
        );
        progress(&record);
        records.push(record);
    }
    Ok(records)
}
