//! gannet-plant: owns the robot. Today the simulator of `gannet-sim`, behind the same keys a
//! driver for a real arm would use.
//!
//! Step mode with the lockstep clock: on a goal the plant sets up the scene and publishes the
//! settled frame of step 0; on each command it moves the hand joints until they settle,
//! publishing a frame every camera period on the way (the learner uses them all) and a settled
//! one at the end (the controller acts on it), with the joint state and, in simulation, the
//! ground truth. Simulated time advances only when a command arrives, so a run is
//! deterministic and as fast as the machine allows.
//!
//! Stream mode (Setup II): an [`CommandKind::Acceleration`] command is held over one control
//! period (the camera's; the "tick" of the paper's figures), and the frame grabbed at its end
//! is published with the joint state and the truth: every frame is one the controller acts
//! on, while the arm moves. [`Plant`] is the logic, [`run`] the service.

use gannet_bus::{Bus, BusError, Shutdown};
use gannet_schema::{
    CameraFrame, CommandKind, Goal, GroundTruth, Header, JointCommand, JointState,
};
use gannet_sim::{Frame, SimError, Simulator};

/// What the plant publishes.
#[derive(Debug, Clone)]
pub enum Out {
    Frame(CameraFrame),
    State(JointState),
    Truth(GroundTruth),
}

#[derive(Debug)]
pub struct Plant {
    pub sim: Simulator,
    goal: Option<u32>,
    /// A landing goal's τd: its first frame's time plus its duration.
    land_at_s: Option<f64>,
    /// A landing goal's schedule of learning within it.
    learn_every: u32,
    /// The command kind the current goal's mode takes.
    mode: CommandKind,
    step: u32,
    frame: u32,
    /// Commands refused, by [`Refusal`].
    pub refused: [u64; 3],
}

impl Plant {
    pub fn new(sim: Simulator) -> Self {
        Self {
            sim,
            goal: None,
            land_at_s: None,
            learn_every: 0,
            mode: CommandKind::DeltaPosition,
            refused: [0; 3],
            step: 0,
            frame: 0,
        }
    }

    /// Adds the frame to `out`, after the joint state and truth when `with_state` (the frames
    /// the controller acts on).
    fn publish(&mut self, f: Frame, with_state: bool, out: &mut Vec<Out>) {
        let goal = self.goal.unwrap_or(0);
        let h = Header::now(0);
        if with_state {
            out.push(Out::State(JointState {
                header: h,
                goal,
                step: self.step,
                sim_time_s: f.time_s,
                position_rad: f.joints_rad.clone(),
                velocity_rad_s: f.velocities_rad_s.clone(),
            }));
            if let Some(target) = self.sim.target() {
                out.push(Out::Truth(GroundTruth {
                    header: h,
                    goal,
                    step: self.step,
                    sim_time_s: f.time_s,
                    hand_in_world_m: f.hand_in_world_m,
                    target,
                    camera_tilt_rad: f.tilt_rad,
                }));
            }
        }
        out.push(Out::Frame(CameraFrame {
            header: h,
            goal,
            step: self.step,
            frame: self.frame,
            settled: f.settled,
            sim_time_s: f.time_s,
            joints_rad: f.joints_rad,
            width: self.sim.camera.width,
            height: self.sim.camera.height,
            bits: f.bits,
            velocities_rad_s: f.velocities_rad_s,
            accelerations_rad_s2: f.accelerations_rad_s2,
            land_at_s: self.land_at_s,
            learn_every: self.learn_every,
        }));
        self.frame += 1;
    }

    /// Sets up a goal's scene and grabs its first, settled frame. A goal without a scene (a
    /// real robot's) starts where the arm is.
    pub fn on_goal(&mut self, g: &Goal) -> Result<Vec<Out>, SimError> {
        if let Some(s) = &g.scene {
            self.sim.reset(s)?;
        }
        self.goal = Some(g.index);
        self.step = 0;
        self.frame = 0;
        let mut out = Vec::new();
        let f = self.sim.grab(true);
        self.land_at_s = g.landing.map(|l| f.time_s + l.duration_s);
        self.learn_every = g.landing.map_or(0, |l| l.learn_every);
        self.mode = match g.landing {
            Some(_) => CommandKind::Acceleration,
            None => CommandKind::DeltaPosition,
        };
        self.publish(f, true, &mut out);
        Ok(out)
    }

    /// Executes a command for the current goal's next step; anything else is stale and
    /// ignored (`None`).
    /// Executes `c` if it is the next command of the current goal, of the kind the goal's
    /// mode takes (a move in step mode, an acceleration in stream mode), one value per hand
    /// joint; refuses anything else, by reason, and counts it.
    pub fn on_command(&mut self, c: &JointCommand) -> Result<Vec<Out>, Refusal> {
        let refusal = if Some(c.goal) != self.goal || c.step != self.step + 1 {
            Some(Refusal::NotNext)
        } else if c.kind != self.mode {
            Some(Refusal::WrongKind)
        } else if c.values.len() != self.sim.model.hand.len() {
            Some(Refusal::WrongLength)
        } else {
            None
        };
        if let Some(r) = refusal {
            self.refused[r as usize] += 1;
            return Err(r);
        }
        self.step = c.step;
        let mut out = Vec::new();
        match c.kind {
            CommandKind::DeltaPosition => {
                let mut frames = Vec::new();
                self.sim.execute_delta(&c.values, |f| frames.push(f));
                for f in frames {
                    let settled = f.settled;
                    self.publish(f, settled, &mut out);
                }
            }
            CommandKind::Acceleration => {
                let f = self.sim.execute_acceleration(&c.values);
                self.publish(f, true, &mut out);
            }
        }
        Ok(out)
    }
}

/// Why the plant refused a command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refusal {
    /// Not the next step of the current goal (stale, repeated, or ahead).
    NotNext = 0,
    /// Not the kind the goal's mode takes.
    WrongKind = 1,
    /// Not one value per hand joint.
    WrongLength = 2,
}

impl std::fmt::Display for Refusal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::NotNext => "not the next step of the current goal",
            Self::WrongKind => "not the command kind of the goal's mode",
            Self::WrongLength => "not one value per hand joint",
        })
    }
}

/// Runs the plant service until `shutdown` fires.
pub async fn run(bus: Bus, mut plant: Plant, mut shutdown: Shutdown) -> Result<(), BusError> {
    let keys = bus.keys().clone();
    let mut goals = bus.subscribe::<Goal>(&keys.goal()).await?;
    let mut cmds = bus.subscribe::<JointCommand>(&keys.command()).await?;
    let frames = bus.publisher::<CameraFrame>(&keys.frame()).await?;
    let states = bus.publisher::<JointState>(&keys.state()).await?;
    let truths = bus.publisher::<GroundTruth>(&keys.truth()).await?;
    let _alive = bus.alive().await?;
    let refusals = gannet_bus::throttle::Throttle::default();
    loop {
        let out = tokio::select! {
            _ = shutdown.wait() => break,
            g = goals.recv() => match g {
                Some(g) => match plant.on_goal(&g) {
                    Ok(o) => o,
                    Err(e) => {
                        tracing::error!(goal = g.index, "plant cannot set up the goal: {e}");
                        continue;
                    }
                },
                None => break,
            },
            c = cmds.recv() => match c {
                Some(c) => match plant.on_command(&c) {
                    Ok(o) => o,
                    Err(why) => {
                        if let Some(held) = refusals.check(std::time::Instant::now()) {
                            tracing::warn!(goal = c.goal, step = c.step, refused = ?plant.refused, held_back = held, "plant refused a command: {why}");
                        }
                        continue;
                    }
                },
                None => break,
            },
        };
        // Truth and state first: they belong to the settled frame that ends the batch.
        for o in &out {
            match o {
                Out::Truth(t) => {
                    let mut t = t.clone();
                    t.header = bus.header();
                    truths.put(&t).await?;
                }
                Out::State(s) => {
                    let mut s = s.clone();
                    s.header = bus.header();
                    states.put(&s).await?;
                }
                Out::Frame(_) => {}
            }
        }
        for o in out {
            if let Out::Frame(mut f) = o {
                f.header = bus.header();
                frames.put(&f).await?;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use gannet_schema::{Disc, Scene, Tolerance, Xi};

    fn plant_and_goal() -> (Plant, Goal) {
        let (model, profile) =
            gannet_sim::profile::load_robot(&gannet_sim::RobotSource::default(), None, &[])
                .unwrap();
        let sim = Simulator::new(model, &profile);
        let mut start = vec![0.0; sim.model.chain.dof()];
        for (&w, &s) in sim.model.wrist.iter().zip(&profile.start.wrist_seed_rad) {
            start[w] = s;
        }
        let (q, _) = sim.model.pose_with_hand(&start, &[0.1, 0.6, 1.5]);
        let goal = Goal {
            header: Header::now(0),
            index: 4,
            desired: Xi {
                x_px: 0.0,
                y_px: 0.0,
                area_px: 500.0,
            },
            tolerance: Tolerance {
                centroid_px: 0.5,
                area_frac: 0.01,
            },
            max_steps: 50,
            scene: Some(Scene {
                start_joints_rad: q,
                target: Disc {
                    centre_in_world_m: [0.6, 0.0, 0.0],
                    radius_m: 0.02,
                },
                camera_rotation_rad: 0.0,
                noise_centroid_px: 0.0,
                noise_area_frac: 0.0,
                noise_seed: 0,
            }),
            landing: None,
        };
        (Plant::new(sim), goal)
    }

    #[test]
    fn stream_commands_give_one_frame_a_period_with_state_and_truth() {
        let (mut plant, mut goal) = plant_and_goal();
        goal.landing = Some(gannet_schema::Landing {
            duration_s: 2.0,
            learn_every: 0,
        });
        plant.on_goal(&goal).unwrap();
        let period = plant.sim.period_s;
        let mut last_time = 0.0;
        for step in 1..=3 {
            let c = JointCommand {
                header: Header::now(0),
                goal: 4,
                step,
                kind: CommandKind::Acceleration,
                values: vec![0.5, 0.0, 0.0],
            };
            let out = plant.on_command(&c).unwrap();
            assert_eq!(out.len(), 3, "state, truth and one frame");
            let Some(Out::Frame(f)) = out.last() else {
                panic!("the frame comes last: {out:?}")
            };
            assert!(!f.settled, "the arm is moving");
            assert_eq!((f.step, f.frame), (step, step));
            assert!((f.sim_time_s - last_time - period).abs() < 1e-9 || step == 1);
            last_time = f.sim_time_s;
            let h = plant.sim.model.hand[0];
            assert!(
                (f.velocities_rad_s[h] - 0.5 * period * f64::from(step)).abs() < 0.02,
                "θ̇ {} after {step} ticks at 0.5 rad/s²",
                f.velocities_rad_s[h]
            );
        }
        // A stale command (wrong step) is ignored.
        let mut c = JointCommand {
            header: Header::now(0),
            goal: 4,
            step: 9,
            kind: CommandKind::Acceleration,
            values: vec![0.0; 3],
        };
        assert_eq!(plant.on_command(&c).unwrap_err(), Refusal::NotNext);
        // A move in stream mode, and a command for too few joints, are refused by name.
        c.step = 4;
        c.kind = CommandKind::DeltaPosition;
        assert_eq!(plant.on_command(&c).unwrap_err(), Refusal::WrongKind);
        c.kind = CommandKind::Acceleration;
        c.values = vec![0.0; 2];
        assert_eq!(plant.on_command(&c).unwrap_err(), Refusal::WrongLength);
        assert_eq!(plant.refused, [1, 1, 1]);
        c.values = vec![0.0; 3];
        assert!(plant.on_command(&c).is_ok());
    }
}
