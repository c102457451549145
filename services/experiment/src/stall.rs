//! When the loop stops: what the experiment saw last of each stream, and from it who the loop
//! waits on. The loop is a ring (goal → plant → frame → vision → observation → controller →
//! command → plant), so the last message seen on each key says where it stopped: a command
//! newer than the last settled frame waits on the plant, a truth without its observation on
//! vision, a settled observation without the next command on the controller (or on the
//! learner's weights it waits for). A service whose liveliness token is gone is named first.

use std::collections::BTreeSet;

use gannet_schema::{GroundTruth, JointCommand, Keys, Observation, SERVICES};

/// The last messages of the goal under way, and which services are alive.
#[derive(Debug, Default)]
pub struct Watch {
    /// The last observation the controller acts on: (goal, step) of a settled one.
    settled: Option<(u32, u32)>,
    /// The last truth: (goal, step).
    truth: Option<(u32, u32)>,
    /// The last command: (goal, step).
    command: Option<(u32, u32)>,
    /// The observations came in stream mode (each acted on, on `vision/observation`).
    stream: bool,
    alive: BTreeSet<String>,
}

impl Watch {
    pub fn on_observation(&mut self, o: &Observation) {
        // Stream mode's frames are all acted on, and none is settled.
        self.stream = o.land_at_s.is_some();
        let acted_on = o.settled || self.stream;
        if acted_on {
            self.settled = self.settled.max(Some((o.goal, o.step)));
        }
    }
    pub fn on_truth(&mut self, t: &GroundTruth) {
        self.truth = self.truth.max(Some((t.goal, t.step)));
    }
    pub fn on_command(&mut self, c: &JointCommand) {
        self.command = self.command.max(Some((c.goal, c.step)));
    }
    /// A service's liveliness token came (`true`) or went.
    pub fn on_alive(&mut self, service: &str, alive: bool) {
        if alive {
            self.alive.insert(service.to_string());
        } else {
            self.alive.remove(service);
        }
    }

    /// Who the loop waits on, with the key and the goal and step, while goal `goal` is under
    /// way.
    pub fn waiting_on(&self, keys: &Keys, goal: u32) -> String {
        let gone: Vec<&str> = SERVICES
            .iter()
            .filter(|s| **s != "experiment" && !self.alive.contains(**s))
            .copied()
            .collect();
        if !gone.is_empty() {
            return format!(
                "{} not alive (no liveliness token on {}); goal {goal} is under way",
                gone.join(", "),
                keys.alive(gone[0]),
            );
        }
        let of = |at: Option<(u32, u32)>| at.filter(|(g, _)| *g == goal).map(|(_, s)| s);
        let (settled, truth, command) = (of(self.settled), of(self.truth), of(self.command));
        match (settled, truth, command) {
            (_, _, Some(c)) if settled.is_none_or(|s| c > s) && truth.is_none_or(|t| c > t) => {
                format!(
                    "waiting on the plant ({}) for the frames of goal {goal} step {c}, \
                     commanded",
                    keys.frame()
                )
            }
            (s, Some(t), _) if s.is_none_or(|s| t > s) => format!(
                "waiting on vision ({}) for the observation of goal {goal} step {t}, whose \
                 truth came",
                keys.acted_on(self.stream)
            ),
            (Some(s), _, _) => format!(
                "waiting on the controller ({}) for the command of goal {goal} step {} after \
                 its observation of step {s} (the controller may wait for the learner's \
                 weights on {})",
                keys.command(),
                s + 1,
                keys.weights()
            ),
            (None, None, None) => format!(
                "waiting on the plant ({}) for the first frame of goal {goal}",
                keys.frame()
            ),
            _ => format!("no progress in goal {goal}"),
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use gannet_schema::{CommandKind, Header, Xi};

    /// A settled observation of `goal`'s step `step`, the object in view (the experiment's
    /// tests share it).
    pub(crate) fn obs(goal: u32, step: u32) -> Observation {
        Observation {
            header: Header::now(0),
            goal,
            step,
            frame: step * 10,
            settled: true,
            sim_time_s: 0.0,
            joints_rad: vec![],
            visible: true,
            touches_border: false,
            xi: Xi {
                x_px: 0.0,
                y_px: 0.0,
                area_px: 1.0,
            },
            velocities_rad_s: vec![],
            accelerations_rad_s2: vec![],
            edge: None,
            land_at_s: None,
            learn_every: 0,
        }
    }

    fn truth(goal: u32, step: u32) -> GroundTruth {
        GroundTruth {
            header: Header::now(0),
            goal,
            step,
            sim_time_s: 0.0,
            hand_in_world_m: [0.0; 3],
            target: gannet_schema::Disc {
                centre_in_world_m: [0.0; 3],
                radius_m: 0.02,
            },
            camera_tilt_rad: 0.0,
        }
    }

    fn cmd(goal: u32, step: u32) -> JointCommand {
        JointCommand {
            header: Header::now(0),
            goal,
            step,
            kind: CommandKind::DeltaPosition,
            values: vec![],
        }
    }

    #[test]
    fn names_who_the_loop_waits_on_from_the_last_message_of_each_key() {
        let keys = Keys::new("oscar6").unwrap();
        let mut w = Watch::default();
        for s in SERVICES {
            w.on_alive(s, true);
        }
        assert!(w.waiting_on(&keys, 3).contains("plant/frame"));
        w.on_truth(&truth(3, 0));
        let v = w.waiting_on(&keys, 3);
        assert!(v.contains("vision") && v.contains("goal 3 step 0"), "{v}");
        w.on_observation(&obs(3, 0));
        let v = w.waiting_on(&keys, 3);
        assert!(
            v.contains("controller/command") && v.contains("step 1"),
            "{v}"
        );
        assert!(v.contains("learner/weights"), "{v}");
        w.on_command(&cmd(3, 1));
        let v = w.waiting_on(&keys, 3);
        assert!(v.contains("plant/frame") && v.contains("step 1"), "{v}");
        // Last goal's messages say nothing of this one.
        let v = w.waiting_on(&keys, 4);
        assert!(v.contains("first frame of goal 4"), "{v}");
        // A service gone is named first, with its token's key.
        w.on_alive("controller", false);
        let v = w.waiting_on(&keys, 3);
        assert!(
            v.contains("controller not alive") && v.contains("alive/controller"),
            "{v}"
        );
    }
}
