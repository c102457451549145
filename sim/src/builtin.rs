//! The arms shipped inside the binary, so that gannet runs from any directory: the OSCAR-6
//! description and its profile, and the profiles of published descriptions gannet was tried
//! on (the URDF itself is the user's file; its profile is found here by the robot's name).
//!
//! `--robot oscar6` names a built-in arm; anything with a `/` or ending in `.urdf` is a file.

use std::fmt;
use std::path::{Path, PathBuf};

use crate::error::SimError;

/// A robot shipped in the binary: its name (the URDF's `<robot name>`), its description when
/// the description itself ships, and its profile.
#[derive(Debug, PartialEq, Eq)]
pub struct Builtin {
    pub name: &'static str,
    pub urdf: Option<&'static str>,
    pub profile: &'static str,
}

/// Every built-in arm and profile.
pub const BUILTIN: &[Builtin] = &[
    Builtin {
        name: "oscar6",
        urdf: Some(include_str!("../../deploy/robots/oscar6.urdf")),
        profile: include_str!("../../deploy/robots/oscar6.toml"),
    },
    Builtin {
        name: "kuka_kr6",
        urdf: None,
        profile: include_str!("../../deploy/robots/kuka_kr6.toml"),
    },
    Builtin {
        name: "kuka_lbr_iiwa_14_r820",
        urdf: None,
        profile: include_str!("../../deploy/robots/kuka_lbr_iiwa_14_r820.toml"),
    },
    Builtin {
        name: "fanuc_lrmate200id",
        urdf: None,
        profile: include_str!("../../deploy/robots/fanuc_lrmate200id.toml"),
    },
];

/// The default arm.
pub const DEFAULT_ROBOT: &str = "oscar6";

/// The built-in entry of a robot name.
pub fn builtin(name: &str) -> Option<&'static Builtin> {
    BUILTIN.iter().find(|b| b.name == name)
}

/// Where a robot description comes from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RobotSource {
    /// A description shipped in the binary.
    Builtin(&'static str),
    /// A URDF file.
    File(PathBuf),
}

impl RobotSource {
    /// `oscar6` (a built-in arm) or a path to a URDF (it has a `/` or ends in `.urdf`).
    pub fn parse(s: &str) -> Result<Self, SimError> {
        let path = Path::new(s);
        if s.contains(std::path::MAIN_SEPARATOR) || s.contains('/') || s.ends_with(".urdf") {
            return Ok(Self::File(path.to_path_buf()));
        }
        match builtin(s) {
            Some(Builtin {
                name,
                urdf: Some(_),
                ..
            }) => Ok(Self::Builtin(name)),
            _ => Err(SimError::NoRobot {
                name: s.to_string(),
                builtin: BUILTIN
                    .iter()
                    .filter(|b| b.urdf.is_some())
                    .map(|b| b.name)
                    .collect::<Vec<_>>()
                    .join(", "),
            }),
        }
    }

    /// The description's text and the path errors name.
    pub fn read(&self) -> Result<(String, PathBuf), SimError> {
        match self {
            Self::Builtin(name) => {
                let text = builtin(name).and_then(|b| b.urdf).unwrap_or_default();
                Ok((text.to_string(), self.label()))
            }
            Self::File(path) => std::fs::read_to_string(path)
                .map(|t| (t, path.clone()))
                .map_err(|source| SimError::Io {
                    path: path.clone(),
                    source,
                }),
        }
    }

    /// How errors and reports name this description.
    pub fn label(&self) -> PathBuf {
        match self {
            Self::Builtin(name) => PathBuf::from(format!("<built-in {name}.urdf>")),
            Self::File(path) => path.clone(),
        }
    }
}

impl Default for RobotSource {
    fn default() -> Self {
        Self::Builtin(DEFAULT_ROBOT)
    }
}

impl fmt::Display for RobotSource {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Builtin(name) => f.write_str(name),
            Self::File(path) => write!(f, "{}", path.display()),
        }
    }
}

impl std::str::FromStr for RobotSource {
    type Err = SimError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::parse(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_built_in_and_paths_are_files() {
        assert_eq!(
            RobotSource::parse("oscar6").unwrap(),
            RobotSource::Builtin("oscar6")
        );
        assert_eq!(
            RobotSource::parse("arm.urdf").unwrap(),
            RobotSource::File("arm.urdf".into())
        );
        assert_eq!(
            RobotSource::parse("some/dir/arm").unwrap(),
            RobotSource::File("some/dir/arm".into())
        );
        // The KR6 ships a profile but not its description.
        let e = RobotSource::parse("kuka_kr6").unwrap_err().to_string();
        assert!(e.contains("kuka_kr6") && e.contains("oscar6"), "{e}");
    }

    #[test]
    fn every_builtin_profile_names_its_robot() {
        for b in BUILTIN {
            assert!(
                b.profile.contains(&format!("robot = \"{}\"", b.name)),
                "{}",
                b.name
            );
        }
    }
}
