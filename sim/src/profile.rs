//! The robot profile: the little a URDF does not say. A TOML file naming which joints move
//! the hand, which give the learner its context, which hold the camera, where the camera is
//! mounted, how the joints are driven, and where goals may start.
//!
//! The profile for `path/to/arm.urdf` is the one given (`--profile`), else `path/to/arm.toml`
//! if it exists, else `<dir>/<robot name>.toml` in each profile directory given (the URDF's
//! `<robot name>`), else the profile built into the binary for that name ([`crate::builtin`]),
//! so a description published by others can be used as it is. Nothing is looked up relative
//! to the working directory.

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use serde::Deserialize;

use crate::builtin::{builtin, RobotSource};
use crate::dynamics::JointGains;
use crate::error::SimError;
use crate::robot::{Chain, RobotModel};

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraProfile {
    /// Camera frame in the camera link's frame; the optical axis is the camera frame's +z.
    #[serde(default)]
    pub mount_xyz_m: [f64; 3],
    #[serde(default)]
    pub mount_rpy_rad: [f64; 3],
    #[serde(default = "default_res")]
    pub width_px: u32,
    #[serde(default = "default_res")]
    pub height_px: u32,
    #[serde(default = "default_focal")]
    pub focal_px: f64,
    /// Time between frames while the arm moves.
    #[serde(default = "default_period")]
    pub period_s: f64,
}

fn default_res() -> u32 {
    256
}
fn default_focal() -> f64 {
    256.0
}
fn default_period() -> f64 {
    0.04
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StartProfile {
    /// Box of hand-joint values a goal may start from.
    pub hand_min_rad: Vec<f64>,
    pub hand_max_rad: Vec<f64>,
    /// Height of the camera above the table at the start of a goal.
    pub height_min_m: f64,
    pub height_max_m: f64,
    /// Initial guess for the wrist joints of the orientation lock (one value per wrist joint).
    pub wrist_seed_rad: Vec<f64>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Profile {
    /// Must equal the URDF's `<robot name>`.
    pub robot: String,
    /// Link the camera is mounted on.
    pub camera_link: String,
    /// The three joints that move the hand; the network's outputs, in this order.
    pub hand_joints: Vec<String>,
    /// The joints whose values the network sees as context (the paper: θ2, θ3).
    pub context_joints: Vec<String>,
    /// The joints that hold the camera (the wrist), driven by the orientation lock.
    pub wrist_joints: Vec<String>,
    /// Height of the table top in the world frame.
    #[serde(default)]
    pub table_z_m: f64,
    pub camera: CameraProfile,
    pub start: StartProfile,
    #[serde(default)]
    pub gains: JointGains,
}

impl Profile {
    pub fn load(path: &Path) -> Result<Self, SimError> {
        let text = std::fs::read_to_string(path).map_err(|source| SimError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text, path)
    }

    /// Parses a profile's text; errors name `path`.
    pub fn parse(text: &str, path: &Path) -> Result<Self, SimError> {
        toml::from_str(text).map_err(|e| SimError::ProfileSyntax {
            path: path.to_path_buf(),
            detail: e.to_string(),
        })
    }

    /// The files the profile of `urdf` is looked for in, in order (the built-in profile of
    /// the robot's name comes after them).
    pub fn candidates(urdf: &RobotSource, robot_name: &str, dirs: &[PathBuf]) -> Vec<PathBuf> {
        let beside = match urdf {
            RobotSource::File(p) => Some(p.with_extension("toml")),
            RobotSource::Builtin(_) => None,
        };
        beside
            .into_iter()
            .chain(dirs.iter().map(|d| d.join(format!("{robot_name}.toml"))))
            .collect()
    }

    /// The profile of `urdf` (robot `robot_name`): `explicit`, else the first of
    /// [`Profile::candidates`] that exists, else the built-in one; and the path it came from.
    pub fn find(
        urdf: &RobotSource,
        robot_name: &str,
        explicit: Option<&Path>,
        dirs: &[PathBuf],
    ) -> Result<(Self, PathBuf), SimError> {
        if let Some(p) = explicit {
            return Ok((Self::load(p)?, p.to_path_buf()));
        }
        let tried = Self::candidates(urdf, robot_name, dirs);
        if let Some(p) = tried.iter().find(|p| p.is_file()) {
            return Ok((Self::load(p)?, p.clone()));
        }
        if let Some(b) = builtin(robot_name) {
            let label = PathBuf::from(format!("<built-in {robot_name}.toml>"));
            return Ok((Self::parse(b.profile, &label)?, label));
        }
        Err(SimError::NoProfile {
            urdf: urdf.label(),
            tried: tried
                .iter()
                .map(|p| p.display().to_string())
                .chain([format!("a built-in profile for {robot_name:?}")])
                .collect::<Vec<_>>()
                .join(", "),
        })
    }
}

/// Loads a URDF and its profile into a [`RobotModel`], checking one against the other.
/// `profile` overrides the search of [`Profile::find`]; `profile_dirs` are searched by robot
/// name after the file beside the URDF.
pub fn load_robot(
    urdf_source: &RobotSource,
    profile: Option<&Path>,
    profile_dirs: &[PathBuf],
) -> Result<(RobotModel, Profile), SimError> {
    let (text, urdf) = urdf_source.read()?;
    let urdf = urdf.as_path();
    let parsed = crate::robot::not_xacro(&text)
        .and_then(|()| urdf_rs::read_from_string(&text).map_err(|e| e.to_string()))
        .map_err(|detail| SimError::Urdf {
            path: urdf.to_path_buf(),
            detail,
        })?;
    let (prof, profile_path) = Profile::find(urdf_source, &parsed.name, profile, profile_dirs)?;
    let bad = |detail: String| SimError::Profile {
        path: profile_path.clone(),
        detail,
    };
    if prof.robot != parsed.name {
        return Err(bad(format!(
            "profile is for robot {:?} but {} describes {:?}",
            prof.robot,
            urdf.display(),
            parsed.name
        )));
    }
    let chain =
        Chain::from_urdf_str(&text, &prof.camera_link).map_err(|detail| SimError::Urdf {
            path: urdf.to_path_buf(),
            detail,
        })?;
    let find = |field: &str, names: &[String]| -> Result<Vec<usize>, SimError> {
        names
            .iter()
            .map(|n| {
                chain.index_of(n).ok_or_else(|| {
                    let have: Vec<_> = chain.joints.iter().map(|j| j.name.as_str()).collect();
                    bad(format!(
                        "{field}: no moving joint {n:?} between the root and {:?} (joints: {})",
                        prof.camera_link,
                        have.join(", ")
                    ))
                })
            })
            .collect()
    };
    let hand = find("hand_joints", &prof.hand_joints)?;
    let context = find("context_joints", &prof.context_joints)?;
    let wrist = find("wrist_joints", &prof.wrist_joints)?;
    check_profile(&prof, &hand, &wrist).map_err(bad)?;
    let c = &prof.camera;
    let [x, y, z] = c.mount_xyz_m;
    let [r, p, yw] = c.mount_rpy_rad;
    let tip_from_camera = Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(r, p, yw),
    );
    Ok((
        RobotModel {
            chain,
            tip_from_camera,
            hand,
            context,
            wrist,
        },
        prof,
    ))
}

/// What a profile must say of its joints, start box and camera, beyond its syntax.
fn check_profile(prof: &Profile, hand: &[usize], wrist: &[usize]) -> Result<(), String> {
    if hand.len() != 3 {
        return Err(format!("hand_joints: want 3 joints, got {}", hand.len()));
    }
    if wrist.is_empty() || wrist.len() > 3 {
        return Err(format!(
            "wrist_joints: want 1 to 3 joints, got {}",
            wrist.len()
        ));
    }
    if hand.iter().any(|h| wrist.contains(h)) {
        return Err("a joint is both a hand joint and a wrist joint".into());
    }
    let s = &prof.start;
    if s.hand_min_rad.len() != 3 || s.hand_max_rad.len() != 3 {
        return Err("start.hand_min_rad and start.hand_max_rad need 3 values each".into());
    }
    if s.hand_min_rad
        .iter()
        .zip(&s.hand_max_rad)
        .any(|(a, b)| !(a <= b))
    {
        return Err("start.hand_min_rad must not exceed start.hand_max_rad".into());
    }
    if s.wrist_seed_rad.len() != wrist.len() {
        return Err(format!(
            "start.wrist_seed_rad: want {} values (one per wrist joint), got {}",
            wrist.len(),
            s.wrist_seed_rad.len()
        ));
    }
    if !(s.height_min_m > 0.0 && s.height_min_m < s.height_max_m) {
        return Err("start: need 0 < height_min_m < height_max_m".into());
    }
    let c = &prof.camera;
    if c.width_px < 8 || c.height_px < 8 || !(c.focal_px > 0.0) || !(c.period_s > 0.0) {
        return Err(
            "camera: width_px and height_px must be at least 8, focal_px and period_s positive"
                .into(),
        );
    }
    Ok(())
}
