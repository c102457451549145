//! The robot check: what an arm and its profile give before a run learns on them. It draws
//! goals as a run would, counts the tries turned down by cause, and plays the move from each
//! sampled start to its grasp point in the simulator to measure how fast the wrist must turn
//! to hold the camera's axis down against what the URDF allows, and how far the camera tilts.

use std::fmt::Write as _;

use gannet_sim::{Profile, RobotModel, Simulator};

use crate::scene::{GoalMaker, GoalSpec, Rejection, Rejections};

/// One joint of the chain and what the profile makes of it.
#[derive(Debug, Clone)]
pub struct JointRow {
    pub name: String,
    /// "hand 1", "hand 2 + context", "wrist", or "held at 0".
    pub role: String,
    pub lower: f64,
    pub upper: f64,
    pub velocity: f64,
}

/// What [`check_robot`] found.
#[derive(Debug, Clone)]
pub struct RobotCheck {
    pub robot: String,
    pub camera_link: String,
    pub joints: Vec<JointRow>,
    /// Tries at a goal's scene, and how many gave one.
    pub tries: u32,
    pub accepted: u32,
    pub rejected: Rejections,
    /// Camera heights above the table at the accepted starts, min and max.
    pub heights_m: Option<(f64, f64)>,
    /// Distances from the camera's start to the grasp point, min and max.
    pub grasp_m: Option<(f64, f64)>,
    /// The hand joints at the accepted starts, min and max of each (profile order).
    pub hand_span_rad: Vec<(f64, f64)>,
    /// Moves played from a start to its grasp point.
    pub moves: u32,
    /// The largest wrist speed those moves ask for at the hand's own pace, over the joint's
    /// velocity limit, and the joint; 0 when no move was played.
    pub wrist_demand: f64,
    pub wrist_joint: Option<String>,
    /// The wrist joint's velocity limit, rad/s.
    pub wrist_limit: f64,
    /// The largest angle between the optical axis and straight down in the frames of those
    /// moves, degrees: as the plant plays them (slowed for the wrist where it must), and
    /// were they not slowed.
    pub max_tilt_deg: f64,
    pub unpaced_tilt_deg: f64,
    /// The longest of those moves as the plant plays them, seconds, and the most one of them
    /// took longer than it would unslowed (1: none was slowed).
    pub longest_move_s: f64,
    pub slowdown: f64,
}

impl RobotCheck {
    /// The share of tries that gave a goal.
    pub fn acceptance(&self) -> f64 {
        f64::from(self.accepted) / f64::from(self.tries.max(1))
    }

    /// The wrist's margin: what it allows over what the moves asked (below 1: it cannot
    /// follow at the hand's speed, and moves are slowed to let it).
    pub fn wrist_margin(&self) -> Option<f64> {
        (self.moves > 0 && self.wrist_demand > 0.0).then(|| 1.0 / self.wrist_demand)
    }

    /// What is off, each with what to change; empty when nothing is.
    pub fn findings(&self, profile: &Profile) -> Vec<String> {
        let mut out = Vec::new();
        if self.accepted == 0 {
            out.push(format!(
                "no goal can start: {}",
                self.rejected.explain(self.tries, profile)
            ));
        } else if self.acceptance() < LOW_ACCEPTANCE {
            if let Some(r) = self.rejected.most() {
                out.push(format!(
                    "only {:.1} % of tries give a goal (goals take longer to draw); most \
                     often {}",
                    100.0 * self.acceptance(),
                    r.advice(profile)
                ));
            }
        }
        if let (Some(m), Some(j)) = (self.wrist_margin(), &self.wrist_joint) {
            if self.wrist_demand > gannet_sim::simulator::PACE_ABOVE {
                out.push(format!(
                    "the wrist cannot follow the hand's fastest moves: {j} must turn at up to \
                     {:.2} rad/s to hold the camera down, its URDF limit is {:.2} rad/s \
                     (margin {m:.2}); the plant slows those moves to let it follow (by up \
                     to {:.0} %; unslowed, the camera would tilt by {:.2}°). To move gentler \
                     from the start, lower [gains] natural_freq_rad_s (now {})",
                    self.wrist_demand * self.wrist_limit,
                    self.wrist_limit,
                    100.0 * (self.slowdown - 1.0),
                    self.unpaced_tilt_deg,
                    profile.gains.natural_freq_rad_s
                ));
            }
        }
        if self.max_tilt_deg > MAX_TILT_DEG {
            out.push(format!(
                "the camera tilts by up to {:.2}° during moves: the wrist joints {:?} do not \
                 hold its axis down (a wrist joint at its limit, or one that cannot turn the \
                 axis)",
                self.max_tilt_deg, profile.wrist_joints
            ));
        }
        out
    }

    /// The findings in a few words each, for one line of warning; `None` when nothing is off.
    pub fn brief(&self) -> Option<String> {
        let mut out = Vec::new();
        if self.accepted == 0 {
            out.push("no goal can start".to_string());
        } else if self.acceptance() < LOW_ACCEPTANCE {
            out.push(format!(
                "only {:.1} % of start poses accepted (most turned down: {})",
                100.0 * self.acceptance(),
                self.rejected.most().map_or("?", |r| r.name())
            ));
        }
        if let (Some(m), Some(j)) = (self.wrist_margin(), &self.wrist_joint) {
            if self.wrist_demand > gannet_sim::simulator::PACE_ABOVE {
                out.push(format!(
                    "wrist margin {m:.2} ({j}): moves slowed to keep the camera down"
                ));
            }
        }
        if self.max_tilt_deg > MAX_TILT_DEG {
            out.push(format!(
                "the camera tilts up to {:.2}° during moves",
                self.max_tilt_deg
            ));
        }
        (!out.is_empty()).then(|| out.join("; "))
    }

    /// The report as a short table.
    pub fn table(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "robot {:?}: {} moving joints from the root to {:?}",
            self.robot,
            self.joints.len(),
            self.camera_link
        );
        let _ = writeln!(
            s,
            "  {:<16} {:<18} {:>9} {:>9} {:>10}",
            "joint", "role", "lower", "upper", "rad/s"
        );
        for j in &self.joints {
            let _ = writeln!(
                s,
                "  {:<16} {:<18} {:>9.3} {:>9.3} {:>10.3}",
                j.name, j.role, j.lower, j.upper, j.velocity
            );
        }
        let _ = writeln!(
            s,
            "start poses: {} of {} tries give a goal ({:.1} %)",
            self.accepted,
            self.tries,
            100.0 * self.acceptance()
        );
        for r in Rejection::ALL {
            let n = self.rejected.count(r);
            if n > 0 {
                let _ = writeln!(s, "  turned down: {n:>6}  {}", r.name());
            }
        }
        if let (Some((h0, h1)), Some((g0, g1))) = (self.heights_m, self.grasp_m) {
            let _ = writeln!(
                s,
                "camera height at the start: {h0:.3}–{h1:.3} m above the table; start to \
                 grasp point: {g0:.3}–{g1:.3} m"
            );
            let span = |f: fn(&(f64, f64)) -> f64| {
                let v: Vec<String> = self
                    .hand_span_rad
                    .iter()
                    .map(|s| format!("{:.2}", f(s)))
                    .collect();
                v.join(", ")
            };
            let _ = writeln!(
                s,
                "hand joints at the accepted starts: [{}] to [{}] (a box for [start])",
                span(|s| s.0),
                span(|s| s.1)
            );
        }
        match (self.wrist_margin(), &self.wrist_joint) {
            (Some(m), Some(j)) => {
                let _ = writeln!(
                    s,
                    "wrist over {} moves start → grasp: {j} asked for up to {:.2} rad/s of \
                     {:.2} (margin {m:.2}); camera tilt up to {:.3}°; longest move {:.2} s",
                    self.moves,
                    self.wrist_demand * self.wrist_limit,
                    self.wrist_limit,
                    self.max_tilt_deg,
                    self.longest_move_s
                );
            }
            _ => {
                let _ = writeln!(s, "wrist: no move played");
            }
        }
        s
    }
}

/// Below this share of tries giving a goal, the check says so.
pub const LOW_ACCEPTANCE: f64 = 0.25;
/// Above this camera tilt during moves, the check says so.
pub const MAX_TILT_DEG: f64 = 0.5;

/// Draws `tries` goals' scenes for `model` and `profile` as a run of `spec` would (seeded by
/// `seed`, apart from any run's own draws), and plays the move from each of the first `moves`
/// accepted starts to its grasp point.
pub fn check_robot(
    model: &RobotModel,
    profile: &Profile,
    spec: &GoalSpec,
    (tries, moves): (u32, u32),
    seed: u64,
) -> RobotCheck {
    let chain = &model.chain;
    let joints = chain
        .joints
        .iter()
        .enumerate()
        .map(|(i, j)| JointRow {
            name: j.name.clone(),
            role: role(model, i),
            lower: j.lower,
            upper: j.upper,
            velocity: j.velocity_limit,
        })
        .collect();
    let mut maker = GoalMaker::new(model.clone(), profile.clone(), spec.clone(), seed);
    let mut sim = Simulator::new(model.clone(), profile);
    let mut rejected = Rejections::default();
    let (mut accepted, mut played) = (0u32, 0u32);
    let (mut heights, mut grasp) = (None::<(f64, f64)>, None::<(f64, f64)>);
    let widen = |r: &mut Option<(f64, f64)>, v: f64| {
        *r = Some(r.map_or((v, v), |(a, b)| (a.min(v), b.max(v))));
    };
    let mut hand_span: Vec<Option<(f64, f64)>> = vec![None; model.hand.len()];
    let mut demand = gannet_sim::WristDemand::default();
    // (tilt, longest move) as played, and unpaced; the largest slowdown of a move.
    let mut paced = [(0.0f64, 0.0f64); 2];
    let mut slowdown = 1.0f64;
    for _ in 0..tries {
        let d = match maker.draw(0.0) {
            Ok(d) => d,
            Err(r) => {
                rejected.add(r);
                continue;
            }
        };
        accepted += 1;
        for (span, &h) in hand_span.iter_mut().zip(&model.hand) {
            widen(span, d.scene.start_joints_rad[h]);
        }
        widen(&mut heights, d.height_m);
        widen(&mut grasp, d.grasp_distance_m);
        if played >= moves || sim.reset(&d.scene).is_err() {
            continue;
        }
        played += 1;
        let start = &d.scene.start_joints_rad;
        let delta: Vec<f64> = model
            .hand
            .iter()
            .map(|&h| d.grasp_joints_rad[h] - start[h])
            .collect();
        let mut took = [0.0f64; 2];
        for (i, pace) in [true, false].into_iter().enumerate() {
            if sim.reset(&d.scene).is_err() {
                break;
            }
            sim.pace_wrist = pace;
            let (t0, mut tilt) = (sim.time_s(), 0.0f64);
            sim.take_wrist_demand();
            sim.execute_delta(&delta, |f| tilt = tilt.max(f.tilt_rad));
            let (t, l) = &mut paced[i];
            *t = t.max(tilt);
            took[i] = sim.time_s() - t0;
            *l = l.max(took[i]);
            let w = sim.take_wrist_demand();
            if !pace && w.ratio > demand.ratio {
                demand = w;
            }
        }
        if took[1] > 0.0 {
            slowdown = slowdown.max(took[0] / took[1]);
        }
    }
    let asked = (played > 0 && demand.ratio > 0.0).then(|| &chain.joints[demand.joint]);
    RobotCheck {
        robot: chain.robot_name.clone(),
        camera_link: profile.camera_link.clone(),
        joints,
        tries,
        accepted,
        rejected,
        heights_m: heights,
        grasp_m: grasp,
        hand_span_rad: hand_span.into_iter().flatten().collect(),
        moves: played,
        wrist_demand: demand.ratio,
        wrist_joint: asked.map(|j| j.name.clone()),
        wrist_limit: asked.map_or(0.0, |j| j.velocity_limit),
        max_tilt_deg: paced[0].0.to_degrees(),
        unpaced_tilt_deg: paced[1].0.to_degrees(),
        longest_move_s: paced[0].1,
        slowdown,
    }
}

/// What the profile makes of joint `i`.
fn role(model: &RobotModel, i: usize) -> String {
    let context = model.context.contains(&i);
    match model.hand.iter().position(|&h| h == i) {
        Some(k) if context => format!("hand {} + context", k + 1),
        Some(k) => format!("hand {}", k + 1),
        None if context => "context".into(),
        None if model.wrist.contains(&i) => "wrist".into(),
        None => "held at 0".into(),
    }
}
