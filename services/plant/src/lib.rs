//! gannet-plant: owns the robot. Today the simulator of `gannet-sim`, behind the same keys a
//! driver for a real arm would use.
//!
//! Step mode with the lockstep clock: on a goal the plant sets up the scene and publishes the
//! settled frame of step 0; on each command it moves the hand joints until they settle,
//! publishing a frame every camera period on the way (the learner uses them all) and a settled
//! one at the end (the controller acts on it), with the joint state and, in simulation, the
//! ground truth. Simulated time advances only when a command arrives, so a run is
//! deterministic and as fast as the machine allows. [`Plant`] is the logic, [`run`] the service.

use gannet_bus::{Bus, BusError, Shutdown};
use gannet_schema::{CameraFrame, Goal, GroundTruth, Header, JointCommand, JointState};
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
    step: u32,
    frame: u32,
}

impl Plant {
    pub fn new(sim: Simulator) -> Self {
        Self {
            sim,
            goal: None,
            step: 0,
            frame: 0,
        }
    }

    fn publish(&mut self, f: Frame, out: &mut Vec<Out>) {
        let goal = self.goal.unwrap_or(0);
        let h = Header::now(0);
        if f.settled {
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
        self.publish(f, &mut out);
        Ok(out)
    }

    /// Executes a command for the current goal's next step; anything else is stale and
    /// ignored (`None`).
    pub fn on_command(&mut self, c: &JointCommand) -> Option<Vec<Out>> {
        if Some(c.goal) != self.goal || c.step != self.step + 1 {
            return None;
        }
        self.step = c.step;
        let mut frames = Vec::new();
        self.sim.execute_delta(&c.values, |f| frames.push(f));
        let mut out = Vec::with_capacity(frames.len() + 2);
        for f in frames {
            self.publish(f, &mut out);
        }
        Some(out)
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
                    Some(o) => o,
                    None => {
                        tracing::warn!(goal = c.goal, step = c.step, "plant ignored a stale command");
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
