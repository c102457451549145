//! Image-based visual servoing (IBVS) as ViSP's `vpServo` does it, a peer of the learned
//! controller in Setup I. It is model-based: it knows what a calibrated setup knows — the
//! arm from its URDF, where the camera is mounted, the camera's focal length and the size of
//! the disc — and nothing it would have to learn. Its features are those of ViSP's blob
//! servo, s = (x, y, log Z) with x, y the centroid in normalised image coordinates and Z the
//! disc's depth read from its area; the error e = s − s* decays by the control law
//! Δθ = −λ (L Jc)⁺ e, with L the interaction matrix of the features at the current depth
//! and Jc the camera's motion per hand joint, from the arm's kinematics with the wrist
//! holding the camera down as the plant does. A camera turned on its mount after
//! calibration is not in the model, and the law then steers with a wrong L.

use nalgebra::{DMatrix, DVector, Isometry3, Matrix3x6, Vector6};

use crate::servo::{cap, damped_step, Servo};
use gannet_neural::Reach;
use gannet_schema::{Goal, Observation, Xi};
use gannet_sim::RobotModel;

/// The step of the numeric derivative of the camera's pose, radians.
const H_RAD: f64 = 1e-5;

#[derive(Debug, Clone)]
pub struct IbvsPolicy {
    pub reach: Reach,
    pub model: Box<RobotModel>,
    pub focal_px: f64,
    /// The disc's radius, metres: what turns its area into a depth.
    pub target_radius_m: f64,
    /// λ, the part of the error removed each step (1: all of it, were the model exact).
    pub gain: f64,
    /// Damping of the pseudo-inverse, relative to the largest singular value.
    pub damping: f64,
    /// The largest turn of a hand joint per step, radians.
    pub max_step_rad: f64,
    /// Where the interaction matrix is taken.
    pub interaction: Interaction,
}

/// Where IBVS takes its interaction matrix, as ViSP's `vpServo::setInteractionMatrixType`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Interaction {
    /// At the current features and depth (ViSP's CURRENT).
    #[default]
    Current,
    /// At the desired ones (DESIRED).
    Desired,
    /// The mean of the two (MEAN), better behaved on large moves.
    Mean,
}

/// The interaction matrix of s = (x, y, log Z) for a point at normalised (x, y) and depth
/// `z`: ṡ = L v, with v = (v, ω) the camera's velocity in its own frame.
pub fn interaction(x: f64, y: f64, z: f64) -> Matrix3x6<f64> {
    let iz = 1.0 / z;
    Matrix3x6::new(
        -iz,
        0.0,
        x * iz,
        x * y,
        -(1.0 + x * x),
        y,
        0.0,
        -iz,
        y * iz,
        1.0 + y * y,
        -x * y,
        -x,
        0.0,
        0.0,
        -iz,
        -y,
        x,
        0.0,
    )
}

/// The camera's motion, in its own frame, from pose `a` to pose `b`: (translation,
/// rotation vector).
fn twist(a: &Isometry3<f64>, b: &Isometry3<f64>) -> Vector6<f64> {
    let rel = a.inverse() * b;
    let t = rel.translation.vector;
    let w = rel.rotation.scaled_axis();
    Vector6::new(t.x, t.y, t.z, w.x, w.y, w.z)
}

impl IbvsPolicy {
    /// The disc's depth when it shows `area_px`.
    pub fn depth(&self, area_px: f64) -> f64 {
        self.focal_px * self.target_radius_m * (std::f64::consts::PI / area_px.max(1e-9)).sqrt()
    }

    /// s = (x, y, log Z).
    pub fn features(&self, xi: &Xi) -> DVector<f64> {
        let f = self.focal_px;
        DVector::from_row_slice(&[xi.x_px / f, xi.y_px / f, self.depth(xi.area_px).ln()])
    }

    /// Jc: the camera's velocity (in its frame) per unit turn of each hand joint at `q`,
    /// the wrist holding the camera down; central differences of the forward kinematics.
    pub fn camera_jacobian(&self, q: &[f64]) -> DMatrix<f64> {
        let m = &self.model;
        let hand: Vec<f64> = m.hand.iter().map(|&i| q[i]).collect();
        let pose = |hand: &[f64]| {
            let (qq, _) = m.pose_with_hand(q, hand);
            m.world_from_camera(&qq, 0.0)
        };
        let at = pose(&hand);
        let mut j = DMatrix::zeros(6, hand.len());
        for k in 0..hand.len() {
            let (mut up, mut down) = (hand.clone(), hand.clone());
            up[k] += H_RAD;
            down[k] -= H_RAD;
            let d = (twist(&at, &pose(&up)) - twist(&at, &pose(&down))) / (2.0 * H_RAD);
            j.set_column(k, &d);
        }
        j
    }

    /// The step toward `desired` from `o`.
    pub fn step(&self, o: &Observation, desired: &Xi) -> DVector<f64> {
        let s = self.features(&o.xi);
        let want = self.features(desired);
        let e = &s - &want;
        let at = |s: &DVector<f64>| interaction(s[0], s[1], s[2].exp());
        let l = match self.interaction {
            Interaction::Current => at(&s),
            Interaction::Desired => at(&want),
            Interaction::Mean => (at(&s) + at(&want)) * 0.5,
        };
        let js =
            DMatrix::from_iterator(3, 6, l.iter().copied()) * self.camera_jacobian(&o.joints_rad);
        let mut d = damped_step(&js, &e, self.damping) * -self.gain;
        cap(&mut d, self.max_step_rad);
        d
    }
}

impl Servo for IbvsPolicy {
    fn reach(&self) -> &Reach {
        &self.reach
    }

    fn hand_step(&mut self, goal: &Goal, o: &Observation) -> Option<Vec<f64>> {
        (o.joints_rad.len() == self.model.chain.dof())
            .then(|| self.step(o, &goal.desired).iter().copied().collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Point3, Translation3, UnitQuaternion, Vector3};

    #[test]
    fn the_interaction_matrix_predicts_how_a_point_moves_in_the_image() {
        let p = Point3::new(0.04, -0.03, 0.3);
        let s = |cam: &Isometry3<f64>| {
            let c = cam.inverse() * p;
            Vector3::new(c.x / c.z, c.y / c.z, c.z.ln())
        };
        let l = interaction(p.x / p.z, p.y / p.z, p.z);
        let v = Vector6::new(0.2, -0.1, 0.3, 0.5, -0.4, 0.7);
        let h = 1e-6;
        let moved = Isometry3::from_parts(
            Translation3::new(v[0] * h, v[1] * h, v[2] * h),
            UnitQuaternion::from_scaled_axis(Vector3::new(v[3], v[4], v[5]) * h),
        );
        let numeric = (s(&moved) - s(&Isometry3::identity())) / h;
        assert!((numeric - l * v).amax() < 1e-5, "{numeric} {}", l * v);
    }

    /// The default arm, in a pose of its start box with the camera down.
    fn arm() -> (IbvsPolicy, Vec<f64>) {
        let (model, profile) =
            gannet_sim::profile::load_robot(&gannet_sim::RobotSource::default(), None, &[])
                .expect("the default robot loads");
        let mut seed = vec![0.0; model.chain.dof()];
        for (&w, &s) in model.wrist.iter().zip(&profile.start.wrist_seed_rad) {
            seed[w] = s;
        }
        let st = &profile.start;
        let mid: Vec<f64> = (0..3)
            .map(|i| (st.hand_min_rad[i] + st.hand_max_rad[i]) / 2.0)
            .collect();
        let (q, tilt) = model.pose_with_hand(&seed, &mid);
        assert!(tilt < 1e-6);
        let p = IbvsPolicy {
            reach: Reach {
                area: gannet_neural::AreaFeature::InvSqrt,
                hand: model.hand.clone(),
                context: model.context.clone(),
            },
            focal_px: profile.camera.focal_px,
            model: Box::new(model),
            target_radius_m: 0.02,
            gain: 1.0,
            damping: 0.0,
            max_step_rad: 1.0,
            interaction: Interaction::Current,
        };
        (p, q)
    }

    /// What the camera at `q` sees of a disc of the policy's radius centred at `p`, taken
    /// as a point (a camera mount turned by `turn_rad`).
    fn see(pol: &IbvsPolicy, q: &[f64], p: &Point3<f64>, turn_rad: f64, step: u32) -> Observation {
        let c = pol.model.world_from_camera(q, turn_rad).inverse() * p;
        let f = pol.focal_px;
        let r = f * pol.target_radius_m / c.z;
        Observation {
            header: gannet_schema::Header::now(0),
            goal: 0,
            step,
            frame: step,
            settled: true,
            sim_time_s: 0.0,
            joints_rad: q.to_vec(),
            visible: true,
            touches_border: false,
            xi: Xi {
                x_px: f * c.x / c.z,
                y_px: f * c.y / c.z,
                area_px: std::f64::consts::PI * r * r,
            },
            velocities_rad_s: vec![],
            accelerations_rad_s2: vec![],
            edge: None,
            land_at_s: None,
            learn_every: 0,
        }
    }

    /// Servoes for `steps` steps; the feature errors ‖s − s*‖ before each step and after
    /// the last.
    fn servo(pol: &IbvsPolicy, turn_rad: f64, steps: u32) -> Vec<f64> {
        let (_, mut q) = arm();
        let cam = pol.model.world_from_camera(&q, 0.0);
        let p = cam * Point3::new(0.05, -0.04, 0.35);
        let want = Xi {
            x_px: 0.0,
            y_px: 0.0,
            area_px: std::f64::consts::PI * (pol.focal_px * 0.02 / 0.2).powi(2),
        };
        let desired = pol.features(&want);
        let mut errs = Vec::new();
        for step in 0..=steps {
            let o = see(pol, &q, &p, turn_rad, step);
            errs.push((pol.features(&o.xi) - &desired).norm());
            if step == steps {
                break;
            }
            let d = pol.step(&o, &want);
            let hand: Vec<f64> = pol
                .model
                .hand
                .iter()
                .zip(d.iter())
                .map(|(&i, dv)| q[i] + dv)
                .collect();
            q = pol.model.pose_with_hand(&q, &hand).0;
        }
        errs
    }

    #[test]
    fn with_the_true_model_the_error_decays_by_the_gain_each_step() {
        let (mut pol, _) = arm();
        // λ = 1: Gauss–Newton on the true kinematics, the error gone in a few steps.
        let e = servo(&pol, 0.0, 4);
        assert!(e[0] > 0.1 && e[4] < 1e-6 * e[0], "{e:?}");
        // λ = 0.5: the error halves each step, to first order.
        pol.gain = 0.5;
        let e = servo(&pol, 0.0, 6);
        for w in e.windows(2).skip(2) {
            let r = w[1] / w[0];
            assert!((r - 0.5).abs() < 0.05, "{e:?}");
        }
    }

    #[test]
    fn every_interaction_matrix_converges_with_the_true_model() {
        for interaction in [
            Interaction::Current,
            Interaction::Desired,
            Interaction::Mean,
        ] {
            let (mut pol, _) = arm();
            pol.interaction = interaction;
            let e = servo(&pol, 0.0, 8);
            assert!(e[8] < 1e-4 * e[0], "{interaction:?}: {e:?}");
        }
    }

    #[test]
    fn a_camera_turned_after_calibration_slows_the_decay() {
        let (pol, _) = arm();
        let exact = servo(&pol, 0.0, 3);
        let turned = servo(&pol, std::f64::consts::FRAC_PI_4, 3);
        assert!(
            turned[3] > 100.0 * exact[3].max(1e-12),
            "{exact:?} {turned:?}"
        );
        // Still downhill: 45° is within what a wrong L still converges from.
        assert!(turned[3] < 0.5 * turned[0], "{turned:?}");
    }
}
