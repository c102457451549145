//! The controller of Setup II, pure: on every frame of a landing goal, the acceleration that
//! should bring the time-dependent constraint to zero by the next frame, from the network
//! N(r[i], 0, θ[i], θ̇[i], θ̈[i]) (the paper's section 3.2.3).
//!
//! Before a fit is possible (the first `window` frames of a goal) and before any network
//! exists, it commands small random accelerations (the paper's step 1). At the end of the
//! approach the object fills the image: once it touches the border the features are cut and
//! the fit has no data, so the controller finishes the planned deceleration instead, the one
//! a trajectory on the constraint has there (n = 2: constant), θ̈d = −θ̇/(τd − t), which brings
//! the joints to rest at τd.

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
    net: Option<Mlp>,
}

impl Lander {
    pub fn new(cfg: LanderConfig) -> Self {
        Self {
            cfg,
            goal: None,
            frames: Vec::new(),
            finishing: false,
            net: None,
        }
    }

    pub fn on_goal(&mut self, g: Goal) {
        self.goal = Some(g);
        self.frames.clear();
        self.finishing = false;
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
        self.finishing |= o.touches_border;
        let land = &self.cfg.land;
        let hand_rates = |v: &[f64]| -> Vec<f64> {
            land.hand
                .iter()
                .map(|&i| v.get(i).copied().unwrap_or(0.0))
                .collect()
        };
        let (values, phase) = if self.finishing {
            let left = (tau_d - o.sim_time_s).max(1e-3);
            let v = hand_rates(&o.velocities_rad_s);
            (v.iter().map(|w| -w / left).collect(), Phase::Finish)
        } else {
            match (land.constraint(&self.frames, tau_d), &self.net) {
                (Some(r), Some(net)) => (net.eval(&land.input(&r, &[0.0; 3], o)), Phase::Track),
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
