//! The controller of Setup II, pure: on every frame of a landing goal, the acceleration that
//! should bring the time-dependent constraint to zero by the next frame, from the network
//! N(r[i], 0, θ[i], θ̇[i], θ̈[i]) (the paper's section 3.2.3).
//!
//! Before a fit is possible (the first `window` frames of a goal) and before any network
//! exists, it commands small random accelerations (the paper's step 1).
//!
//! The end of the approach is flown blind: the object fills the image (or leaves it), the
//! features are cut and the fit has no data. At the last frame with a clean view the
//! controller takes the time to contact at the present rate, τc = −a0_z/a1_z, and sets the
//! joints' end point where the present motion would close the distance, θ_end = θ + θ̇·τc.
//! Every tick after, it plans anew the move that reaches θ_end at rest exactly at τd, with
//! acceleration linear in time (constant deceleration alone could not meet both the end
//! point and rest), and commands that plan's acceleration now: a = (6D − 4vT)/T², with
//! D = θ_end − θ, v = θ̇, T = τd − t.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use gannet_neural::{Land, Mlp};
use gannet_schema::{CommandKind, Goal, Header, JointCommand, Observation, Xi};

#[derive(Debug, Clone)]
pub struct LanderConfig {
    pub land: Land,
    /// Size of the random accelerations before a network exists, rad/s².
    pub explore_rad_s2: f64,
    /// Largest acceleration commanded, rad/s².
    pub max_rad_s2: f64,
    /// How much of the constraint one tick asks to close: r[i+1] = (1 − gain)·r[i]. The
    /// paper's 1 asks for r = 0 at once, which from far off the trajectory lies outside the
    /// one-tick changes the samples hold.
    pub gain: f64,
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
    /// (time, ξ) of the current goal's frames; the time of its first is t[0].
    frames: Vec<(f64, Xi)>,
    finishing: bool,
    /// The hand joints' end point of the blind end of the approach.
    end_point: Option<Vec<f64>>,
    net: Option<Mlp>,
}

impl Lander {
    pub fn new(cfg: LanderConfig) -> Self {
        Self {
            cfg,
            goal: None,
            frames: Vec::new(),
            finishing: false,
            end_point: None,
            net: None,
        }
    }

    pub fn on_goal(&mut self, g: Goal) {
        self.goal = Some(g);
        self.frames.clear();
        self.finishing = false;
        self.end_point = None;
    }

    pub fn on_network(&mut self, net: Mlp) {
        self.net = Some(net);
    }

    /// τd of the current goal, once its first frame is known.
    pub fn tau_d(&self) -> Option<f64> {
        let g = self.goal.as_ref()?;
        Some(self.frames.first()?.0 + g.landing?.duration_s)
    }

    /// The command for a frame of the current landing goal, with the phase it was made in;
    /// `None` for other goals' frames and once the goal is over.
    pub fn on_observation(&mut self, o: &Observation) -> Option<(JointCommand, Phase)> {
        let goal = self.goal.as_ref()?;
        if o.goal != goal.index || goal.landing.is_none() {
            return None;
        }
        self.frames.push((o.sim_time_s, o.xi));
        if goal.verdict(o).is_some() {
            return None;
        }
        let tau_d = self.tau_d()?;
        let land = &self.cfg.land;
        let hand_of = |v: &[f64]| -> Vec<f64> {
            land.hand
                .iter()
                .map(|&i| v.get(i).copied().unwrap_or(0.0))
                .collect()
        };
        if !self.finishing && (o.touches_border || !o.visible) {
            self.finishing = true;
            // The clean frames before this one say how far the present motion has to go.
            let clean = &self.frames[..self.frames.len() - 1];
            let tc = land.time_to_contact(clean).unwrap_or(tau_d - o.sim_time_s);
            let (q, v) = (hand_of(&o.joints_rad), hand_of(&o.velocities_rad_s));
            self.end_point = Some(q.iter().zip(&v).map(|(q, v)| q + v * tc).collect());
        }
        let (values, phase) = if self.finishing {
            let t_left = (tau_d - o.sim_time_s).max(1e-3);
            let (q, v) = (hand_of(&o.joints_rad), hand_of(&o.velocities_rad_s));
            let end = self.end_point.clone().unwrap_or_else(|| q.clone());
            let a = q
                .iter()
                .zip(&v)
                .zip(&end)
                .map(|((q, v), e)| finish_acceleration(e - q, *v, t_left))
                .collect();
            (a, Phase::Finish)
        } else {
            match (land.constraint(&self.frames, tau_d), &self.net) {
                (Some(r), Some(net)) => {
                    let next = r.map(|x| x * (1.0 - self.cfg.gain));
                    (net.eval(&land.input(&r, &next, o)), Phase::Track)
                }
                _ => {
                    let mut rng = ChaCha8Rng::seed_from_u64(
                        self.cfg.seed ^ (u64::from(o.goal) << 20) ^ u64::from(o.step) ^ 0x1a4d,
                    );
                    let e = self.cfg.explore_rad_s2;
                    (
                        (0..land.outputs())
                            .map(|_| rng.random_range(-e..=e))
                            .collect(),
                        Phase::Explore,
                    )
                }
            }
        };
        let m = self.cfg.max_rad_s2;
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

/// The acceleration now of the move that covers `distance` in `t_left` and arrives at rest,
/// with acceleration linear in time, from speed `speed`: (6D − 4vT)/T².
pub fn finish_acceleration(distance: f64, speed: f64, t_left: f64) -> f64 {
    (6.0 * distance - 4.0 * speed * t_left) / (t_left * t_left)
}

#[cfg(test)]
mod tests {
    use super::*;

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
