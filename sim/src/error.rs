//! Errors of the simulator's inputs: robot descriptions and profiles.

use std::path::PathBuf;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum SimError {
    #[error("cannot read {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: not a valid URDF: {detail}")]
    Urdf { path: PathBuf, detail: String },
    #[error("{path}: not a valid robot profile: {detail}")]
    ProfileSyntax { path: PathBuf, detail: String },
    #[error("{path}: {detail}")]
    Profile { path: PathBuf, detail: String },
    #[error("no robot profile for {urdf}: looked for {tried}")]
    NoProfile { urdf: PathBuf, tried: String },
    #[error("no built-in robot {name:?} (built in: {builtin}); a URDF file is given by its path, e.g. ./{name}.urdf")]
    NoRobot { name: String, builtin: String },
    #[error("scene: {0}")]
    Scene(String),
}
