//! The plant's logic, pure: a [`Plant`] takes goals and commands and returns what to
//! publish. It admits only the next goal and the next step of the current goal, of the
//! command kind the goal's mode takes, one value per hand joint; it refuses anything else by
//! [`Refusal`] and counts it. Inputs it has already acted on (a replay after a restart) are
//! [`Refusal::Stale`], counted apart and not warned of.
//!
//! Before it acts on an input, [`Plant::before`] gives what a plant restarted on it needs
//! ([`PlantState`]: the arm and clock before the input, and the input): a driver of a real
//! arm reads the arm's pose back after a restart; the simulated arm is this file.
//! [`Plant::resume`] acts on that input again, so it republishes, bit for bit, what the
//! plant published (or was about to) when it was killed.

use serde::{Deserialize, Serialize};

use gannet_schema::{
    CameraFrame, CommandKind, Goal, GroundTruth, Header, JointCommand, JointState,
};
use gannet_sim::{Frame, SimError, SimState, Simulator};

/// What the plant publishes.
#[derive(Debug, Clone)]
pub enum Out {
    Frame(CameraFrame),
    State(JointState),
    Truth(GroundTruth),
}

/// What the plant acts on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Input {
    Goal(Goal),
    Command(JointCommand),
}

/// Where the plant is in the run, beside the arm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Place {
    goal: Option<u32>,
    /// A landing goal's τd: its first frame's time plus its duration.
    land_at_s: Option<f64>,
    /// A landing goal's schedule of learning within it.
    learn_every: u32,
    /// The command kind the current goal's mode takes.
    mode: CommandKind,
    step: u32,
    frame: u32,
}

/// What a plant restarted on its state directory needs: the arm and place before an input,
/// and the input (saved before the plant acts on it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlantState {
    sim: SimState,
    place: Place,
    refused: [u64; REFUSALS],
    input: Input,
}

#[derive(Debug)]
pub struct Plant {
    pub sim: Simulator,
    place: Place,
    /// Inputs refused, by [`Refusal`].
    pub refused: [u64; REFUSALS],
}

/// Why the plant refused an input.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refusal {
    /// Not the next goal, nor the next step of the current goal (ahead, or of another goal).
    NotNext = 0,
    /// Not the kind the goal's mode takes.
    WrongKind = 1,
    /// Not one value per hand joint.
    WrongLength = 2,
    /// A goal or step already acted on (a replay, after a restart or a re-ask).
    Stale = 3,
    /// A value not finite, or beyond what the joint can do in one command: a move further
    /// than its velocity limit covers in the longest move (`max_move_s`), an acceleration
    /// above what takes it from rest to that limit in one period.
    Envelope = 4,
}

/// How many kinds of [`Refusal`] there are.
pub const REFUSALS: usize = 5;

impl std::fmt::Display for Refusal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::NotNext => "not the next goal or the next step of the current goal",
            Self::WrongKind => "not the command kind of the goal's mode",
            Self::WrongLength => "not one value per hand joint",
            Self::Stale => "already acted on",
            Self::Envelope => "a value not finite or beyond what the joint can do in one command",
        })
    }
}

/// Why the plant could not act on an input.
#[derive(Debug, thiserror::Error)]
pub enum PlantError {
    #[error("plant refused the input: {0}")]
    Refused(Refusal),
    #[error(transparent)]
    Sim(#[from] SimError),
}

impl Plant {
    pub fn new(sim: Simulator) -> Self {
        Self {
            sim,
            place: Place {
                goal: None,
                land_at_s: None,
                learn_every: 0,
                mode: CommandKind::DeltaPosition,
                step: 0,
                frame: 0,
            },
            refused: [0; REFUSALS],
        }
    }

    /// The goal under way and its last step done.
    pub fn at(&self) -> Option<(u32, u32)> {
        self.place.goal.map(|g| (g, self.place.step))
    }

    /// What it has refused, by reason (replays aside).
    pub fn refusals(&self) -> gannet_schema::Refused {
        let r = &self.refused;
        gannet_schema::Refused {
            not_next: r[Refusal::NotNext as usize],
            wrong_kind: r[Refusal::WrongKind as usize],
            wrong_length: r[Refusal::WrongLength as usize],
            envelope: r[Refusal::Envelope as usize],
        }
    }

    /// Whether the plant would act on `input`; a refusal is counted.
    pub fn admit(&mut self, input: &Input) -> Result<(), Refusal> {
        let r = self.refusal(input);
        if let Some(r) = r {
            self.refused[r as usize] += 1;
        }
        r.map_or(Ok(()), Err)
    }

    fn refusal(&self, input: &Input) -> Option<Refusal> {
        let p = &self.place;
        match input {
            Input::Goal(g) => match p.goal {
                None => None,
                Some(cur) if g.index <= cur => Some(Refusal::Stale),
                Some(cur) if g.index != cur.saturating_add(1) => Some(Refusal::NotNext),
                Some(_) => None,
            },
            Input::Command(c) => {
                if p.goal.is_some_and(|g| c.goal < g)
                    || (Some(c.goal) == p.goal && c.step <= p.step)
                {
                    Some(Refusal::Stale)
                } else if Some(c.goal) != p.goal || c.step != p.step + 1 {
                    Some(Refusal::NotNext)
                } else if c.kind != p.mode {
                    Some(Refusal::WrongKind)
                } else if c.values.len() != self.sim.model.hand.len() {
                    Some(Refusal::WrongLength)
                } else if !self.within_envelope(c) {
                    Some(Refusal::Envelope)
                } else {
                    None
                }
            }
        }
    }

    /// Whether every value of `c` (one per hand joint, of the goal's kind) is finite and
    /// within what its joint can do in one command. (Positions are kept within the joint
    /// limits by the simulator whatever the command.)
    fn within_envelope(&self, c: &JointCommand) -> bool {
        let joints = &self.sim.model.chain.joints;
        self.sim.model.hand.iter().zip(&c.values).all(|(&h, &v)| {
            let speed = joints[h].velocity_limit;
            let max = match c.kind {
                CommandKind::DeltaPosition => speed * self.sim.settle.max_move_s,
                CommandKind::Acceleration => speed / self.sim.period_s,
            };
            v.is_finite() && v.abs() <= max
        })
    }

    /// What to save before acting on the admitted `input`.
    pub fn before(&self, input: &Input) -> PlantState {
        PlantState {
            sim: self.sim.snapshot(),
            place: self.place.clone(),
            refused: self.refused,
            input: input.clone(),
        }
    }

    /// A plant of `sim` put back where `state` was saved, and what it publishes on acting
    /// on the saved input again.
    pub fn resume(sim: Simulator, state: &PlantState) -> Result<(Self, Vec<Out>), SimError> {
        let mut p = Self::new(sim);
        p.sim.restore(&state.sim)?;
        p.place = state.place.clone();
        p.refused = state.refused;
        let out = p.act(&state.input)?;
        Ok((p, out))
    }

    /// Acts on an admitted input.
    pub fn act(&mut self, input: &Input) -> Result<Vec<Out>, SimError> {
        match input {
            Input::Goal(g) => self.start(g),
            Input::Command(c) => Ok(self.execute(c)),
        }
    }

    /// Admits and acts on a goal (as the lockstep driver does).
    pub fn on_goal(&mut self, g: &Goal) -> Result<Vec<Out>, PlantError> {
        let input = Input::Goal(g.clone());
        self.admit(&input).map_err(PlantError::Refused)?;
        Ok(self.act(&input)?)
    }

    /// Admits and executes a command (as the lockstep driver does).
    pub fn on_command(&mut self, c: &JointCommand) -> Result<Vec<Out>, Refusal> {
        self.admit(&Input::Command(c.clone()))?;
        Ok(self.execute(c))
    }

    /// Sets up a goal's scene and grabs its first, settled frame. A goal without a scene (a
    /// real robot's) starts where the arm is.
    fn start(&mut self, g: &Goal) -> Result<Vec<Out>, SimError> {
        if let Some(s) = &g.scene {
            self.sim.reset(s)?;
        }
        let f = self.sim.grab(true);
        self.place = Place {
            goal: Some(g.index),
            land_at_s: g.landing.map(|l| f.time_s + l.duration_s),
            learn_every: g.landing.map_or(0, |l| l.learn_every),
            mode: match g.landing {
                Some(_) => CommandKind::Acceleration,
                None => CommandKind::DeltaPosition,
            },
            step: 0,
            frame: 0,
        };
        let mut out = Vec::new();
        self.publish(f, true, &mut out);
        Ok(out)
    }

    /// Executes the next command of the current goal.
    fn execute(&mut self, c: &JointCommand) -> Vec<Out> {
        self.place.step = c.step;
        let mut out = Vec::new();
        match c.kind {
            CommandKind::DeltaPosition => {
                let mut frames = Vec::new();
                self.sim.execute_delta(&c.values, |f| frames.push(f));
                // The settled frame's truth tells the largest tilt the move's frames saw.
                let tilt = frames.iter().map(|f| f.tilt_rad).fold(0.0, f64::max);
                for mut f in frames {
                    let settled = f.settled;
                    if settled {
                        f.tilt_rad = tilt;
                    }
                    self.publish(f, settled, &mut out);
                }
            }
            CommandKind::Acceleration => {
                let f = self.sim.execute_acceleration(&c.values);
                self.publish(f, true, &mut out);
            }
        }
        out
    }

    /// Adds the frame to `out`, after the joint state and truth when `with_state` (the frames
    /// the controller acts on).
    fn publish(&mut self, f: Frame, with_state: bool, out: &mut Vec<Out>) {
        let p = &self.place;
        let goal = p.goal.unwrap_or(0);
        let h = Header::now(0);
        if with_state {
            out.push(Out::State(JointState {
                header: h,
                goal,
                step: p.step,
                sim_time_s: f.time_s,
                position_rad: f.joints_rad.clone(),
                velocity_rad_s: f.velocities_rad_s.clone(),
                refused: self.refusals(),
            }));
            if let Some(target) = self.sim.target() {
                out.push(Out::Truth(GroundTruth {
                    header: h,
                    goal,
                    step: p.step,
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
            step: p.step,
            frame: p.frame,
            settled: f.settled,
            sim_time_s: f.time_s,
            joints_rad: f.joints_rad,
            width: self.sim.camera.width,
            height: self.sim.camera.height,
            bits: f.bits,
            velocities_rad_s: f.velocities_rad_s,
            accelerations_rad_s2: f.accelerations_rad_s2,
            land_at_s: p.land_at_s,
            learn_every: p.learn_every,
        }));
        self.place.frame += 1;
    }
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
        assert_eq!(plant.refused, [1, 1, 1, 0, 0]);
        c.values = vec![0.0; 3];
        assert!(plant.on_command(&c).is_ok());
        // The same command again, an older goal, or a goal beyond the next.
        assert_eq!(plant.on_command(&c).unwrap_err(), Refusal::Stale);
        let mut old = goal.clone();
        old.index = 3;
        assert!(matches!(
            plant.on_goal(&old),
            Err(PlantError::Refused(Refusal::Stale))
        ));
        old.index = 6;
        assert!(matches!(
            plant.on_goal(&old),
            Err(PlantError::Refused(Refusal::NotNext))
        ));
        assert_eq!(plant.refused, [2, 1, 1, 2, 0]);
        old.index = 5;
        assert!(plant.on_goal(&old).is_ok());
        // The envelope: a NaN, a move no joint makes in one command, an acceleration that
        // would take it past its speed limit within one period.
        let mut c = JointCommand {
            header: Header::now(0),
            goal: 5,
            step: 1,
            kind: CommandKind::Acceleration,
            values: vec![f64::NAN, 0.0, 0.0],
        };
        assert_eq!(plant.on_command(&c).unwrap_err(), Refusal::Envelope);
        let h = plant.sim.model.hand[1];
        let speed = plant.sim.model.chain.joints[h].velocity_limit;
        c.values = vec![0.0, 1.01 * speed / plant.sim.period_s, 0.0];
        assert_eq!(plant.on_command(&c).unwrap_err(), Refusal::Envelope);
        assert_eq!(plant.refused[Refusal::Envelope as usize], 2);
        c.values = vec![0.0, 0.99 * speed / plant.sim.period_s, 0.0];
        assert!(plant.on_command(&c).is_ok());
    }

    /// A frame's step, index, time, joints and image.
    type Grabbed = (u32, u32, f64, Vec<f64>, Vec<u8>);

    fn frames(out: &[Out]) -> Vec<Grabbed> {
        out.iter()
            .filter_map(|o| match o {
                Out::Frame(f) => Some((
                    f.step,
                    f.frame,
                    f.sim_time_s,
                    f.joints_rad.clone(),
                    f.bits.clone(),
                )),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn a_plant_resumed_from_its_state_publishes_the_same_frames_and_goes_on_the_same() {
        let (mut a, mut goal) = plant_and_goal();
        if let Some(s) = goal.scene.as_mut() {
            // Noise, so that the generator's place must be restored too.
            s.noise_centroid_px = 0.3;
            s.noise_area_frac = 0.01;
            s.noise_seed = 42;
        }
        a.on_goal(&goal).unwrap();
        let cmd = |step, d: f64| JointCommand {
            header: Header::now(0),
            goal: 4,
            step,
            kind: CommandKind::DeltaPosition,
            values: vec![d, -d, 0.5 * d],
        };
        a.on_command(&cmd(1, 0.05)).unwrap();
        let second = Input::Command(cmd(2, -0.03));
        a.admit(&second).unwrap();
        let saved = a.before(&second);
        // Through its file format and back, as a restart reads it.
        let bytes = postcard::to_stdvec(&saved).unwrap();
        let saved: PlantState = postcard::from_bytes(&bytes).unwrap();
        let out_a = a.act(&second).unwrap();
        let (mut b, out_b) = Plant::resume(plant_and_goal().0.sim, &saved).unwrap();
        assert!(frames(&out_a).len() > 2, "a move grabs frames on the way");
        assert_eq!(frames(&out_a), frames(&out_b));
        assert_eq!(a.at(), b.at());
        let (na, nb) = (
            a.on_command(&cmd(3, 0.02)).unwrap(),
            b.on_command(&cmd(3, 0.02)).unwrap(),
        );
        assert_eq!(frames(&na), frames(&nb));
        // A move further than any joint goes in one command is refused.
        assert_eq!(b.on_command(&cmd(4, 1e3)).unwrap_err(), Refusal::Envelope);
        // Its place came back too: the step it did is stale to it.
        assert_eq!(b.on_command(&cmd(3, 0.02)).unwrap_err(), Refusal::Stale);
    }
}
