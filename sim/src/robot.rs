//! A serial arm from a URDF: the chain from the root link to the camera's link, forward
//! kinematics, and the wrist's orientation lock.

use std::path::Path;

use nalgebra::{Isometry3, Matrix3, Point3, Translation3, UnitQuaternion, Vector3};

use crate::error::SimError;

/// One moving joint of the chain.
#[derive(Debug, Clone)]
pub struct Joint {
    pub name: String,
    /// Pose of the joint frame in its parent link's frame.
    pub origin: Isometry3<f64>,
    /// Unit axis in the joint frame.
    pub axis: Vector3<f64>,
    pub prismatic: bool,
    pub lower: f64,
    pub upper: f64,
    pub velocity_limit: f64,
}

/// A joint's axis and origin in the world frame, at some joint values.
#[derive(Debug, Clone, Copy)]
pub struct WorldAxis {
    pub axis: Vector3<f64>,
    pub origin: Point3<f64>,
    pub prismatic: bool,
}

/// The kinematic chain from the root link to a chosen link. Fixed joints are folded into the
/// origin of the next moving joint (or into `tip`).
#[derive(Debug, Clone)]
pub struct Chain {
    pub robot_name: String,
    pub joints: Vec<Joint>,
    /// Fixed transforms before each joint are in `Joint::origin`; this is what follows the last.
    pub tip: Isometry3<f64>,
}

fn pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = *p.xyz;
    let [r, pi, yaw] = *p.rpy;
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(r, pi, yaw),
    )
}

impl Chain {
    /// Reads `path` and builds the chain from the root link to `tip_link`.
    pub fn from_urdf_file(path: &Path, tip_link: &str) -> Result<Self, SimError> {
        let text = std::fs::read_to_string(path).map_err(|source| SimError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_urdf_str(&text, tip_link).map_err(|detail| SimError::Urdf {
            path: path.to_path_buf(),
            detail,
        })
    }

    /// Builds the chain from URDF text; the error says what is wrong.
    pub fn from_urdf_str(text: &str, tip_link: &str) -> Result<Self, String> {
        not_xacro(text)?;
        let robot = urdf_rs::read_from_string(text).map_err(|e| e.to_string())?;
        if !robot.links.iter().any(|l| l.name == tip_link) {
            let names: Vec<_> = robot.links.iter().map(|l| l.name.as_str()).collect();
            return Err(format!(
                "no link named {tip_link:?} (links: {})",
                names.join(", ")
            ));
        }
        let path = path_to(&robot, tip_link)?;
        let mut joints = Vec::new();
        let mut pending = Isometry3::identity();
        for j in &path {
            check_finite(j)?;
            let origin = pending * pose(&j.origin);
            let axis = Vector3::from(*j.axis.xyz);
            match j.joint_type {
                urdf_rs::JointType::Fixed => {
                    pending = origin;
                    continue;
                }
                urdf_rs::JointType::Revolute
                | urdf_rs::JointType::Continuous
                | urdf_rs::JointType::Prismatic => {}
                ref other => {
                    return Err(format!(
                        "joint {:?} has type {other:?}; only revolute, continuous, prismatic and fixed joints are simulated",
                        j.name
                    ))
                }
            }
            let norm = axis.norm();
            if !(norm > 1e-9) || !norm.is_finite() {
                return Err(format!("joint {:?} has a zero axis", j.name));
            }
            let continuous = matches!(j.joint_type, urdf_rs::JointType::Continuous);
            let (lower, upper) = if continuous {
                (f64::NEG_INFINITY, f64::INFINITY)
            } else {
                (j.limit.lower, j.limit.upper)
            };
            if !continuous && !(lower < upper) {
                return Err(format!(
                    "joint {:?}: lower limit {lower} is not below upper limit {upper}",
                    j.name
                ));
            }
            let velocity_limit = if j.limit.velocity > 0.0 {
                j.limit.velocity
            } else {
                f64::INFINITY
            };
            joints.push(Joint {
                name: j.name.clone(),
                origin,
                axis: axis / norm,
                prismatic: matches!(j.joint_type, urdf_rs::JointType::Prismatic),
                lower,
                upper,
                velocity_limit,
            });
            pending = Isometry3::identity();
        }
        if joints.is_empty() {
            return Err(format!("no moving joint between the root and {tip_link:?}"));
        }
        Ok(Self {
            robot_name: robot.name,
            joints,
            tip: pending,
        })
    }

    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    fn joint_motion(j: &Joint, q: f64) -> Isometry3<f64> {
        if j.prismatic {
            Isometry3::from_parts(Translation3::from(j.axis * q), UnitQuaternion::identity())
        } else {
            Isometry3::from_parts(
                Translation3::identity(),
                UnitQuaternion::from_scaled_axis(j.axis * q),
            )
        }
    }

    /// Pose of the tip link in the world (root) frame.
    pub fn world_from_tip(&self, q: &[f64]) -> Isometry3<f64> {
        let mut t = Isometry3::identity();
        for (j, &qi) in self.joints.iter().zip(q) {
            t = t * j.origin * Self::joint_motion(j, qi);
        }
        t * self.tip
    }

    /// Tip pose plus, per joint, its axis and origin in the world frame (for Jacobians).
    pub fn world_axes(&self, q: &[f64]) -> (Isometry3<f64>, Vec<WorldAxis>) {
        let mut t = Isometry3::identity();
        let mut axes = Vec::with_capacity(self.joints.len());
        for (j, &qi) in self.joints.iter().zip(q) {
            t *= j.origin;
            axes.push(WorldAxis {
                axis: t.rotation * j.axis,
                origin: Point3::from(t.translation.vector),
                prismatic: j.prismatic,
            });
            t *= Self::joint_motion(j, qi);
        }
        (t * self.tip, axes)
    }

    /// Clamps `q` into the joint limits.
    pub fn clamp(&self, q: &mut [f64]) {
        for (j, qi) in self.joints.iter().zip(q.iter_mut()) {
            *qi = qi.clamp(j.lower, j.upper);
        }
    }
}

/// The chain plus what the profile says about it: the model the plant, the experiment and the
/// oracle share.
#[derive(Debug, Clone)]
pub struct RobotModel {
    pub chain: Chain,
    /// Pose of the camera (before any perturbation) in the tip link's frame; the optical axis
    /// is the camera frame's +z, image x is its +x, image y its +y.
    pub tip_from_camera: Isometry3<f64>,
    pub hand: Vec<usize>,
    pub context: Vec<usize>,
    pub wrist: Vec<usize>,
}

/// World direction the optical axis must keep: straight down.
pub fn down() -> Vector3<f64> {
    Vector3::new(0.0, 0.0, -1.0)
}

impl RobotModel {
    /// Pose of the camera in the world for joints `q` and a mount rotated by `rotation_rad`
    /// about the optical axis.
    pub fn world_from_camera(&self, q: &[f64], rotation_rad: f64) -> Isometry3<f64> {
        self.chain.world_from_tip(q)
            * self.tip_from_camera
            * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), rotation_rad)
    }

    /// One damped-least-squares step of the orientation lock: moves the wrist joints of `q`
    /// so that the optical axis turns towards straight down. Returns the remaining angle.
    pub fn wrist_lock_step(&self, q: &mut [f64]) -> f64 {
        let (tip, axes) = self.chain.world_axes(q);
        let a = (tip * self.tip_from_camera).rotation * Vector3::z();
        let d = down();
        let err = a.cross(&d); // rotate a towards d about this axis
        let angle = err.norm().atan2(a.dot(&d));
        if angle < 1e-12 {
            return angle;
        }
        // Axis of rotation needed, scaled by the angle.
        let want = if err.norm() > 1e-12 {
            err.normalize() * angle
        } else {
            Vector3::x() * angle
        };
        // Each revolute wrist joint turns the camera about its world axis.
        let mut jac = Matrix3::zeros();
        for (c, &w) in self.wrist.iter().take(3).enumerate() {
            let a = axes[w];
            if !a.prismatic {
                jac.set_column(c, &a.axis);
            }
        }
        // Only the component of the rotation that moves the axis matters: project out
        // rotation about a itself, so the roll is left where it is.
        let proj = Matrix3::identity() - a * a.transpose();
        let jp = proj * jac;
        let lambda2 = 1e-4;
        let jjt = jp * jp.transpose() + Matrix3::identity() * lambda2;
        if let Some(inv) = jjt.try_inverse() {
            let dq = jp.transpose() * inv * (proj * want);
            for (c, &w) in self.wrist.iter().take(3).enumerate() {
                q[w] += dq[c];
            }
        }
        angle
    }

    /// Runs the orientation lock to convergence; returns the remaining tilt (radians).
    pub fn solve_wrist(&self, q: &mut [f64]) -> f64 {
        let mut angle = f64::INFINITY;
        for _ in 0..50 {
            angle = self.wrist_lock_step(q);
            if angle < 1e-10 {
                break;
            }
        }
        self.chain.clamp(q);
        angle
    }

    /// Camera tilt from straight down, radians.
    pub fn tilt(&self, q: &[f64]) -> f64 {
        let a = self.world_from_camera(q, 0.0).rotation * Vector3::z();
        a.dot(&down()).clamp(-1.0, 1.0).acos()
    }

    /// Joint vector with the hand joints set to `hand` and the wrist locked, starting the
    /// wrist from `seed`.
    pub fn pose_with_hand(&self, seed: &[f64], hand: &[f64]) -> (Vec<f64>, f64) {
        let mut q = seed.to_vec();
        for (&i, &v) in self.hand.iter().zip(hand) {
            q[i] = v;
        }
        let tilt = self.solve_wrist(&mut q);
        (q, tilt)
    }

    /// Hand-joint values that bring the camera's optical centre to `camera_in_world` with the
    /// wrist locked (damped Gauss–Newton on a numeric Jacobian). Returns the joints and the
    /// remaining position error.
    pub fn inverse_kinematics(
        &self,
        seed: &[f64],
        camera_in_world: &Point3<f64>,
    ) -> (Vec<f64>, f64) {
        let n = self.hand.len();
        let mut q = seed.to_vec();
        self.solve_wrist(&mut q);
        let pos = |q: &[f64]| Point3::from(self.world_from_camera(q, 0.0).translation.vector);
        let mut err = camera_in_world - pos(&q);
        for _ in 0..30 {
            if err.norm() < 1e-9 {
                break;
            }
            let mut jac = nalgebra::DMatrix::<f64>::zeros(3, n);
            for (c, &i) in self.hand.iter().enumerate() {
                let mut qp = q.clone();
                qp[i] += 1e-6;
                self.solve_wrist(&mut qp);
                let dp = (pos(&qp) - pos(&q)) / 1e-6;
                for r in 0..3 {
                    jac[(r, c)] = dp[r];
                }
            }
            let jt = jac.transpose();
            let a = &jac * &jt + nalgebra::DMatrix::identity(3, 3) * 1e-8;
            let Some(inv) = a.try_inverse() else { break };
            let e = nalgebra::DVector::from_column_slice(err.as_slice());
            let dq = jt * inv * e;
            for (c, &i) in self.hand.iter().enumerate() {
                q[i] += dq[c].clamp(-0.5, 0.5);
            }
            self.chain.clamp(&mut q);
            self.solve_wrist(&mut q);
            err = camera_in_world - pos(&q);
        }
        (q, err.norm())
    }
}

/// Refuses a joint whose origin, axis or limits hold a value that is not a finite number
/// (`nan`, `inf`), naming the joint and the attribute.
fn check_finite(j: &urdf_rs::Joint) -> Result<(), String> {
    let named: [(&str, &[f64]); 4] = [
        ("origin xyz", &j.origin.xyz[..]),
        ("origin rpy", &j.origin.rpy[..]),
        ("axis xyz", &j.axis.xyz[..]),
        (
            "limit effort and velocity",
            &[j.limit.effort, j.limit.velocity],
        ),
    ];
    for (what, v) in named {
        if v.iter().any(|x| !x.is_finite()) {
            return Err(format!(
                "joint {:?}: {what} {v:?} holds a value that is not a finite number",
                j.name
            ));
        }
    }
    let continuous = matches!(j.joint_type, urdf_rs::JointType::Continuous);
    if !continuous && (j.limit.lower.is_nan() || j.limit.upper.is_nan()) {
        return Err(format!(
            "joint {:?}: limit lower or upper is not a number",
            j.name
        ));
    }
    Ok(())
}

/// The joints from the root to `tip_link`, root first: each link's parent joint, walked up
/// from the tip.
fn path_to(robot: &urdf_rs::Robot, tip_link: &str) -> Result<Vec<urdf_rs::Joint>, String> {
    let mut path = Vec::new();
    let mut link = tip_link.to_string();
    while let Some(j) = robot.joints.iter().find(|j| j.child.link == link) {
        if path.len() > robot.joints.len() {
            return Err("the joints form a loop".into());
        }
        path.push(j.clone());
        link = j.parent.link.clone();
    }
    path.reverse();
    Ok(path)
}

/// Refuses xacro (a macro file that expands to URDF), naming it, where the URDF reader
/// would take its unexpanded macros for an arm without links.
pub fn not_xacro(text: &str) -> Result<(), String> {
    let tag = ["<xacro:", "${"].into_iter().find(|t| text.contains(t));
    match tag {
        Some(t) => Err(format!(
            "this is a xacro file, not a URDF (it holds {t:?}): expand it first, e.g. \
             `xacro robot.urdf.xacro > robot.urdf` (ROS's xacro package, or `pip install xacro`)"
        )),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TWO_LINK: &str = r#"<robot name="two">
      <link name="base"/><link name="l1"/><link name="l2"/><link name="tool"/>
      <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
        <origin xyz="0 0 0.5"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" velocity="2" effort="1"/></joint>
      <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
        <origin xyz="0 0 0"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" velocity="2" effort="1"/></joint>
      <joint name="fix" type="fixed"><parent link="l2"/><child link="tool"/><origin xyz="1 0 0"/></joint>
    </robot>"#;

    #[test]
    fn forward_kinematics_matches_hand_computed_poses() {
        let c = Chain::from_urdf_str(TWO_LINK, "tool").unwrap();
        assert_eq!(c.dof(), 2);
        let p = |q: &[f64]| c.world_from_tip(q).translation.vector;
        assert!((p(&[0.0, 0.0]) - Vector3::new(1.0, 0.0, 0.5)).norm() < 1e-12);
        // Base turned a quarter: the tool swings to +y.
        let fq = std::f64::consts::FRAC_PI_2;
        assert!((p(&[fq, 0.0]) - Vector3::new(0.0, 1.0, 0.5)).norm() < 1e-12);
        // Pitch about +y by +90°: x turns into -z.
        assert!((p(&[0.0, fq]) - Vector3::new(0.0, 0.0, -0.5)).norm() < 1e-12);
        // 30° pitch: (cos 30, 0, 0.5 - sin 30).
        let a = 30f64.to_radians();
        assert!((p(&[0.0, a]) - Vector3::new(a.cos(), 0.0, 0.5 - a.sin())).norm() < 1e-12);
    }

    #[test]
    fn malformed_urdfs_say_what_is_wrong() {
        assert!(Chain::from_urdf_str("<robot", "tool").is_err());
        let e = Chain::from_urdf_str(TWO_LINK, "nope").unwrap_err();
        assert!(e.contains("no link named \"nope\""), "{e}");
        let bad = TWO_LINK.replace(
            r#"lower="-3" upper="3" velocity="2" effort="1"/></joint>
      <joint name="j2""#,
            r#"lower="3" upper="-3" velocity="2" effort="1"/></joint>
      <joint name="j2""#,
        );
        let e = Chain::from_urdf_str(&bad, "tool").unwrap_err();
        assert!(e.contains("j1") && e.contains("lower limit"), "{e}");
    }

    /// What published descriptions hold: effort 0 (unspecified), a continuous joint, a joint
    /// named as a link, `package://` meshes, and tags for other tools.
    #[test]
    fn published_urdf_habits_are_read_as_meant() {
        let text = r#"<robot name="pub">
          <link name="base"><visual><geometry><mesh filename="package://pub/base.stl"/></geometry></visual></link>
          <link name="l1"/><link name="l2"/><link name="tool"/>
          <joint name="l1" type="continuous"><parent link="base"/><child link="l1"/>
            <origin xyz="0 0 0.5"/><axis xyz="0 0 1"/><limit effort="0" velocity="2"/></joint>
          <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
            <axis xyz="0 1 0"/><limit lower="-3" upper="3" velocity="0" effort="0"/></joint>
          <joint name="tool" type="fixed"><parent link="l2"/><child link="tool"/><origin xyz="1 0 0"/></joint>
          <transmission name="t1"><type>transmission_interface/SimpleTransmission</type></transmission>
          <gazebo reference="l1"><material>Gazebo/Orange</material></gazebo>
        </robot>"#;
        let c = Chain::from_urdf_str(text, "tool").unwrap();
        let names: Vec<_> = c.joints.iter().map(|j| j.name.as_str()).collect();
        assert_eq!(names, ["l1", "j2"]);
        // Continuous: no position limits; velocity 0 (unspecified): no velocity limit.
        assert!(c.joints[0].lower.is_infinite() && c.joints[0].upper.is_infinite());
        assert_eq!(c.joints[0].velocity_limit, 2.0);
        assert!(c.joints[1].velocity_limit.is_infinite());
        // The fixed joint named "tool" is folded into the tip, as is the link it leads to.
        let p = c.world_from_tip(&[0.0, 0.0]).translation.vector;
        assert!((p - Vector3::new(1.0, 0.0, 0.5)).norm() < 1e-12, "{p}");
    }

    #[test]
    fn a_xacro_file_is_named_and_the_fix_said() {
        let xacro = r#"<robot name="arm" xmlns:xacro="http://www.ros.org/wiki/xacro">
          <xacro:include filename="$(find arm_description)/urdf/arm_macro.xacro"/>
          <xacro:arm prefix=""/>
        </robot>"#;
        let e = Chain::from_urdf_str(xacro, "tool0").unwrap_err();
        assert!(
            e.contains("xacro file") && e.contains("xacro robot.urdf.xacro >"),
            "{e}"
        );
        // A plain URDF is not taken for one.
        assert!(not_xacro(TWO_LINK).is_ok());
    }
}
