//! A camera turn before the network works: the learner finds it by the steps gone askew of
//! the way to the centre, where the network is too young to be surprised by it, and, in a
//! world's first goals, by those goals fitting a turned camera better (from its second goal on).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use gannet::checked::{NonNegative, Ratio};
use gannet::config::{ReachLearner, RunFile, SetupArg};
use gannet::lockstep;
use gannet::setup::{ControllerArg, Setup};
use gannet_experiment::report::{changes_found, new_ground_at, ChangeFound};
use gannet_experiment::GoalRecord;

/// Seed `seed` over `goals` goals in lockstep, no oracle goals, the camera turned 45° from
/// goal `turn + 1` (1-based) on; change detection by steps gone askew of the usual at
/// `askew_deg`, off straight for long at `lasting_deg` and by first goals that fit a turn
/// better at `turned_ratio` (0: off); not by the image map.
fn turned_early(
    seed: u64,
    turn: u32,
    goals: u32,
    askew_deg: f64,
    lasting_deg: f64,
    turned_ratio: f64,
) -> Vec<ChangeFound> {
    changes_found(&turned_with(seed, turn, goals, |l| {
        l.askew_deg = NonNegative::new(askew_deg).unwrap();
        l.askew_lasting_deg = NonNegative::new(lasting_deg).unwrap();
        l.turned_ratio = Ratio::new(turned_ratio).unwrap();
        l.turned_map_deg = NonNegative::new(0.0).unwrap();
    }))
}

/// Seed `seed` over `goals` goals in lockstep, no oracle goals, the camera turned 45° from
/// goal `turn + 1` (1-based) on, the learner's settings the run file's defaults as `set`
/// leaves them: the goals' records.
fn turned_with(
    seed: u64,
    turn: u32,
    goals: u32,
    set: impl FnOnce(&mut ReachLearner),
) -> Vec<GoalRecord> {
    let mut run = RunFile {
        setup: SetupArg::Reach,
        seed,
        ..RunFile::default()
    };
    run.reach.experiment.oracle_goals = 0;
    set(&mut run.reach.learner);
    let s = Setup::load(&run).unwrap();
    let services = s.services(ControllerArg::Learned);
    lockstep::run(&s, services, s.experiment(goals, turn, 45.0), |_| {}).unwrap()
}

/// That `found` is one change, learning from a goal within `from` and seen by goal `seen_by`.
fn assert_found_once(found: &[ChangeFound], from: std::ops::RangeInclusive<u32>, seen_by: u32) {
    assert!(
        found.len() == 1
            && from.contains(&found[0].world_from_goal)
            && found[0].seen_at_goal <= seen_by,
        "one change, learning from a goal in {from:?}, seen by goal {seen_by}, and nothing \
         before it: {found:?}"
    );
}

#[test]
fn a_turn_the_young_network_is_not_surprised_by_is_found_by_its_askew_steps() {
    // Seed 2's network does not yet work at goal 31 (it does from about goal 53).
    // The turn is found within a few goals.
    assert_found_once(&turned_early(2, 30, 40, 30.0, 0.0, 0.0), 31..=33, 37);
    // Without the askew steps the surprise alone does not find it.
    assert_eq!(turned_early(2, 30, 40, 0.0, 0.0, 0.0), vec![]);
}

#[test]
fn a_turn_a_young_network_learns_around_is_found_by_its_steps_staying_askew() {
    // Seed 18 turned from goal 21: its young network scatters as widely as the turn and no
    // three goals stand out, but it keeps steering to one side.
    assert_eq!(turned_early(18, 20, 32, 30.0, 0.0, 0.0), vec![]);
    // The turn is found once the world is old enough.
    assert_found_once(&turned_early(18, 20, 32, 30.0, 15.0, 0.0), 21..=27, 32);
}

#[test]
fn a_turn_in_the_first_goals_is_found_by_those_goals_fitting_a_turned_camera_better() {
    // Seed 1 turned from goal 6: the old world is 5 goals, and the steps and the surprise
    // tell nothing.
    assert_eq!(turned_early(1, 5, 30, 30.0, 15.0, 0.0), vec![]);
    // At the world's 25th goal its first 5 fit a turned camera better than as seen.
    assert_found_once(&turned_early(1, 5, 30, 30.0, 15.0, 0.4), 6..=8, 30);
    // Without a turn, nothing.
    assert_eq!(turned_early(1, 5000, 32, 30.0, 15.0, 0.4), vec![]);
}

#[test]
fn a_turn_at_the_third_goal_is_found_at_an_early_split() {
    // Seed 10 turned from goal 3: the old world is 2 goals, too few for the later splits.
    assert_eq!(turned_early(10, 2, 30, 30.0, 15.0, 0.0), vec![]);
    // At the world's 25th goal a split 2 goals in fits a turn, and a network of all the
    // samples fits the first two goals far better turned than as seen.
    assert_found_once(&turned_early(10, 2, 30, 30.0, 15.0, 0.4), 3..=4, 30);
    // Without a turn, nothing.
    assert_eq!(turned_early(10, 5000, 32, 30.0, 15.0, 0.4), vec![]);
}

#[test]
fn an_early_split_is_weighed_again_when_the_new_world_is_better_known() {
    // Seed 14 turned from goal 3: at the world's 25th and 30th goals no split passes; at its
    // 35th the network of the goals after the split knows enough of the new world.
    assert_found_once(&turned_early(14, 2, 40, 30.0, 15.0, 0.4), 3..=4, 40);
    assert_eq!(turned_early(14, 2, 34, 30.0, 15.0, 0.4), vec![]);
}

#[test]
fn a_turn_at_goal_5_no_network_test_tells_is_found_by_the_image_map() {
    // Seed 9 turned from goal 5: neither network test passes at any early split, and the
    // samples of goals 1-4 stayed, misleading the network to goal 100. Against the image map
    // of goals 5-25, 37 of their 50 samples moved the image turned by -56° give or take 20°.
    assert_found_once(&changes_found(&turned_with(9, 4, 30, |_| {})), 5..=5, 27);
    let off = turned_with(9, 4, 30, |l| {
        l.turned_map_deg = NonNegative::new(0.0).unwrap()
    });
    assert_eq!(changes_found(&off), vec![]);
}

#[test]
fn two_surprising_goals_no_turn_explains_are_new_ground_not_a_change() {
    // Seed 40 turned from goal 4: found at an early split at goal 27, which walks on to goal 5,
    // one past the turn (goal 4's samples, against the image map, moved the image as the old
    // world's did). Its network then fits the new world well, and goals 43 and 44 go into
    // ground it has not seen: they surprise it as much as a turn would, but their samples fit
    // no turned camera better.
    let records = turned_with(40, 3, 50, |_| {});
    let found = changes_found(&records);
    assert_found_once(&found, 4..=5, 30);
    // The records say so: a surprise taken for new ground, seen once the pair's second goal
    // has ended.
    let new_ground = new_ground_at(&records);
    assert!(
        new_ground.len() == 1 && (44..=46).contains(&new_ground[0]),
        "{new_ground:?}"
    );
    // Taking any surprising pair for a change forgets the world for those two goals.
    let records = turned_with(40, 3, 50, |l| l.surprise_turned = Ratio::new(0.0).unwrap());
    let any = changes_found(&records);
    assert!(
        any.len() == 2 && any[0] == found[0] && any[1].world_from_goal > 40,
        "{any:?}"
    );
    assert_eq!(new_ground_at(&records), Vec::<u32>::new());
}
