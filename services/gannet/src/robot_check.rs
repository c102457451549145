//! `gannet check`: loads the arm and its profile as `gannet up` would and reports what
//! [`gannet_experiment::robot_check`] finds, with what to change; `gannet up` runs a smaller
//! check at start and warns in one line.

use anyhow::{bail, Result};

use gannet_experiment::robot_check::{check_robot, RobotCheck};

use crate::config::RunArgs;
use crate::setup::Setup;

#[derive(Debug, Clone, clap::Args)]
pub struct CheckArgs {
    #[command(flatten)]
    pub run: RunArgs,
    /// Tries at a goal's start pose and target, as a run draws them.
    #[arg(long, value_name = "N", default_value_t = 2000)]
    pub tries: u32,
    /// Moves from a start to its grasp point played in the simulator, to measure the wrist.
    #[arg(long, value_name = "N", default_value_t = 40)]
    pub moves: u32,
}

/// The seed of the check's own draws, apart from any run's.
const SEED: u64 = 0xc4ec;

/// Runs the check and prints the table and what to change; fails when no goal can start.
pub fn check(a: CheckArgs) -> Result<()> {
    let run = a.run.run_file()?;
    let setup = Setup::load(&run)?;
    let c = check_robot(
        &setup.model,
        &setup.profile,
        &setup.spec,
        (a.tries.max(1), a.moves),
        SEED,
    );
    print!("{}", c.table());
    let findings = c.findings(&setup.profile);
    if findings.is_empty() {
        println!("nothing to change");
    }
    for f in &findings {
        println!("- {f}");
    }
    if c.accepted == 0 {
        bail!("no goal can start with this robot and profile");
    }
    Ok(())
}

/// The check `gannet up` runs at start: small, and one line of warning when something is off.
pub fn quick(setup: &Setup) -> (RobotCheck, Option<String>) {
    let c = check_robot(&setup.model, &setup.profile, &setup.spec, (200, 6), SEED);
    let line = c
        .brief()
        .map(|b| format!("robot check: {b} (`gannet check` for the whole report)"));
    (c, line)
}
