//! A first network whose moves all lie along one line: the samples its steps give lie along
//! it too, and the arm went on losing the object for hundreds of goals. The learner withholds
//! such a network and the controller explores until the samples' moves span every joint.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use gannet_schema::EndReason;
use gannet_tests::learned_reach;

#[test]
fn a_first_network_that_moves_along_one_line_is_explored_past_and_the_arm_learns() {
    // Seed 83's first network stepped along one line: 33 of goals 1-40 lost the object, and
    // step 2 over goals 31-40 was 170-300 mm.
    let records = learned_reach(83, 40);
    let lost = records.iter().filter(|r| r.end == EndReason::Lost).count();
    assert!(lost < 10, "{lost} of 40 goals lost the object");
    let last: f64 = records[30..].iter().map(|r| r.error_after(2)).sum::<f64>() / 10.0;
    assert!(last < 0.02, "step 2 over goals 31-40: {last} m");
}
