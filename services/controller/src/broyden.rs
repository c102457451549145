//! Uncalibrated visual servoing with a Broyden-updated Jacobian (Jägersand, Fuentes and
//! Nelson 1997), a peer of the learned controller in Setup I. No model either: it estimates
//! the image Jacobian ∂s/∂θ of the hand joints on line from its own moves, by Broyden's
//! rank-one secant update after every move, and steps by its damped pseudo-inverse. The
//! estimate starts from one small move of each hand joint and is kept from goal to goal, so
//! it follows a changed world (a turned camera) by the same updates.
//!
//! The features are where the disc is relative to the camera, in units of its radius, as the
//! image tells it without calibration: s = (x/r, y/r, w/r), with (x, y) the centroid and r
//! the radius of a disc of the blob's area, and the image's width w standing in for the
//! focal length it does not know. They are nearly linear in the camera's position, where
//! the raw view (x, y, r) is far from it (r grows as one over the depth): with those, one
//! estimate cannot serve near and far and the first steps from far lose the object.

use nalgebra::{DMatrix, DVector};

use crate::servo::{cap, damped_step, hand_joints, Last, Servo};
use gannet_neural::Reach;
use gannet_schema::{Goal, Observation, Xi};

/// The features of ξ this peer servoes on, for an image `width_px` wide: (x/r, y/r,
/// width/r) with r = √(area/π).
pub fn features(xi: &Xi, width_px: f64) -> DVector<f64> {
    let r = (xi.area_px.max(0.0) / std::f64::consts::PI)
        .sqrt()
        .max(1e-6);
    DVector::from_row_slice(&[xi.x_px / r, xi.y_px / r, width_px / r])
}

/// An estimate of the image Jacobian J = ∂s/∂θ (features × joints).
#[derive(Debug, Clone, PartialEq)]
pub struct Broyden {
    pub j: DMatrix<f64>,
}

impl Broyden {
    /// Nothing known yet: J = 0.
    pub fn new(features: usize, joints: usize) -> Self {
        Self {
            j: DMatrix::zeros(features, joints),
        }
    }

    /// Broyden's update after the joints moved by `dq` and the features by `ds`: the least
    /// change to J that explains the move, J += α (ds − J dq) dqᵀ / (dqᵀ dq), with α = `rate`
    /// (1: explain the move fully). A move too small to tell anything, or not finite, leaves
    /// J as it is; returns whether J changed.
    pub fn update(&mut self, ds: &DVector<f64>, dq: &DVector<f64>, rate: f64) -> bool {
        let n2 = dq.norm_squared();
        if !(n2 > 1e-12 && n2.is_finite()) || ds.iter().any(|v| !v.is_finite()) {
            return false;
        }
        let miss = ds - &self.j * dq;
        self.j += miss * dq.transpose() * (rate / n2);
        true
    }
}

#[derive(Debug, Clone)]
pub struct BroydenPolicy {
    /// The reaching layout: which joints are the hand, and the shape of the weights it is
    /// sent (and ignores).
    pub reach: Reach,
    /// The part of the estimated step taken each step (1: the whole Gauss–Newton step).
    pub gain: f64,
    /// Damping of the pseudo-inverse, relative to the Jacobian's largest singular value.
    pub damping: f64,
    /// The largest turn of a hand joint per step, radians.
    pub max_step_rad: f64,
    /// The size of the first moves, one hand joint at a time, that start the estimate.
    pub explore_rad: f64,
    /// The image's width, pixels (see [`features`]).
    pub width_px: f64,
    /// α of the update after the first moves (see [`Broyden::update`]).
    pub rate: f64,
    /// Moves of less than this (the largest hand joint's turn, radians) teach nothing: near
    /// the goal a move's view change is mostly the camera's noise.
    pub learn_above_rad: f64,
    pub estimate: Broyden,
    /// Hand joints whose first move has been learnt from.
    pub explored: usize,
    pub last: Option<Last>,
}

impl BroydenPolicy {
    pub fn new(
        reach: Reach,
        gain: f64,
        damping: f64,
        max_step_rad: f64,
        explore_rad: f64,
        width_px: f64,
    ) -> Self {
        let n = reach.hand.len();
        Self {
            reach,
            gain,
            damping,
            max_step_rad,
            explore_rad,
            width_px,
            rate: 1.0,
            learn_above_rad: 0.0,
            estimate: Broyden::new(3, n),
            explored: 0,
            last: None,
        }
    }

    /// Learns from the move that led to `o`, when `o` follows the frame last commanded from.
    fn learn(&mut self, o: &Observation, s: &DVector<f64>, q: &DVector<f64>) {
        let Some(last) = self.last.take() else {
            return;
        };
        let whole = o.visible && !o.touches_border;
        if !(last.followed_by(o) && last.whole && whole) {
            return;
        }
        let dq = q - &last.hand;
        let exploring = self.explored < self.reach.hand.len();
        if !exploring && dq.amax() < self.learn_above_rad {
            return;
        }
        // The first moves start the estimate: each is taken whole.
        let rate = if exploring { 1.0 } else { self.rate };
        let learnt = self.estimate.update(&(s - &last.features), &dq, rate);
        if learnt && exploring {
            self.explored += 1;
        }
    }

    /// The step toward `desired` from `o`.
    pub fn step(&mut self, o: &Observation, desired: &Xi) -> DVector<f64> {
        let s = features(&o.xi, self.width_px);
        let q = hand_joints(o, &self.reach.hand);
        self.learn(o, &s, &q);
        self.last = Some(Last {
            goal: o.goal,
            step: o.step,
            features: s.clone(),
            whole: o.visible && !o.touches_border,
            hand: q,
        });
        let n = self.reach.hand.len();
        if self.explored < n {
            let mut d = DVector::zeros(n);
            d[self.explored] = self.explore_rad;
            return d;
        }
        let e = features(desired, self.width_px) - s;
        let mut d = damped_step(&self.estimate.j, &e, self.damping) * self.gain;
        cap(&mut d, self.max_step_rad);
        d
    }
}

impl Servo for BroydenPolicy {
    fn reach(&self) -> &Reach {
        &self.reach
    }

    fn hand_step(&mut self, goal: &Goal, o: &Observation) -> Option<Vec<f64>> {
        Some(self.step(o, &goal.desired).iter().copied().collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A linear world: s = A q + b.
    fn world(a: &DMatrix<f64>, q: &DVector<f64>) -> DVector<f64> {
        a * q + DVector::from_row_slice(&[5.0, -3.0, 40.0])
    }

    fn a() -> DMatrix<f64> {
        DMatrix::from_row_slice(
            3,
            3,
            &[300.0, 40.0, -20.0, -50.0, 250.0, 10.0, 5.0, -8.0, 120.0],
        )
    }

    #[test]
    fn the_features_read_back_the_view() {
        let xi = view(&DVector::from_row_slice(&[2.0, -1.5, 40.0]));
        let s = features(&xi, WIDTH);
        assert!((s - DVector::from_row_slice(&[2.0, -1.5, 40.0])).amax() < 1e-12);
    }

    #[test]
    fn one_move_along_each_joint_gives_the_jacobian_of_a_linear_world() {
        let a = a();
        let mut b = Broyden::new(3, 3);
        let mut q = DVector::from_row_slice(&[0.1, -0.2, 0.3]);
        for k in 0..3 {
            let mut dq = DVector::zeros(3);
            dq[k] = 0.02;
            let s0 = world(&a, &q);
            q += &dq;
            assert!(b.update(&(world(&a, &q) - s0), &dq, 1.0));
        }
        assert!((&b.j - &a).amax() < 1e-9, "{}", b.j);
        // No move: nothing learnt.
        assert!(!b.update(&DVector::zeros(3), &DVector::zeros(3), 1.0));
    }

    #[test]
    fn the_secant_update_makes_the_estimate_explain_the_last_move() {
        let mut b = Broyden { j: a() };
        let turned = {
            let (c, s) = (
                std::f64::consts::FRAC_PI_4.cos(),
                std::f64::consts::FRAC_PI_4.sin(),
            );
            DMatrix::from_row_slice(3, 3, &[c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0]) * a()
        };
        let dq = DVector::from_row_slice(&[0.01, 0.03, -0.02]);
        let ds = &turned * &dq;
        let mut half = b.clone();
        b.update(&ds, &dq, 1.0);
        assert!((&b.j * &dq - &ds).amax() < 1e-9);
        // At α = 0.5, half of the miss is explained.
        let before = &half.j * &dq;
        half.update(&ds, &dq, 0.5);
        assert!((&half.j * &dq - (&before + &ds) * 0.5).amax() < 1e-9);
        // Directions orthogonal to the move keep what was known.
        let other = DVector::from_row_slice(&[3.0, -1.0, 0.0]);
        assert!((&b.j * &other - a() * &other).amax() < 1e-9);
    }

    const WIDTH: f64 = 256.0;

    /// The view whose features are `s`.
    fn view(s: &DVector<f64>) -> Xi {
        let r = WIDTH / s[2];
        Xi {
            x_px: s[0] * r,
            y_px: s[1] * r,
            area_px: std::f64::consts::PI * r * r,
        }
    }

    fn observe(goal: u32, step: u32, s: &DVector<f64>, q: &DVector<f64>) -> Observation {
        Observation {
            header: gannet_schema::Header::now(0),
            goal,
            step,
            frame: step,
            settled: true,
            sim_time_s: 0.0,
            joints_rad: q.iter().copied().collect(),
            visible: true,
            touches_border: false,
            xi: view(s),
            velocities_rad_s: vec![],
            accelerations_rad_s2: vec![],
            edge: None,
            land_at_s: None,
            learn_every: 0,
        }
    }

    /// Runs `goals` goals of `steps` steps in the linear world `a` from `q`, toward the
    /// features `want`; returns the error left after the first step of each goal.
    fn servo(
        p: &mut BroydenPolicy,
        a: &DMatrix<f64>,
        q: &mut DVector<f64>,
        want: &DVector<f64>,
        goals: std::ops::Range<u32>,
        steps: u32,
    ) -> Vec<f64> {
        let desired = view(want);
        goals
            .map(|g| {
                // Each goal starts away from the target.
                *q += DVector::from_row_slice(&[0.05, -0.04, 0.03]);
                let mut first = f64::NAN;
                for step in 0..steps {
                    let d = p.step(&observe(g, step, &world(a, q), q), &desired);
                    *q += d;
                    if step == 0 {
                        first = (world(a, q) - want).norm();
                    }
                }
                first
            })
            .collect()
    }

    fn policy() -> BroydenPolicy {
        let reach = Reach {
            area: gannet_neural::AreaFeature::InvSqrt,
            hand: vec![0, 1, 2],
            context: vec![],
        };
        BroydenPolicy::new(reach, 1.0, 0.0, 0.5, 0.02, WIDTH)
    }

    #[test]
    fn it_explores_each_joint_once_then_servoes_a_linear_world_to_its_goal() {
        let mut p = policy();
        let a = a();
        let mut q = DVector::from_row_slice(&[0.1, -0.2, 0.3]);
        let want = DVector::from_row_slice(&[0.0, 0.0, 60.0]);
        // Goals 0-2 each explore one joint (and goal 2 then servoes).
        servo(&mut p, &a, &mut q, &want, 0..3, 5);
        assert_eq!(p.explored, 3);
        assert!((&p.estimate.j - &a).amax() < 1e-6);
        // The world is linear: one step reaches.
        let err = servo(&mut p, &a, &mut q, &want, 3..4, 5);
        assert!(err[0] < 1e-6, "{err:?}");
    }

    #[test]
    fn it_follows_a_turned_camera_by_its_updates() {
        let mut p = policy();
        let mut q = DVector::from_row_slice(&[0.1, -0.2, 0.3]);
        let want = DVector::from_row_slice(&[0.0, 0.0, 60.0]);
        servo(&mut p, &a(), &mut q, &want, 0..3, 5);
        let (c, s) = (
            std::f64::consts::FRAC_PI_4.cos(),
            std::f64::consts::FRAC_PI_4.sin(),
        );
        let turned = DMatrix::from_row_slice(3, 3, &[c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0]) * a();
        let err = servo(&mut p, &turned, &mut q, &want, 3..13, 5);
        // The first step in the turned world misses; the updates bring the error down.
        assert!(err[0] > 1.0, "{err:?}");
        assert!(err[9] < 1e-3 * err[0], "{err:?}");
    }

    #[test]
    fn moves_below_the_threshold_teach_nothing_once_explored() {
        let mut p = BroydenPolicy {
            learn_above_rad: 0.01,
            ..policy()
        };
        let a = a();
        let mut q = DVector::from_row_slice(&[0.1, -0.2, 0.3]);
        let want = DVector::from_row_slice(&[0.0, 0.0, 60.0]);
        // The exploring moves (0.02 rad) teach, whatever the threshold.
        servo(&mut p, &a, &mut q, &want, 0..3, 5);
        assert_eq!(p.explored, 3);
        let known = p.estimate.j.clone();
        // Near the goal, in a world turned a little: the small moves leave J alone.
        let (c, s) = (0.1f64.cos(), 0.1f64.sin());
        let turned = DMatrix::from_row_slice(3, 3, &[c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0]) * &a;
        let desired = view(&want);
        for step in 0..3 {
            let d = p.step(&observe(3, step, &world(&turned, &q), &q), &desired);
            assert!(d.amax() < 0.01, "{d}");
            q += d;
        }
        assert_eq!(p.estimate.j, known);
    }

    #[test]
    fn a_move_across_goals_or_with_the_object_cut_teaches_nothing() {
        let mut p = policy();
        let a = a();
        let q = DVector::from_row_slice(&[0.1, -0.2, 0.3]);
        let desired = Xi {
            x_px: 0.0,
            y_px: 0.0,
            area_px: 1e4,
        };
        let d = p.step(&observe(0, 0, &world(&a, &q), &q), &desired);
        assert_eq!(d[0], 0.02);
        // The next frame is of another goal: the exploring move is made again.
        let q1 = &q + d;
        let d = p.step(&observe(1, 0, &world(&a, &q1), &q1), &desired);
        assert_eq!((p.explored, d[0]), (0, 0.02));
        // The object cut by the image's border: its area is not to be trusted.
        let q2 = &q1 + d;
        let mut o = observe(1, 1, &world(&a, &q2), &q2);
        o.touches_border = true;
        p.step(&o, &desired);
        assert_eq!(p.explored, 0);
        assert_eq!(p.estimate.j, DMatrix::zeros(3, 3));
    }
}
