//! Probe: drive with the oracle, learn from its frames, compare the learned command with the
//! oracle's on every settled observation.
use clap::Parser;
use gannet::setup::{ControllerArg, Setup, Tuning};
use gannet_controller::Controller;
use gannet_learner::Learner;
use gannet_neural::Mlp;
use gannet_plant::Out;
use gannet_sim::oracle::Oracle;
use gannet_vision::observe;
use std::collections::VecDeque;

#[derive(Parser, Debug)]
struct A {
    #[arg(long, default_value_t = 200)]
    goals: u32,
    #[command(flatten)]
    t: Tuning,
}

fn main() -> anyhow::Result<()> {
    let a = A::parse();
    let setup = Setup::load("deploy/robots/oscar6.urdf".as_ref(), None, 1, a.t.clone())?;
    let mut plant = setup.plant();
    let mut ctl = Controller::new(setup.controller(ControllerArg::Oracle));
    let mut learner = Learner::new(setup.learner(), None);
    let mut exp = setup.experiment(a.goals, 100000, 0.0);
    let oracle = Oracle {
        model: setup.model.clone(),
        focal_px: setup.profile.camera.focal_px,
        camera_rotation_rad: 0.0,
        target_radius_m: 0.02,
    };
    let mut queue = VecDeque::from([exp.start().unwrap()]);
    let mut errs: Vec<(u32, f64, f64)> = vec![];
    while let Some(goal) = queue.pop_front() {
        ctl.on_goal(goal.clone());
        let mut outs: VecDeque<Out> = plant.on_goal(&goal)?.into();
        while let Some(o) = outs.pop_front() {
            let p = match o {
                Out::State(_) => continue,
                Out::Truth(t) => exp.on_truth(t).unwrap(),
                Out::Frame(f) => {
                    let obs = observe(&f, f.header);
                    if let Some((g, frames)) = learner.on_observation(obs.clone()) {
                        let (_w, r) = learner.learn(g, &frames);
                        if g % 20 == 0 {
                            eprintln!("{r:?}");
                        }
                    }
                    if obs.settled && obs.visible && !obs.touches_border {
                        if let Some(net) = learner
                            .state
                            .net
                            .as_ref()
                            .and_then(|p| Mlp::from_wire(p).ok())
                        {
                            let want = oracle.command(&obs.joints_rad, &obs.xi, &goal.desired);
                            let got = net.eval(&setup.reach.input(
                                &obs.xi,
                                &goal.desired,
                                &obs.joints_rad,
                            ));
                            let e: f64 = want
                                .iter()
                                .zip(&got)
                                .map(|(a, b)| (a - b).powi(2))
                                .sum::<f64>()
                                .sqrt();
                            let n: f64 = want.iter().map(|a| a * a).sum::<f64>().sqrt();
                            errs.push((obs.goal, e, n));
                        }
                    }
                    for c in ctl.on_observation(obs.clone()) {
                        outs.extend(plant.on_command(&c).unwrap_or_default());
                    }
                    exp.on_observation(obs).unwrap()
                }
            };
            if let gannet_experiment::Progress::Ended(_, Some(g)) = p {
                queue.push_back(g);
            }
        }
    }
    for chunk in errs.chunks(errs.len().max(10) / 10) {
        let m = chunk.iter().map(|c| c.1).sum::<f64>() / chunk.len() as f64;
        let n = chunk.iter().map(|c| c.2).sum::<f64>() / chunk.len() as f64;
        println!(
            "goals {}..{}: |learned - oracle| {:.4} rad (oracle step {:.4} rad)",
            chunk[0].0,
            chunk[chunk.len() - 1].0,
            m,
            n
        );
    }
    Ok(())
}
