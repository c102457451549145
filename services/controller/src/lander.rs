//! The controller of Setup II, pure: on every frame of a landing goal, the acceleration that
//! should bring the time-dependent constraint to zero by the next frame, from the network
//! N(r[i], 0, θ[i], θ̇[i], θ̈[i]) (the paper's section 3.2.3).
//!
//! Before a fit is possible (the first `window` frames of a goal) and before any network
//! exists, it commands random accelerations (the paper's step 1), damped toward rest.
//!
//! Once the image border cuts the object, the controller sees it through vision's edge circle
//! ([`landing_view`]). The end of the approach is flown blind: the object fills the image (or
//! leaves it) and no edge shows, so the fit has no data. When the view is lost (or the last
//! `finish_ticks` begin), the controller sets the joints' end point θ_end where its views say
//! the camera stands on the object, ξ' = 0 ([`crate::blind_finish`]). Every tick after, it plans
//! anew the move that reaches θ_end at rest exactly at τd, with
//! acceleration linear in time (constant deceleration alone could not meet both the end
//! point and rest), and commands that plan's acceleration now: a = (6D − 4vT)/T², with
//! D = θ_end − θ, v = θ̇, T = τd − t.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use gannet_neural::features::landing_view;
use gannet_neural::{Land, Mlp};
use gannet_schema::{CommandKind, Goal, Header, JointCommand, Observation, Xi};

#[derive(Debug, Clone)]
pub struct LanderConfig {
    pub land: Land,
    /// Size of the random accelerations before a network exists, rad/s².
    pub explore_rad_s2: f64,
    /// While exploring, each joint's speed is also damped away over this many ticks, so the
    /// random accelerations shake the arm about where it started instead of letting it
    /// drift off (a random walk in speed).
    pub explore_hold_ticks: f64,
    /// Largest acceleration commanded, rad/s².
    pub max_rad_s2: f64,
    /// How much of the constraint one tick asks to close: r[i+1] = (1 − gain)·r[i]. The
    /// paper's 1 asks for r = 0 at once, which from far off the trajectory lies outside the
    /// one-tick changes the samples hold.
    pub gain: f64,
    /// The last ticks before τd are flown on the finish plan even while the object is in
    /// view: as τd − t → 0 the constraint loses its hold (r_z tends to 1 whatever the
    /// motion), so the network cannot bring the arm to rest there.
    pub finish_ticks: u32,
    /// Brake (stop the hand joints within a tick) instead of asking the network while the
    /// depth constraint r_z stands above 1 by more than this: r_z > 1 means the arm moves
    /// away from the object, a state the landing samples hardly hold. A young network that
    /// drove the arm away went on driving it away, up to a metre; stopping is safe without
    /// any model, and the network tries again from rest.
    pub brake_above: f64,
    /// Brake too while the depth constraint r_z stands below −this (the arm closing on the
    /// object much faster than the landing time asks; 0: not).
    pub brake_ahead: f64,
    /// The finish's end point is extrapolated from the path of the last this many frames
    /// with a view when the goal has too few views for the fit in all three features (see
    /// [`Lander::path_end`]).
    pub end_frames: usize,
    /// In the end point's fit in all three features, a view's weight falls by a factor e
    /// every this many views back: the last views, nearest the object, are where the joints
    /// are most nearly affine in ξ' and ξ'x, ξ'y are least noisy, the early ones are where
    /// the arm moved sideways most.
    pub end_memory: f64,
    pub seed: u64,
}

/// What the controller does on a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// Too few frames for a fit, or no network yet: a small random move.
    Explore,
    /// On the network.
    Track,
    /// The object fills the image: finish the deceleration.
    Finish,
}

#[derive(Debug)]
pub struct Lander {
    pub cfg: LanderConfig,
    goal: Option<Goal>,
    /// The time of the current goal's first frame, t[0].
    t0: Option<f64>,
    /// (time, ξ) of the current goal's frames with a view.
    pub(crate) frames: Vec<(f64, Xi)>,
    finishing: bool,
    /// The constraint at the newest frame, for the trace.
    last_r: Option<[f64; 3]>,
    /// The hand joints' end point of the blind end of the approach.
    pub(crate) end_point: Option<Vec<f64>>,
    /// The hand joints at each of `frames`.
    pub(crate) joints: Vec<Vec<f64>>,
    net: Option<Mlp>,
}

impl Lander {
    pub fn new(cfg: LanderConfig) -> Self {
        Self {
            cfg,
            goal: None,
            t0: None,
            frames: Vec::new(),
            finishing: false,
            last_r: None,
            end_point: None,
            joints: Vec::new(),
            net: None,
        }
    }

    pub fn on_goal(&mut self, g: Goal) {
        self.goal = Some(g);
        self.t0 = None;
        self.frames.clear();
        self.finishing = false;
        self.end_point = None;
        self.joints.clear();
    }

    /// Sets the network (or none: explore) the next frames are flown on.
    pub fn set_network(&mut self, net: Option<Mlp>) {
        self.net = net;
    }

    /// The index of the goal being flown.
    pub fn goal_index(&self) -> Option<u32> {
        self.goal.as_ref().map(|g| g.index)
    }

    /// τd of the current goal, once its first frame is known.
    pub fn tau_d(&self) -> Option<f64> {
        let g = self.goal.as_ref()?;
        Some(self.t0? + g.landing?.duration_s)
    }

    /// The command for a frame of the current landing goal, with the phase it was made in;
    /// `None` for other goals' frames and once the goal is over.
    pub fn on_observation(&mut self, o: &Observation) -> Option<(JointCommand, Phase)> {
        let goal = self.goal.as_ref()?;
        if o.goal != goal.index || goal.landing.is_none() {
            return None;
        }
        self.t0.get_or_insert(o.sim_time_s);
        let land = &self.cfg.land;
        let hand_of = |v: &[f64]| -> Vec<f64> {
            land.hand
                .iter()
                .map(|&i| v.get(i).copied().unwrap_or(0.0))
                .collect()
        };
        let view = landing_view(o);
        if let Some(xi) = view {
            self.frames.push((o.sim_time_s, xi));
            self.joints.push(hand_of(&o.joints_rad));
        }
        if goal.verdict(o).is_some() {
            return None;
        }
        let tau_d = self.tau_d()?;
        let tick = goal.landing.map_or(0.0, |l| l.duration_s) / f64::from(goal.max_steps.max(1));
        let closing = tau_d - o.sim_time_s <= (f64::from(self.cfg.finish_ticks) + 0.5) * tick;
        if !self.finishing && (view.is_none() || closing) {
            self.finishing = true;
            self.end_point = self.path_end().or_else(|| {
                let (q, v) = (hand_of(&o.joints_rad), hand_of(&o.velocities_rad_s));
                // Too few views for the path (or a path too short to read). An object that
                // filled the view, over the image centre, is being landed on: aim where the
                // present motion meets it. One that left the view by its side is
                // being missed, and the present motion is the mistake (a young network's
                // went up to a metre off): hold where the view went.
                let over_centre = self.frames.last().is_some_and(|(_, xi)| {
                    xi.x_px * xi.x_px + xi.y_px * xi.y_px < xi.area_px / std::f64::consts::PI
                });
                if !over_centre {
                    return Some(q);
                }
                let tc = land
                    .time_to_contact(&self.frames)
                    .unwrap_or(tau_d - o.sim_time_s);
                Some(q.iter().zip(&v).map(|(q, v)| q + v * tc).collect())
            });
        }
        let (values, phase) = if self.finishing {
            (self.blind_finish(o, tau_d), Phase::Finish)
        } else {
            self.track(o, tau_d, tick)
        };
        let m = self.cfg.max_rad_s2;
        tracing::trace!(
            goal = o.goal,
            step = o.step,
            ?phase,
            r = ?self.last_r,
            xi = ?view.map(|v| [v.x_px, v.y_px, v.area_px]),
            command = ?values,
            "landing tick"
        );
        Some((
            JointCommand {
                header: Header::now(0),
                goal: o.goal,
                step: o.step + 1,
                kind: CommandKind::Acceleration,
                values: values.into_iter().map(|a| a.clamp(-m, m)).collect(),
            },
            phase,
        ))
    }
}

impl Lander {
    /// The hand joints of `v` (all joints).
    pub(crate) fn hand_of(&self, v: &[f64]) -> Vec<f64> {
        self.cfg
            .land
            .hand
            .iter()
            .map(|&i| v.get(i).copied().unwrap_or(0.0))
            .collect()
    }

    /// Tracking the time-to-contact constraint: the network's acceleration toward closing
    /// it by `gain` this tick; a brake while the arm moves away from the object, or closes on it
    /// much faster than τd asks ([`LanderConfig::brake_ahead`]); random
    /// accelerations, damped toward rest, before a network or a fit exists.
    fn track(&mut self, o: &Observation, tau_d: f64, tick: f64) -> (Vec<f64>, Phase) {
        let land = &self.cfg.land;
        self.last_r = land.constraint(&self.frames, tau_d);
        match (self.last_r, &self.net) {
            (Some(r), Some(_))
                if r[2] > 1.0 + self.cfg.brake_above
                    || (self.cfg.brake_ahead > 0.0 && r[2] < -self.cfg.brake_ahead) =>
            {
                let v = self.hand_of(&o.velocities_rad_s);
                (v.iter().map(|v| -v / tick).collect(), Phase::Track)
            }
            (Some(r), Some(net)) => {
                let next = r.map(|x| x * (1.0 - self.cfg.gain));
                (
                    net.eval(&land.input(&r, &next, tau_d - o.sim_time_s, o)),
                    Phase::Track,
                )
            }
            _ => {
                let mut rng = ChaCha8Rng::seed_from_u64(
                    self.cfg.seed ^ (u64::from(o.goal) << 20) ^ u64::from(o.step) ^ 0x1a4d,
                );
                let e = self.cfg.explore_rad_s2;
                let hold = self.cfg.explore_hold_ticks * tick;
                let v = self.hand_of(&o.velocities_rad_s);
                (
                    v.iter()
                        .map(|v| rng.random_range(-e..=e) - v / hold)
                        .collect(),
                    Phase::Explore,
                )
            }
        }
    }
}

/// A one-joint lander's configuration for tests.
#[cfg(test)]
pub(crate) fn test_config(finish_ticks: u32) -> LanderConfig {
    LanderConfig {
        land: Land {
            hand: vec![0],
            context: vec![],
            n: 2,
            window: 3,
            order: 2,
        },
        explore_rad_s2: 0.1,
        explore_hold_ticks: 5.0,
        max_rad_s2: 3.0,
        gain: 1.0,
        brake_above: 0.6,
        brake_ahead: 0.0,
        finish_ticks,
        end_frames: 10,
        end_memory: 5.0,
        seed: 1,
    }
}

/// A landing goal for tests: `ticks` ticks of 40 ms, a disc 2 cm in radius.
#[cfg(test)]
pub(crate) fn test_goal(index: u32, ticks: u32) -> Goal {
    let scene = gannet_schema::Scene {
        start_joints_rad: vec![0.0],
        target: gannet_schema::Disc {
            centre_in_world_m: [0.5, 0.0, 0.0],
            radius_m: 0.02,
        },
        camera_rotation_rad: 0.0,
        noise_centroid_px: 0.0,
        noise_area_frac: 0.0,
        noise_seed: 0,
    };
    let landing = gannet_schema::Landing {
        duration_s: 0.04 * f64::from(ticks),
        learn_every: 0,
    };
    Goal::landing(index, ticks, landing, scene)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::blind_finish::finish_acceleration;
    use gannet_neural::features::scale_free;
    use gannet_neural::fits::extrapolate;
    use gannet_schema::Xi;

    fn lander(finish_ticks: u32) -> Lander {
        let mut l = Lander::new(test_config(finish_ticks));
        // Ten 40 ms ticks.
        l.on_goal(test_goal(0, 10));
        l
    }

    fn obs(step: u32, visible: bool, touches_border: bool, edge: Option<Xi>) -> Observation {
        Observation {
            header: Header::now(0),
            goal: 0,
            step,
            frame: step,
            settled: false,
            sim_time_s: 0.04 * f64::from(step),
            joints_rad: vec![0.1 * f64::from(step)],
            visible,
            touches_border,
            xi: Xi {
                x_px: 3.0,
                y_px: -2.0,
                area_px: 1000.0 + 100.0 * f64::from(step),
            },
            velocities_rad_s: vec![0.1],
            accelerations_rad_s2: vec![0.0],
            edge,
            land_at_s: None,
            learn_every: 0,
        }
    }

    #[test]
    fn the_end_point_is_where_the_joints_path_reaches_the_object() {
        // Depth feature ξ'z = 1/√A falling from 0.05 to 0.032; the joint a quadratic in it.
        let q = |z: f64| 0.4 - 3.0 * z + 20.0 * z * z;
        // Eight views, ξ'z falling by `dz` a tick, the joint at q(ξ'z).
        let fly = |dz: f64| {
            let mut l = lander(0);
            for s in 0..8 {
                let z = 0.05 - dz * f64::from(s);
                let mut o = obs(s, true, false, None);
                o.xi.area_px = 1.0 / (z * z);
                o.joints_rad = vec![q(z)];
                l.on_observation(&o).unwrap();
            }
            l
        };
        let end = fly(0.0025).path_end().unwrap();
        assert!((end[0] - q(0.0)).abs() < 1e-9, "{end:?}");
        // The straight line at the present rate would miss by the curvature: 20·0.032² rad.
        assert!((q(0.032) - 0.032 * (-3.0 + 40.0 * 0.032) - q(0.0)).abs() > 0.01);

        // An arm that barely moved (ξ'z within 1 %): the path says nothing about the end.
        assert_eq!(fly(0.00005).path_end(), None);
    }

    #[test]
    fn a_view_lost_with_no_path_to_read_holds_if_the_object_left_by_the_side() {
        // Three views at almost the same depth (the path says nothing about the end), the
        // joint sweeping fast; then the object leaves the view.
        let fly = |x_px: f64| {
            let mut l = lander(0);
            for s in 0..3 {
                let mut o = obs(s, true, false, None);
                o.xi.x_px = x_px;
                o.xi.area_px = 1000.0 + 0.1 * f64::from(s);
                o.velocities_rad_s = vec![2.0];
                l.on_observation(&o).unwrap();
            }
            let mut lost = obs(3, false, false, None);
            lost.velocities_rad_s = vec![2.0];
            let (c, phase) = l.on_observation(&lost).unwrap();
            assert_eq!(phase, Phase::Finish);
            (l.end_point.unwrap()[0], c.values[0], lost.joints_rad[0])
        };
        // Last seen near the border, 120 px out, a blob 18 px in radius: the object left by
        // the side. The end point is the joint where the view went, not 2 rad/s on, so the
        // finish turns the arm back.
        let (end, a, here) = fly(120.0);
        assert_eq!(end, here);
        assert!(a < 0.0, "{a}");
        // Last seen over the image centre: the object filled the view, and the finish aims
        // where the present motion meets it.
        let (end, _, here) = fly(3.0);
        assert!(end > here + 0.01, "{end} {here}");
    }

    #[test]
    fn with_views_enough_the_end_point_also_takes_out_the_sideways_miss() {
        // Twenty views of an approach whose centroid drifts across the image; the joint
        // depends on the sideways feature ξ'x too, as a hand joint does.
        let q = |[x, _, z]: [f64; 3]| 0.4 + 0.5 * x - 3.0 * z + 20.0 * z * z;
        let mut l = lander(0);
        let mut seen = Vec::new();
        for s in 0..20 {
            let z = 0.05 - 0.002 * f64::from(s);
            let mut o = obs(s, true, false, None);
            o.xi.area_px = 1.0 / (z * z);
            // ξ'x = x_px·ξ'z: drifting down and shaken sideways, not in proportion to ξ'z.
            o.xi.x_px = (0.2 - 0.007 * f64::from(s) + 0.01 * f64::from(s).sin()) / z;
            let f = scale_free(&o.xi).unwrap();
            o.joints_rad = vec![q(f)];
            seen.push(f);
            let _ = l.on_observation(&o);
        }
        let end = l.path_end().unwrap();
        assert!((end[0] - 0.4).abs() < 1e-9, "{end:?}");
        // The last ten views' path in depth alone would end beside the object.
        let z: Vec<f64> = seen[10..].iter().map(|f| f[2]).collect();
        let j: Vec<f64> = seen[10..].iter().map(|&f| q(f)).collect();
        let along = extrapolate(&z, &j, 2, 0.0).unwrap();
        assert!((along - 0.4).abs() > 0.005, "{along}");
    }

    #[test]
    fn the_last_ticks_are_flown_on_the_plan_even_in_view() {
        let mut l = lander(3);
        let phases: Vec<Phase> = (0..10)
            .map(|s| l.on_observation(&obs(s, true, false, None)).unwrap().1)
            .collect();
        // τd − t ≤ 3.5 ticks from step 7 on: the commands of steps 7, 8, 9 make the last 3.
        assert!(
            phases[..7].iter().all(|&p| p == Phase::Explore),
            "{phases:?}"
        );
        assert!(
            phases[7..].iter().all(|&p| p == Phase::Finish),
            "{phases:?}"
        );
        assert!(l.on_observation(&obs(10, true, false, None)).is_none());
    }

    #[test]
    fn a_cut_disc_is_followed_through_its_edge_circle_until_no_edge_shows() {
        let mut l = lander(0);
        let edge = Some(Xi {
            x_px: 3.0,
            y_px: -2.0,
            area_px: 5000.0,
        });
        let seen = [
            (true, false, None),
            (true, false, None),
            (true, true, edge),
            (true, true, edge),
            (true, true, None),
            (true, false, None),
        ];
        let phases: Vec<Phase> = seen
            .iter()
            .enumerate()
            .map(|(s, &(v, b, e))| l.on_observation(&obs(s as u32, v, b, e)).unwrap().1)
            .collect();
        // The edge circle keeps the view; once the border cuts it without one, the finish
        // begins and stays, even when the disc shows whole again.
        assert_eq!(
            phases,
            [
                Phase::Explore,
                Phase::Explore,
                Phase::Explore,
                Phase::Explore,
                Phase::Finish,
                Phase::Finish
            ]
        );
        assert_eq!(l.frames.len(), 5, "the frame without a view is not fitted");
    }

    #[test]
    fn an_arm_moving_away_is_braked_not_flown_on_the_network() {
        let mut l = lander(0);
        let land = l.cfg.land.clone();
        l.set_network(Some(
            Mlp::new(&[land.inputs(), 4, land.outputs()], 3).unwrap(),
        ));
        let mut seen = Vec::new();
        for s in 0..4 {
            // The disc shrinks by 30 % a tick: r_z ≈ 1.7 from the first fit on.
            let mut o = obs(s, true, false, None);
            o.xi.area_px = 1000.0 * 0.7_f64.powi(s as i32);
            seen.push(l.on_observation(&o).unwrap());
        }
        let r = l.last_r.unwrap();
        assert!(r[2] > 1.6, "{r:?}");
        for (c, phase) in &seen[2..] {
            assert_eq!(*phase, Phase::Track);
            // θ̇ = 0.1 rad/s stopped within a 40 ms tick.
            assert!((c.values[0] + 2.5).abs() < 1e-9, "{:?}", c.values);
        }
        // Approaching (the disc growing), the network is asked.
        let mut l = lander(0);
        l.set_network(Some(
            Mlp::new(&[land.inputs(), 4, land.outputs()], 3).unwrap(),
        ));
        for s in 0..4 {
            let (c, _) = l.on_observation(&obs(s, true, false, None)).unwrap();
            assert!(s < 2 || (c.values[0] + 2.5).abs() > 1e-6, "{:?}", c.values);
        }
    }

    #[test]
    fn an_arm_closing_much_too_fast_is_braked_when_told_to() {
        let land = test_config(0).land;
        let net = Mlp::new(&[land.inputs(), 4, land.outputs()], 3).unwrap();
        // Closing at a steady speed that meets the disc at tick 4.2, where τd is at tick 10:
        // at tick 3, r_z = 1 − (τd − t)/(n · time to contact) = 1 − 7/(2 · 1.2) ≈ −2.
        let fly = |brake_ahead: f64| {
            let mut l = lander(0);
            l.cfg.brake_ahead = brake_ahead;
            l.set_network(Some(net.clone()));
            let mut last = None;
            for s in 0..4 {
                let mut o = obs(s, true, false, None);
                let depth = 1.0 - 0.24 * f64::from(s);
                o.xi.area_px = 1000.0 / (depth * depth);
                last = l.on_observation(&o);
            }
            (l.last_r.unwrap(), last.unwrap())
        };
        let (r, (c, phase)) = fly(1.5);
        assert!(r[2] < -1.5, "{r:?}");
        assert_eq!(phase, Phase::Track);
        // θ̇ = 0.1 rad/s stopped within a 40 ms tick.
        assert!((c.values[0] + 2.5).abs() < 1e-9, "{:?}", c.values);
        // Without the brake ahead (0), or with one beyond what r_z reads, the network flies.
        for b in [0.0, -r[2] + 0.5] {
            let (_, (c, phase)) = fly(b);
            assert_eq!(phase, Phase::Track);
            assert!((c.values[0] + 2.5).abs() > 1e-6, "{b}: {:?}", c.values);
        }
    }

    #[test]
    fn the_blind_finish_arrives_at_rest_on_its_end_point() {
        // Replanned every 40 ms tick, each acceleration held over its tick.
        let (tick, ticks) = (0.04, 25);
        let (mut q, mut v) = (0.0_f64, 0.3_f64);
        let end = 0.2;
        for k in 0..ticks {
            let t_left = tick * f64::from(ticks - k);
            let a = finish_acceleration(end - q, v, t_left);
            q += v * tick + a * tick * tick / 2.0;
            v += a * tick;
        }
        assert!(
            (q - end).abs() < 1e-3 * end,
            "position {q}, end point {end}"
        );
        assert!(v.abs() < 0.02 * 0.3, "speed {v} at τd");
    }
}
