//! The loop without a bus: the same service logic called in the lockstep order, in one
//! thread, for any setup. `gannet up` runs over Zenoh ([`crate::over_zenoh`]); this is
//! `gannet up --no-bus`, for quick sweeps and for tests that check the Zenoh run against it.
//!
//! Every frame goes to the learner first (a goal is retrained on when the first frame of the
//! next arrives, and a landing goal also within, every so many frames), then to the
//! experiment, then, while its goal lasts, to the controller, whose commands go to the plant.

use std::collections::VecDeque;

use anyhow::{anyhow, Result};

use gannet_controller::Controller;
use gannet_experiment::{Progress, Task};
use gannet_learner::Learner;
use gannet_plant::{Out, Plant};
use gannet_schema::{Goal, JointCommand, Observation};
use gannet_vision::observe;

use crate::setup::{Services, Setup};

/// Plays `task` with the controller and learner of `services`; returns the records, and
/// `progress` sees each as its goal ends.
pub fn run<T: Task>(
    setup: &Setup,
    services: Services,
    mut task: T,
    mut progress: impl FnMut(&T::Record),
) -> Result<Vec<T::Record>> {
    if task.total() == 0 {
        return Ok(Vec::new());
    }
    let mut plant = setup.plant();
    let mut ctl = Controller::new(services.controller);
    let mut learner = Learner::new(services.learner, None)?;
    let mut queue: VecDeque<Goal> = VecDeque::from([task.start()?]);
    while let Some(goal) = queue.pop_front() {
        ctl.on_goal(goal.clone());
        let mut outs: VecDeque<Out> = plant.on_goal(&goal)?.into();
        while let Some(o) = outs.pop_front() {
            let p = match o {
                Out::State(_) => continue,
                Out::Truth(t) => task.on_truth(t)?,
                Out::Frame(f) => {
                    let obs: Observation = observe(&f, f.header);
                    let mut cmds = learn(&mut learner, &mut ctl, &mut task, &obs)?;
                    let p = task.on_observation(obs.clone())?;
                    if matches!(p, Progress::Nothing) {
                        cmds.extend(ctl.on_observation(obs));
                    }
                    execute(&mut plant, &cmds, &mut outs);
                    p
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
    Ok(task.records().to_vec())
}

/// The learner takes `obs`; the weights it makes go to the controller, and what they say of
/// the world to the experiment. Returns the commands they made possible.
fn learn<T: Task>(
    learner: &mut Learner,
    ctl: &mut Controller,
    task: &mut T,
    obs: &Observation,
) -> Result<Vec<JointCommand>> {
    let mut cmds = Vec::new();
    let mut weights = Vec::new();
    if let Some((g, frames)) = learner.on_observation(obs.clone()) {
        let (w, r) = learner.learn(g, &frames);
        tracing::debug!(?r, step_limit = ?w.step_limit_rad, setpoint_limit = ?w.setpoint_limit, "retrained");
        weights.push(w);
    }
    if let Some((w, _)) = learner.learn_within() {
        weights.push(w);
    }
    for w in weights {
        // Lockstep: the weights come before the goal after them ends; nothing to mend.
        task.on_world(w.trained_through_goal, w.world);
        cmds.extend(ctl.on_weights(w).map_err(|e| anyhow!("{e:?}"))?);
    }
    Ok(cmds)
}

/// The plant executes `cmds`; what it puts out joins `outs`.
fn execute(plant: &mut Plant, cmds: &[JointCommand], outs: &mut VecDeque<Out>) {
    for c in cmds {
        outs.extend(plant.on_command(c).unwrap_or_default());
    }
}
