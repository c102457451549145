//! A camera turn before the network works: the learner finds it by the steps gone askew of
//! the way to the centre, where the network is too young to be surprised by it.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use gannet::checked::NonNegative;
use gannet::config::{RunFile, SetupArg};
use gannet::lockstep;
use gannet::setup::{ControllerArg, Setup};
use gannet_experiment::report::{changes_found, ChangeFound};

/// Seed 2 over `goals` goals in lockstep, no oracle goals, the camera turned 45° from goal 31
/// (1-based) on; change detection by steps gone askew at `askew_deg` (0: off).
fn turned_early(goals: u32, askew_deg: f64) -> Vec<ChangeFound> {
    let mut run = RunFile {
        setup: SetupArg::Reach,
        seed: 2,
        ..RunFile::default()
    };
    run.reach.experiment.oracle_goals = 0;
    run.reach.learner.askew_deg = NonNegative::new(askew_deg).unwrap();
    let s = Setup::load(&run).unwrap();
    let services = s.services(ControllerArg::Learned);
    let records = lockstep::run(&s, services, s.experiment(goals, 30, 45.0), |_| {}).unwrap();
    changes_found(&records)
}

#[test]
fn a_turn_the_young_network_is_not_surprised_by_is_found_by_its_askew_steps() {
    // Seed 2's network does not yet work at goal 31 (it does from about goal 53).
    let found = turned_early(40, 30.0);
    assert!(
        found.len() == 1
            && (31..=33).contains(&found[0].world_from_goal)
            && found[0].seen_at_goal <= 37,
        "the turn is found within a few goals, and nothing before it: {found:?}"
    );
    // Without the askew steps the surprise alone does not find it.
    assert_eq!(turned_early(40, 0.0), vec![]);
}
