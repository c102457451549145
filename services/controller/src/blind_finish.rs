//! The blind finish of a landing (Setup II): once the object fills the image or leaves it,
//! or the last `finish_ticks` before τd begin, the lander flies to where its views say the
//! camera stands on the object ([`Lander::path_end`]), replanning every tick the move that
//! arrives there at rest exactly at τd, with acceleration linear in time: a = (6D − 4vT)/T²,
//! D = θ_end − θ, v = θ̇, T = τd − t ([`finish_acceleration`]).

use gannet_neural::features::scale_free;
use gannet_neural::fits::{extrapolate, extrapolate_to_origin, ORIGIN_TERMS};
use gannet_schema::Observation;

use crate::lander::Lander;

/// How far beyond the fitted stretch of the path [`Lander::path_end`] may read it, in units
/// of that stretch.
pub const MAX_REACH: f64 = 2.0;

/// Views per coefficient the end point's fit in all three features needs
/// ([`Lander::path_end`]); with fewer, the path in depth alone is read.
pub const VIEWS_PER_TERM: usize = 3;

impl Lander {
    /// Where the hand joints will be when the camera stands on the object's centre, read
    /// from the goal's views: each hand joint is fitted in all three scale-free features
    /// (ξ'x, ξ'y, ξ'z), the views weighted toward the last ones (`end_memory`), and the fit is
    /// read at ξ' = 0 ([`extrapolate_to_origin`]). A sideways miss the views still show is
    /// taken out: the path in depth alone ends wherever the last views' drift leads.
    ///
    /// With fewer than [`VIEWS_PER_TERM`] views per coefficient of that fit (an approach that
    /// lost the object early, whose few views span the sideways directions too little), the
    /// path of the last `end_frames` views is read instead: each hand joint a quadratic in
    /// ξ'z, read at ξ'z = 0, so how fast the arm goes does not enter, and the quadratic keeps
    /// the joints' curvature that a straight approach in space needs (a straight line in
    /// joint space, θ + θ̇·τc, missed sideways by ~3 mm on average).
    ///
    /// `None` with fewer than 3 views, or when ξ'z = 0 lies more than [`MAX_REACH`] times the
    /// last `end_frames` views' spread of ξ'z away.
    pub fn path_end(&self) -> Option<Vec<f64>> {
        let from = self.frames.len().saturating_sub(self.cfg.end_frames.max(3));
        let z: Vec<f64> = self.frames[from..]
            .iter()
            .map(|(_, xi)| scale_free(xi).map(|f| f[2]))
            .collect::<Option<_>>()?;
        let (lo, hi) = z
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
        // Reading the path farther out than twice the stretch it was fitted over is a guess
        // (an arm that barely moved, or noise on a slow approach).
        if !(*z.last()? <= MAX_REACH * (hi - lo)) {
            return None;
        }
        let hand = 0..self.cfg.land.hand.len();
        let n = self.frames.len();
        if n >= VIEWS_PER_TERM * ORIGIN_TERMS {
            let x: Vec<[f64; 3]> = self
                .frames
                .iter()
                .map(|(_, xi)| scale_free(xi))
                .collect::<Option<_>>()?;
            let w: Vec<f64> = (0..n)
                .map(|k| (-((n - 1 - k) as f64) / self.cfg.end_memory.max(1e-9)).exp())
                .collect();
            return hand
                .map(|j| {
                    let q: Vec<f64> = self.joints.iter().map(|q| q[j]).collect();
                    extrapolate_to_origin(&x, &q, &w)
                })
                .collect();
        }
        let joints = &self.joints[from..];
        hand.map(|j| {
            let q: Vec<f64> = joints.iter().map(|q| q[j]).collect();
            extrapolate(&z, &q, 2, 0.0)
        })
        .collect()
    }

    /// The blind finish: the move, planned anew each tick, that reaches the end point at
    /// rest exactly at `tau_d` ([`finish_acceleration`]); its acceleration now.
    pub(crate) fn blind_finish(&self, o: &Observation, tau_d: f64) -> Vec<f64> {
        let t_left = (tau_d - o.sim_time_s).max(1e-3);
        let (q, v) = (
            self.hand_of(&o.joints_rad),
            self.hand_of(&o.velocities_rad_s),
        );
        let end = self.end_point.clone().unwrap_or_else(|| q.clone());
        q.iter()
            .zip(&v)
            .zip(&end)
            .map(|((q, v), e)| finish_acceleration(e - q, *v, t_left))
            .collect()
    }
}

/// The acceleration now of the move that covers `distance` in `t_left` and arrives at rest,
/// with acceleration linear in time, from speed `speed`: (6D − 4vT)/T².
pub fn finish_acceleration(distance: f64, speed: f64, t_left: f64) -> f64 {
    (6.0 * distance - 4.0 * speed * t_left) / (t_left * t_left)
}
