//! The image moving askew: a sign of a changed world that needs no grown network.
//!
//! Every Setup I goal asks for the object at the image centre, so each step the controller
//! takes is meant to move the object's image toward the centre. How far off that way the image
//! went is the step's angle: the signed angle, in degrees, from the way to the centre to the
//! way the image moved. When the camera has turned about its axis, every step goes off by
//! about the turn, and in the same sense. A young network errs too, but its errors scatter
//! to both sides, and as it learns they shrink; a turn is a lasting shift of all of them.
//!
//! So a goal's angles are compared with the usual: the median angle of the recent goals
//! before it. The goals are askew when, for [`ASKEW_GOALS`] goals in a row, the median of
//! their angles together is more than the threshold away from the usual and more than
//! [`ASKEW_SPREAD`] times the usual spread, and each of them on its own lies more than
//! [`ASKEW_EACH_DEG`] off the usual, to the same side. This catches a turn before the network
//! works well enough to be surprised by it ([`crate::change`]). The usual must itself lie
//! within the threshold of straight: a young network whose goals all go far to one side has
//! not settled, and its steps turning straight are it learning, not the world changing.
//!
//! A network that is still young when the camera turns may scatter as widely as the turn,
//! and learn so fast from the new world's first goals that no three goals in a row stand out.
//! It then learns from both worlds at once and keeps steering to one side of the way to the
//! centre, where a network of one world, young or not, errs to both sides about it. So the
//! image also moves askew when, over the last [`LASTING_GOALS`] goals, the median of all
//! their step angles lies more than a threshold off straight ([`AskewHistory::lasting`]).

use serde::{Deserialize, Serialize};

use gannet_schema::Observation;

/// Steps that start nearer the centre than this (pixels) are not judged: the way to the
/// centre is too uncertain.
pub const MIN_OFF_CENTRE_PX: f64 = 5.0;

/// Steps that move the image less than this (pixels) are not judged: their way is noise.
pub const MIN_MOVE_PX: f64 = 1.0;

/// Goals in a row whose angles must all lie off the usual.
pub const ASKEW_GOALS: usize = 3;

/// Goals before those whose angles make the usual, at most.
pub const USUAL_ASKEW_GOALS: usize = 10;

/// Goals the usual needs at least. A network of a few goals steers wildly; by the time it
/// has judged 8 goals its scatter has mostly settled.
pub const USUAL_ASKEW_MIN: usize = 8;

/// Steps judged that each of the [`ASKEW_GOALS`] goals needs at least.
pub const MIN_STEPS: usize = 2;

/// How many times the usual spread (the median absolute deviation of the recent goals'
/// median angles) the shift must be.
pub const ASKEW_SPREAD: f64 = 2.0;

/// How far off the usual (degrees) each goal's median angle must lie.
pub const ASKEW_EACH_DEG: f64 = 10.0;

/// Goals (with steps judged) over which a lasting askew is judged.
pub const LASTING_GOALS: usize = 12;

/// Goals of a world (from the start or the last change) before a lasting askew is judged: a
/// network's first goals steer wildly, at times to one side for many goals in a row.
pub const LASTING_AFTER: u32 = 28;

/// Goals whose samples are kept when a lasting askew tells a change: the one that tells it and
/// those just before. The median crosses the threshold only once most of the goals it is taken
/// over are askew, so the change lies further back than the first of them; the new world's
/// goals forgotten with the old are few. Counted by goal number, not by goals with steps
/// judged: a network that often loses the object judges few, and the oldest of its last few
/// may be of the old world.
pub const LASTING_KEEP: usize = 4;

/// The angles of the steps of one goal: from each settled frame to the next one (both
/// `frames`, in order), the signed angle in degrees (counter-clockwise in image coordinates
/// positive) from the way to the centre to the way the image moved.
pub fn step_angles(frames: &[&Observation]) -> Vec<f64> {
    let settled: Vec<&Observation> = frames.iter().copied().filter(|o| o.settled).collect();
    settled
        .windows(2)
        .filter_map(|w| {
            let (a, b) = (&w[0].xi, &w[1].xi);
            let (wx, wy) = (-a.x_px, -a.y_px);
            let (mx, my) = (b.x_px - a.x_px, b.y_px - a.y_px);
            // (Also false for a feature that is not a number.)
            let judged = wx.hypot(wy) >= MIN_OFF_CENTRE_PX && mx.hypot(my) >= MIN_MOVE_PX;
            judged.then(|| (wx * my - wy * mx).atan2(wx * mx + wy * my).to_degrees())
        })
        .collect()
}

/// `deg` wrapped into [−180°, 180°).
pub(crate) fn wrapped(deg: f64) -> f64 {
    (deg + 180.0).rem_euclid(360.0) - 180.0
}

/// The median of `v` (not empty).
pub fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

/// The angles of the recent goals that had any, oldest first.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct AskewHistory {
    /// (goal, its step angles), at most [`ASKEW_GOALS`] + [`USUAL_ASKEW_GOALS`] (and at least
    /// [`LASTING_GOALS`]).
    pub goals: Vec<(u32, Vec<f64>)>,
}

impl AskewHistory {
    /// Goal `goal`'s step angles come in; when the last goals are askew of the usual by more
    /// than `threshold_deg` (0: never), and the usual itself lies within `threshold_deg` of
    /// straight, returns the first of them and how far askew they are (degrees).
    pub fn observe(
        &mut self,
        threshold_deg: f64,
        goal: u32,
        angles: Vec<f64>,
    ) -> Option<(u32, f64)> {
        if angles.is_empty() {
            return None;
        }
        self.goals.push((goal, angles));
        let keep = (ASKEW_GOALS + USUAL_ASKEW_GOALS).max(LASTING_GOALS);
        if self.goals.len() > keep {
            self.goals.remove(0);
        }
        if threshold_deg <= 0.0 || self.goals.len() < ASKEW_GOALS + USUAL_ASKEW_MIN {
            return None;
        }
        let (usual, recent) = self.goals.split_at(self.goals.len() - ASKEW_GOALS);
        if recent.iter().any(|(_, a)| a.len() < MIN_STEPS) {
            return None;
        }
        let medians: Vec<f64> = usual.iter().map(|(_, a)| median(a)).collect();
        let base = median(&medians);
        if base.abs() > threshold_deg {
            // A usual itself that far off straight is a network not yet settled (module doc).
            return None;
        }
        let offs: Vec<f64> = medians.iter().map(|m| wrapped(m - base).abs()).collect();
        let spread = median(&offs);
        let pooled: Vec<f64> = recent.iter().flat_map(|(_, a)| a.iter().copied()).collect();
        let shift = wrapped(median(&pooled) - base);
        let each_off = recent.iter().all(|(_, a)| {
            let off = wrapped(median(a) - base);
            off.abs() > ASKEW_EACH_DEG && off.signum() == shift.signum()
        });
        (shift.abs() > threshold_deg && shift.abs() > ASKEW_SPREAD * spread && each_off)
            .then(|| (recent[0].0, shift))
    }

    /// Whether the image has moved askew for long: at `age` goals into the world (from the
    /// start or the last change, at least [`LASTING_AFTER`]), the median of the step angles
    /// of the last [`LASTING_GOALS`] goals lies more than `threshold_deg` (0: never) off
    /// straight. Returns the first goal to keep ([`LASTING_KEEP`] − 1 before the last goal
    /// judged) and the median.
    pub fn lasting(&self, threshold_deg: f64, age: u32) -> Option<(u32, f64)> {
        if threshold_deg <= 0.0 || age < LASTING_AFTER || self.goals.len() < LASTING_GOALS {
            return None;
        }
        let last = &self.goals[self.goals.len() - LASTING_GOALS..];
        let pooled: Vec<f64> = last.iter().flat_map(|(_, a)| a.iter().copied()).collect();
        let off = median(&pooled);
        let from = last[LASTING_GOALS - 1]
            .0
            .saturating_sub(LASTING_KEEP as u32 - 1);
        (off.abs() > threshold_deg).then_some((from, off))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::interpolation::tests::view;

    fn frame(x: f64, y: f64, settled: bool) -> Observation {
        Observation {
            settled,
            ..view(x, y, 100.0)
        }
    }

    #[test]
    fn a_step_straight_to_the_centre_has_no_angle_and_a_turned_one_has_the_turn() {
        // From (100, 0) straight to (50, 0), a frame during the move between; then from
        // (50, 0), whose way to the centre is (−50, 0), the image moves by (−20, −20): 45°
        // off it, positive from −x toward −y.
        let f = [
            frame(100.0, 0.0, true),
            frame(70.0, 0.0, false),
            frame(50.0, 0.0, true),
            frame(30.0, -20.0, true),
        ];
        let refs: Vec<&Observation> = f.iter().collect();
        let a = step_angles(&refs);
        assert_eq!(a.len(), 2, "{a:?}");
        assert!(a[0].abs() < 1e-9, "{a:?}");
        assert!((a[1] - 45.0).abs() < 1e-9, "{a:?}");
    }

    #[test]
    fn steps_near_the_centre_or_that_barely_move_are_not_judged() {
        let f = [
            frame(3.0, 0.0, true),
            frame(40.0, 0.0, true),
            frame(40.5, 0.0, true),
            frame(20.0, 0.0, false),
        ];
        let refs: Vec<&Observation> = f.iter().collect();
        // 3 px off the centre; then a move of 0.5 px; the last frame did not settle.
        assert_eq!(step_angles(&refs), Vec::<f64>::new());
        let f = [frame(f64::NAN, 0.0, true), frame(40.0, 0.0, true)];
        let refs: Vec<&Observation> = f.iter().collect();
        assert_eq!(step_angles(&refs), Vec::<f64>::new());
    }

    /// A history of `goals` goals from goal 1 on, two steps a goal, whose angles scatter
    /// over ±`scatter`° about none (their spread: half of it).
    fn scattered(goals: u32, scatter: f64) -> AskewHistory {
        let mut h = AskewHistory::default();
        for g in 1..=goals {
            let a = scatter * (f64::from(g * 3 % 5) - 2.0) / 2.0;
            assert_eq!(h.observe(30.0, g, vec![a, a]), None);
        }
        h
    }

    #[test]
    fn goals_in_a_row_askew_to_one_side_are_a_change_from_the_first_of_them() {
        let mut h = scattered(10, 5.0);
        // Two goals askew are not enough...
        assert_eq!(h.observe(30.0, 11, vec![-45.0, -40.0, -50.0]), None);
        assert_eq!(h.observe(30.0, 12, vec![-45.0, -30.0]), None);
        // ...the third is.
        assert_eq!(h.observe(30.0, 13, vec![-60.0, -35.0]), Some((11, -45.0)));
    }

    #[test]
    fn a_large_scatter_to_both_sides_is_not_askew() {
        // A young network: its goals go 60° off, now to one side, now to the other.
        let mut h = scattered(10, 60.0);
        for g in 11..40 {
            let side = if g % 2 == 0 { 1.0 } else { -1.0 };
            assert_eq!(h.observe(30.0, g, vec![side * 60.0, side * 50.0]), None);
        }
        // Askew by 45°, within twice the usual spread (30°): not a change either.
        let mut h = scattered(10, 60.0);
        for g in 11..14 {
            assert_eq!(h.observe(30.0, g, vec![45.0, 45.0]), None);
        }
    }

    #[test]
    fn askew_needs_its_threshold_each_goal_off_to_the_same_side_and_two_steps_each() {
        // Under the threshold.
        let mut h = scattered(10, 2.0);
        for g in 11..14 {
            assert_eq!(h.observe(30.0, g, vec![25.0, 25.0]), None);
        }
        // One goal of the three on the other side.
        let mut h = scattered(10, 2.0);
        assert_eq!(h.observe(30.0, 11, vec![45.0, 45.0]), None);
        assert_eq!(h.observe(30.0, 12, vec![-15.0, -15.0]), None);
        assert_eq!(h.observe(30.0, 13, vec![45.0, 45.0]), None);
        // A goal of one step.
        let mut h = scattered(10, 2.0);
        assert_eq!(h.observe(30.0, 11, vec![45.0, 45.0]), None);
        assert_eq!(h.observe(30.0, 12, vec![45.0]), None);
        assert_eq!(h.observe(30.0, 13, vec![45.0, 45.0]), None);
        // Off (0).
        let mut h = scattered(10, 2.0);
        for g in 11..14 {
            assert_eq!(h.observe(0.0, g, vec![45.0, 45.0]), None);
        }
        // Too few goals before for a usual.
        let mut h = scattered(USUAL_ASKEW_MIN as u32 - 1, 2.0);
        for g in 11..14 {
            assert_eq!(h.observe(30.0, g, vec![45.0, 45.0]), None);
        }
        // Goals without steps judged are not counted.
        let mut h = scattered(10, 2.0);
        assert_eq!(h.observe(30.0, 11, vec![45.0, 45.0]), None);
        assert_eq!(h.observe(30.0, 12, vec![]), None);
        assert_eq!(h.observe(30.0, 13, vec![45.0, 45.0]), None);
        assert_eq!(h.observe(30.0, 14, vec![45.0, 45.0]), Some((11, 45.0)));
    }

    /// A history of goals 1 to `goals`, each of whose two steps goes `deg` off straight.
    fn steady(goals: u32, deg: f64) -> AskewHistory {
        let mut h = AskewHistory::default();
        for g in 1..=goals {
            assert_eq!(h.observe(0.0, g, vec![deg, deg]), None);
        }
        h
    }

    #[test]
    fn steps_askew_to_one_side_for_many_goals_are_a_change_keeping_the_last_few() {
        let h = steady(20, -20.0);
        // Goals 9..=20 are the last 12; the last 4 are kept.
        let (from, off) = h.lasting(15.0, LASTING_AFTER).unwrap();
        assert_eq!(from, 20 - LASTING_KEEP as u32 + 1);
        assert!((off + 20.0).abs() < 1e-9, "{off}");
        // Under the threshold; off (0); a world too young.
        assert_eq!(h.lasting(25.0, LASTING_AFTER), None);
        assert_eq!(h.lasting(0.0, LASTING_AFTER), None);
        assert_eq!(h.lasting(15.0, LASTING_AFTER - 1), None);
        // Too few goals.
        let h = steady(LASTING_GOALS as u32 - 1, -20.0);
        assert_eq!(h.lasting(15.0, LASTING_AFTER), None);
        // Goals without steps judged count toward the goals kept, not toward the median.
        let mut h = AskewHistory::default();
        for g in 1..=30 {
            let angles = if g % 3 == 0 { vec![-20.0] } else { vec![] };
            assert_eq!(h.observe(0.0, g, angles), None);
        }
        assert_eq!(h.lasting(15.0, LASTING_AFTER), None, "only 10 goals judged");
        for g in 31..=36 {
            let angles = if g % 3 == 0 { vec![-20.0] } else { vec![] };
            assert_eq!(h.observe(0.0, g, angles), None);
        }
        let (from, _) = h.lasting(15.0, LASTING_AFTER).unwrap();
        assert_eq!(from, 36 - LASTING_KEEP as u32 + 1);
    }

    #[test]
    fn a_wide_scatter_about_straight_does_not_last_askew() {
        // A young network 60° off, now to one side, now to the other; and one mostly on one
        // side but by less than the threshold.
        let h = scattered(20, 60.0);
        assert_eq!(h.lasting(15.0, LASTING_AFTER), None);
        let mut h = AskewHistory::default();
        for g in 1..=20 {
            let a = if g % 3 == 0 { 40.0 } else { -10.0 };
            assert_eq!(h.observe(0.0, g, vec![a, -a / 4.0, a]), None);
        }
        assert_eq!(h.lasting(15.0, LASTING_AFTER), None);
    }

    #[test]
    fn steps_going_straight_after_a_usual_itself_askew_are_not_a_change() {
        // A network that has not settled: its goals go 60° off, give or take 5°; then it
        // learns to steer straight. The shift is as large as a turn's, but the usual was
        // askew by more than the threshold.
        let mut h = AskewHistory::default();
        for g in 1..=10 {
            let a = 60.0 + 5.0 * (f64::from(g * 3 % 5) - 2.0) / 2.0;
            assert_eq!(h.observe(30.0, g, vec![a, a]), None);
        }
        for g in 11..14 {
            assert_eq!(h.observe(30.0, g, vec![0.0, 2.0]), None);
        }
        // Usually 25° off, within the threshold, and now 25° off to the other side: askew.
        let mut h = AskewHistory::default();
        for g in 1..=10 {
            assert_eq!(h.observe(30.0, g, vec![25.0, 25.0]), None);
        }
        assert_eq!(h.observe(30.0, 11, vec![-25.0, -25.0]), None);
        assert_eq!(h.observe(30.0, 12, vec![-25.0, -25.0]), None);
        let (from, shift) = h.observe(30.0, 13, vec![-25.0, -25.0]).unwrap();
        assert_eq!(from, 11);
        assert!((shift + 50.0).abs() < 1e-9, "{shift}");
    }

    #[test]
    fn angles_are_told_apart_the_short_way_round() {
        // 170° and −170° are 20° apart, not 340°.
        assert!((wrapped(-170.0 - 170.0) - 20.0).abs() < 1e-9);
        assert!((wrapped(170.0 + 170.0) + 20.0).abs() < 1e-9);
        // Usually −25°, now 160°: 175° the short way round, across ±180°, not 185° back.
        let mut h = AskewHistory::default();
        for g in 1..=10 {
            assert_eq!(h.observe(30.0, g, vec![-25.0, -25.0]), None);
        }
        assert_eq!(h.observe(30.0, 11, vec![160.0, 160.0]), None);
        assert_eq!(h.observe(30.0, 12, vec![160.0, 160.0]), None);
        let (from, shift) = h.observe(30.0, 13, vec![160.0, 160.0]).unwrap();
        assert_eq!(from, 11);
        assert!((shift + 175.0).abs() < 1e-9, "{shift}");
    }
}
