//! Helpers of the cross-service tests: the workspace root and a default setup.

use std::path::PathBuf;

use clap::Parser;

use gannet::setup::{Setup, Tuning};

/// The workspace root (tests run from their crate's folder).
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

#[derive(Debug, Parser)]
struct Defaults {
    #[command(flatten)]
    tuning: Tuning,
}

/// The tuning `gannet up` runs with by default.
pub fn default_tuning() -> Tuning {
    Defaults::parse_from(["gannet"]).tuning
}

/// The setup of a robot description under the workspace root, with default tuning.
pub fn setup(urdf: &str, seed: u64) -> Setup {
    std::env::set_current_dir(root()).expect("workspace root");
    Setup::load(&root().join(urdf), None, seed, default_tuning()).expect("robot loads")
}
