//! A first goal that saw little: the network fitted to its sample or two collapses (the
//! weight decay, strong for so few, shrinks every weight to nothing), and the learner trains
//! a new one instead of warm-starting from it, so the arm goes on moving and learning.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use gannet_tests::learned_reach;

#[test]
fn after_a_first_goal_of_one_sample_the_arm_still_moves_and_learns() {
    // Seed 39's first goal gives one sample; its network collapsed, and from then on every
    // step was zero: the hand never moved again.
    let records = learned_reach(39, 40);
    let moved = records[2..]
        .iter()
        .filter(|r| (r.error_after(1) - r.start_error_m).abs() > 1e-6)
        .count();
    assert!(moved >= 30, "the hand moved in {moved} of goals 3-40");
    // And it learns: the last goals end far nearer than the first.
    let last: f64 = records[30..].iter().map(|r| r.error_after(2)).sum::<f64>() / 10.0;
    assert!(last < 0.02, "step 2 over goals 31-40: {last} m");
}
