//! Change detection: the world has changed (a camera turned) when the network is surprised by
//! the samples of two goals in a row, each far more than it usually is by a new goal's
//! samples; the samples of the goals before those two are then forgotten.
//!
//! A goal's surprise is measured twice, both over the network's error on its training set:
//! its mean error on the goal's samples, and the error of the goal's median sample. A goal
//! is surprising when both are above their thresholds times the usual. The mean alone also
//! rises when a few samples fall where the network has not been (novelty: a large move from
//! an unusual start); a changed world makes most samples wrong, which the median tells.
//!
//! How surprised the network usually is, is the median over the last [`USUAL_GOALS`] goals. A
//! young network is surprised by much: it has not yet seen most of what a goal brings. So the
//! measure is relative, and needs no settling time: a change can be told from the moment
//! [`USUAL_MIN`] goals have been judged, and after a change the count starts again (and no
//! other change is told for [`QUIET_AFTER_CHANGE`] goals). One surprising goal alone is taken
//! for an outlier.
//!
//! A network that fits its world well is usually surprised by very little, and two goals in
//! a row into ground it has not seen can surprise it as much as a turned camera. A turn has a
//! mark of its own: the two goals' samples, turned back about the image centre, fit the
//! network that was surprised far better than as seen; new ground fits no turn better. So a
//! surprise tells a change only when the pair fits a turn better
//! ([`Thresholds::surprise_turned`]); a pair that fits none is new ground, counted
//! ([`ChangeDetector::new_ground`]) and learnt.
//!
//! A network too young to be surprised by a changed world still shows it in how the image
//! moves: the steps of the goals since go askew of the way to the centre ([`crate::askew`]).
//! That is a change too, from the first askew goal on.
//!
//! A camera turned within a world's first few goals hides from all of these: the young
//! network learns around it. Then the world's first goals fit a turned camera better
//! ([`crate::turned`]); that sign is weighed by the retrainer, which holds the samples, and
//! told to [`ChangeDetector::observe_with`].

use serde::{Deserialize, Serialize};

use crate::askew::{median, AskewHistory};

/// Goals over which the usual surprise is the median.
pub const USUAL_GOALS: usize = 10;

/// Goals judged (since the start or the last change) before a change can be told.
pub const USUAL_MIN: usize = 5;

/// Goals from a change during which no other is told. The network of the new world is young
/// again and meets much of the world anew: a few goals of large moves into parts it has not
/// seen since the change surprise it as much as the change did.
pub const QUIET_AFTER_CHANGE: u32 = 20;

/// How much a goal surprised the network.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Surprise {
    /// The mean error on the goal's samples over the error on the training set.
    pub mean: f64,
    /// The median sample's error over the error on the training set.
    pub median: f64,
}

/// How many times its usual each measure of [`Surprise`] must be for a surprising goal; a
/// threshold of 0 leaves its measure out, and `mean` and `median` both at 0 turn detection
/// off.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Thresholds {
    pub mean: f64,
    pub median: f64,
    /// A goal whose median sample alone is this many times its usual surprises whatever its
    /// mean (0: never).
    pub median_alone: f64,
    /// How far (degrees) the steps of goals in a row must go askew of the usual to tell a
    /// change ([`crate::askew`]; 0: never).
    pub askew_deg: f64,
    /// How far (degrees) off straight the steps of many goals must go to tell a change
    /// ([`crate::askew::AskewHistory::lasting`]; 0: never).
    pub askew_lasting_deg: f64,
    /// How much better (the ratio of median costs) a world's first goals must fit a turned
    /// camera to tell a change ([`crate::turned`]; 0: never).
    pub turned_ratio: f64,
    /// Where no split passes [`Self::turned_ratio`], the looser ratio the latest split that
    /// passes must be below ([`crate::turned::weigh`]; 0 or below `turned_ratio`: none).
    pub turned_ratio_loose: f64,
    /// The least turn (degrees) the goals of a world before a split must agree on against
    /// the image map of the goals after it, when no network tells them
    /// ([`crate::turned::by_image_map`]; an early split and one of a world a change began
    /// need [`crate::turned::STRICT_MAP_DEG`] too; 0: never).
    pub turned_map_deg: f64,
    /// How much better (the ratio of median costs) the samples of two surprising goals in a
    /// row must fit the network they surprised, seen through a turned camera, for the
    /// surprise to tell a change ([`crate::turned::best_turn`]; 0: any such pair tells one).
    pub surprise_turned: f64,
}

/// What the detector remembers.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ChangeDetector {
    /// The first goal whose samples are kept (moves when a change is detected).
    pub since_goal: u32,
    /// Changes detected so far.
    pub changes: u32,
    /// Goals in a row whose samples surprised the network.
    pub surprised_in_a_row: u32,
    /// The surprise of the last goals judged, oldest first, at most [`USUAL_GOALS`].
    pub recent: Vec<Surprise>,
    /// The step angles of the last goals ([`crate::askew`]).
    pub askew: AskewHistory,
    /// Pairs of surprising goals in a row not taken for a change: no turned camera explained
    /// them ([`Thresholds::surprise_turned`]).
    pub new_ground: u32,
}

impl ChangeDetector {
    /// How surprised the network usually is by a new goal: the median of the recent goals;
    /// `None` while fewer than [`USUAL_MIN`] have been judged.
    pub fn usual(&self) -> Option<Surprise> {
        if self.recent.len() < USUAL_MIN {
            return None;
        }
        Some(Surprise {
            mean: median(&self.recent.iter().map(|s| s.mean).collect::<Vec<_>>()),
            median: median(&self.recent.iter().map(|s| s.median).collect::<Vec<_>>()),
        })
    }

    /// Goal `goal` surprised the network by `surprise` (a mean of 0: no network yet, not
    /// judged), and its steps went off the way to the centre by `angles`
    /// ([`crate::askew::step_angles`]). Returns the goal from which samples are kept when
    /// this is a change, `None` otherwise. When several signs tell a change at once, the
    /// latest of the goals they would keep from is taken: what only one of them counts as
    /// the new world may still be the old.
    pub fn observe(
        &mut self,
        t: Thresholds,
        goal: u32,
        surprise: Surprise,
        angles: Vec<f64>,
    ) -> Option<u32> {
        self.observe_with(t, goal, surprise, angles, None, || None)
    }

    /// [`ChangeDetector::observe`], with the goal from which the world's first goals were
    /// found to fit a turned camera better ([`crate::turned`]), if they were: a fourth sign,
    /// weighed outside the detector (it needs the samples and a network trained on them);
    /// and `pair_turn`, asked only when this goal is the second surprising one in a row: how
    /// much better the samples of the two fit the network they surprised under their best
    /// turn than as seen (the ratio of median costs; `None`: not weighed, as for too few
    /// samples).
    pub fn observe_with(
        &mut self,
        t: Thresholds,
        goal: u32,
        surprise: Surprise,
        angles: Vec<f64>,
        turned: Option<u32>,
        pair_turn: impl FnOnce() -> Option<f64>,
    ) -> Option<u32> {
        let quiet = self.changes > 0 && goal < self.since_goal + QUIET_AFTER_CHANGE;
        let (askew_deg, lasting_deg) = if quiet {
            (0.0, 0.0)
        } else {
            (t.askew_deg, t.askew_lasting_deg)
        };
        let judged = !angles.is_empty();
        let askew = self.askew.observe(askew_deg, goal, angles);
        if let Some((from, shift_deg)) = askew {
            tracing::info!(
                goal,
                from,
                shift_deg,
                "learner: the image moves askew of the way to the centre"
            );
        }
        let age = goal.saturating_sub(self.since_goal);
        let lasting = if judged {
            self.askew.lasting(lasting_deg, age)
        } else {
            None
        };
        if let Some((from, off_deg)) = lasting {
            tracing::info!(
                goal,
                from,
                off_deg,
                "learner: the image keeps moving askew of the way to the centre"
            );
        }
        let surprised = self.surprised(t, quiet, goal, surprise, pair_turn);
        // Weighed by the retrainer under its own thresholds (`turned_ratio`, `turned_map_deg`).
        let turned = turned.filter(|_| !quiet);
        let from = askew
            .map(|(from, _)| from)
            .max(lasting.map(|(from, _)| from))
            .max(surprised)
            .max(turned)?;
        Some(self.change_from(from))
    }

    /// The surprise's part: the goal to keep from when this goal is the second surprising
    /// one in a row and a turned camera explains the two.
    fn surprised(
        &mut self,
        t: Thresholds,
        quiet: bool,
        goal: u32,
        surprise: Surprise,
        pair_turn: impl FnOnce() -> Option<f64>,
    ) -> Option<u32> {
        let Surprise { mean, median } = surprise;
        if !(mean > 0.0 && mean.is_finite() && median >= 0.0 && median.is_finite()) {
            self.surprised_in_a_row = 0;
            return None;
        }
        let above = |v: f64, threshold: f64, usual: f64| {
            threshold <= 0.0 || v > threshold * usual.max(f64::MIN_POSITIVE)
        };
        let surprising = (t.mean > 0.0 || t.median > 0.0)
            && !quiet
            && self.usual().is_some_and(|u| {
                (above(surprise.mean, t.mean, u.mean) && above(surprise.median, t.median, u.median))
                    || (t.median_alone > 0.0 && above(surprise.median, t.median_alone, u.median))
            });
        self.recent.push(surprise);
        if self.recent.len() > USUAL_GOALS {
            self.recent.remove(0);
        }
        self.surprised_in_a_row = if surprising {
            self.surprised_in_a_row + 1
        } else {
            0
        };
        if self.surprised_in_a_row < 2 {
            return None;
        }
        if t.surprise_turned > 0.0 {
            if let Some(ratio) = pair_turn().filter(|r| !(*r < t.surprise_turned)) {
                // New ground: the goal before joins the others, this one may start a pair.
                tracing::info!(
                    goal,
                    ratio,
                    "learner: two goals surprised the network, but no turned camera explains \
                     them: new ground, not a change"
                );
                self.new_ground += 1;
                self.surprised_in_a_row = 1;
                return None;
            }
        }
        Some(goal.saturating_sub(1))
    }

    /// A change: samples are kept from goal `from` on, and both measures start again.
    fn change_from(&mut self, from: u32) -> u32 {
        self.since_goal = from;
        self.surprised_in_a_row = 0;
        self.recent.clear();
        self.askew = AskewHistory::default();
        self.changes += 1;
        from
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const T: Thresholds = Thresholds {
        mean: 50.0,
        median: 0.0,
        median_alone: 0.0,
        askew_deg: 0.0,
        askew_lasting_deg: 0.0,
        turned_ratio: 0.0,
        turned_ratio_loose: 0.0,
        turned_map_deg: 0.0,
        surprise_turned: 0.0,
    };

    /// A surprise whose mean and median are the same.
    fn s(v: f64) -> Surprise {
        Surprise { mean: v, median: v }
    }

    /// A detector that has judged `goals` goals from goal 0 on, each surprising by `v`.
    fn judged(goals: u32, v: f64) -> ChangeDetector {
        let mut d = ChangeDetector::default();
        for g in 0..goals {
            assert_eq!(d.observe(T, g, s(v), vec![]), None);
        }
        d
    }

    #[test]
    fn two_goals_in_a_row_far_above_the_usual_surprise_are_a_change() {
        let mut d = judged(10, 0.2);
        assert_eq!(d.usual(), Some(s(0.2)));
        // One surprising goal is an outlier.
        assert_eq!(d.observe(T, 10, s(100.0), vec![]), None);
        assert_eq!(d.observe(T, 11, s(0.3), vec![]), None);
        // Two in a row: forget before the first of them.
        assert_eq!(d.observe(T, 12, s(100.0), vec![]), None);
        assert_eq!(d.observe(T, 13, s(100.0), vec![]), Some(12));
        assert_eq!((d.since_goal, d.changes), (12, 1));
        // The count starts again: the network of the new world is judged afresh.
        assert_eq!(d.usual(), None);
    }

    #[test]
    fn the_measure_is_relative_to_how_surprised_the_network_usually_is() {
        // A young network, usually surprised 20-fold: 100 is not a change...
        let mut young = judged(6, 20.0);
        assert_eq!(young.observe(T, 6, s(100.0), vec![]), None);
        assert_eq!(young.observe(T, 7, s(100.0), vec![]), None);
        // ...but for one that has learnt (usually 0.5), far smaller surprises are.
        let mut learnt = judged(6, 0.5);
        assert_eq!(learnt.observe(T, 6, s(30.0), vec![]), None);
        assert_eq!(learnt.observe(T, 7, s(30.0), vec![]), Some(6));
    }

    #[test]
    fn a_change_can_be_told_early_but_not_before_the_usual_is_known() {
        // Fewer than USUAL_MIN goals judged: never.
        let mut d = judged(USUAL_MIN as u32 - 2, 0.1);
        assert_eq!(d.observe(T, 3, s(1e6), vec![]), None);
        assert_eq!(d.observe(T, 4, s(1e6), vec![]), None);
        // Goals without a network are not judged and break a run.
        let mut d = judged(USUAL_MIN as u32, 0.1);
        assert_eq!(d.observe(T, 5, s(1e6), vec![]), None);
        assert_eq!(d.observe(T, 6, s(0.0), vec![]), None);
        assert_eq!(d.observe(T, 7, s(1e6), vec![]), None);
        assert_eq!(d.observe(T, 8, s(1e6), vec![]), Some(7));
        // Off.
        let mut off = judged(10, 0.1);
        for g in 10..20 {
            assert_eq!(
                off.observe(
                    Thresholds {
                        mean: 0.0,
                        median: 0.0,
                        median_alone: 0.0,
                        askew_deg: 0.0,
                        askew_lasting_deg: 0.0,
                        turned_ratio: 0.0,
                        turned_ratio_loose: 0.0,
                        turned_map_deg: 0.0,
                        surprise_turned: 0.0,
                    },
                    g,
                    s(1e9),
                    vec![],
                ),
                None
            );
        }
    }

    #[test]
    fn a_goal_surprises_only_when_its_median_sample_does_too() {
        let t = Thresholds {
            mean: 30.0,
            median: 60.0,
            median_alone: 0.0,
            askew_deg: 0.0,
            askew_lasting_deg: 0.0,
            turned_ratio: 0.0,
            turned_ratio_loose: 0.0,
            turned_map_deg: 0.0,
            surprise_turned: 0.0,
        };
        let mut d = ChangeDetector::default();
        for g in 0..10 {
            assert_eq!(d.observe(t, g, s(0.1), vec![]), None);
        }
        // A few samples far off (novelty): the mean jumps, the median sample does not.
        let novel = Surprise {
            mean: 30.0,
            median: 0.5,
        };
        assert_eq!(d.observe(t, 10, novel, vec![]), None);
        assert_eq!(d.observe(t, 11, novel, vec![]), None);
        assert_eq!(d.surprised_in_a_row, 0);
        // Most samples wrong (a changed world): both jump.
        let changed = Surprise {
            mean: 30.0,
            median: 20.0,
        };
        assert_eq!(d.observe(t, 12, changed, vec![]), None);
        assert_eq!(d.observe(t, 13, changed, vec![]), Some(12));
        // The median alone is not enough either.
        let mut d = judged(10, 0.1);
        let only_median = Surprise {
            mean: 1.0,
            median: 20.0,
        };
        let t = Thresholds { mean: 30.0, ..t };
        assert_eq!(d.observe(t, 10, only_median, vec![]), None);
        assert_eq!(d.observe(t, 11, only_median, vec![]), None);
    }

    #[test]
    fn a_median_sample_far_above_its_usual_surprises_alone_when_told_to() {
        let t = Thresholds {
            mean: 30.0,
            median: 60.0,
            median_alone: 100.0,
            askew_deg: 0.0,
            askew_lasting_deg: 0.0,
            turned_ratio: 0.0,
            turned_ratio_loose: 0.0,
            turned_map_deg: 0.0,
            surprise_turned: 0.0,
        };
        // The mean under its threshold, the median sample 200 times its usual.
        let changed = Surprise {
            mean: 2.0,
            median: 20.0,
        };
        let mut d = judged(10, 0.1);
        assert_eq!(d.observe(t, 10, changed, vec![]), None);
        assert_eq!(d.observe(t, 11, changed, vec![]), Some(10));
        // Off (0), or under it: the mean must be surprising too.
        for alone in [0.0, 300.0] {
            let mut d = judged(10, 0.1);
            let t = Thresholds {
                median_alone: alone,
                ..t
            };
            assert_eq!(d.observe(t, 10, changed, vec![]), None);
            assert_eq!(d.observe(t, 11, changed, vec![]), None);
        }
    }

    #[test]
    fn no_second_change_is_told_soon_after_one() {
        let mut d = judged(10, 0.1);
        assert_eq!(d.observe(T, 10, s(100.0), vec![]), None);
        assert_eq!(d.observe(T, 11, s(100.0), vec![]), Some(10));
        for g in 12..20 {
            assert_eq!(d.observe(T, g, s(0.1), vec![]), None);
        }
        // Goals 20 and 21 surprise as much: within the quiet goals, no change.
        assert_eq!(d.observe(T, 20, s(100.0), vec![]), None);
        assert_eq!(d.observe(T, 21, s(100.0), vec![]), None);
        assert_eq!(d.changes, 1);
        for g in 22..30 {
            assert_eq!(d.observe(T, g, s(0.1), vec![]), None);
        }
        // From goal 10 + QUIET_AFTER_CHANGE on, a change is told again.
        assert_eq!(d.observe(T, 30, s(100.0), vec![]), None);
        assert_eq!(d.observe(T, 31, s(100.0), vec![]), Some(30));
    }

    #[test]
    fn a_surprising_pair_no_turned_camera_explains_is_new_ground() {
        let t = Thresholds {
            surprise_turned: 0.5,
            ..T
        };
        let asked = &std::cell::Cell::new(0);
        let ratio = |r: Option<f64>| {
            move || {
                asked.set(asked.get() + 1);
                r
            }
        };
        let mut d = judged(10, 0.2);
        // The first surprising goal does not ask.
        assert_eq!(
            d.observe_with(t, 10, s(100.0), vec![], None, ratio(None)),
            None
        );
        assert_eq!(asked.get(), 0);
        // The second asks: the pair fits no turn better than as seen (1.8), new ground.
        assert_eq!(
            d.observe_with(t, 11, s(100.0), vec![], None, ratio(Some(1.8))),
            None
        );
        assert_eq!(asked.get(), 1);
        assert_eq!((d.changes, d.new_ground, d.surprised_in_a_row), (0, 1, 1));
        // A turn just under the threshold does not explain them either.
        assert_eq!(
            d.observe_with(t, 12, s(100.0), vec![], None, ratio(Some(0.5))),
            None
        );
        assert_eq!(d.new_ground, 2);
        // The last of a refused pair may start the next: one a turn explains (0.03).
        assert_eq!(
            d.observe_with(t, 13, s(100.0), vec![], None, ratio(Some(0.03))),
            Some(12)
        );
        assert_eq!((d.changes, d.new_ground, asked.get()), (1, 2, 3));
        // Not weighed (too few samples): the surprise alone tells.
        let mut d = judged(10, 0.2);
        assert_eq!(
            d.observe_with(t, 10, s(100.0), vec![], None, ratio(None)),
            None
        );
        assert_eq!(
            d.observe_with(t, 11, s(100.0), vec![], None, ratio(None)),
            Some(10)
        );
        // Off (0): not asked, any surprising pair is a change.
        let mut d = judged(10, 0.2);
        assert_eq!(
            d.observe_with(T, 10, s(100.0), vec![], None, ratio(None)),
            None
        );
        assert_eq!(
            d.observe_with(T, 11, s(100.0), vec![], None, ratio(Some(1.8))),
            Some(10)
        );
        assert_eq!(asked.get(), 4);
    }

    /// Askew detection on (`askew_deg` 30).
    const TA: Thresholds = Thresholds {
        askew_deg: 30.0,
        askew_lasting_deg: 0.0,
        turned_ratio: 0.0,
        turned_ratio_loose: 0.0,
        turned_map_deg: 0.0,
        ..T
    };

    /// Goals `goals` in `d` (thresholds `t`), each surprising by `v`, whose steps scatter
    /// ±3° about none.
    fn scatter(d: &mut ChangeDetector, t: Thresholds, goals: std::ops::Range<u32>, v: f64) {
        for g in goals {
            let side = if g % 2 == 0 { 3.0 } else { -3.0 };
            assert_eq!(d.observe(t, g, s(v), vec![side, side]), None);
        }
    }

    #[test]
    fn steps_gone_askew_are_a_change_that_starts_both_measures_again() {
        let t = TA;
        let mut d = ChangeDetector::default();
        // A young network, usually surprised 20-fold; its steps scatter a little.
        scatter(&mut d, t, 0..12, 20.0);
        // Not surprising enough for the surprise, but askew three goals in a row.
        assert_eq!(d.observe(t, 12, s(40.0), vec![-45.0, -45.0]), None);
        assert_eq!(d.observe(t, 13, s(40.0), vec![-45.0, -45.0]), None);
        assert_eq!(d.observe(t, 14, s(40.0), vec![-45.0, -45.0]), Some(12));
        assert_eq!((d.since_goal, d.changes), (12, 1));
        assert_eq!(d.usual(), None);
        assert_eq!(d.askew, AskewHistory::default());
        // Within the quiet goals, askew steps tell no change.
        scatter(&mut d, t, 15..28, 20.0);
        for g in 28..31 {
            assert_eq!(d.observe(t, g, s(20.0), vec![45.0, 45.0]), None);
        }
        assert_eq!(d.changes, 1);
        // Off: never.
        let mut d = ChangeDetector::default();
        for g in 0..12 {
            assert_eq!(d.observe(T, g, s(20.0), vec![3.0, -3.0]), None);
        }
        for g in 12..20 {
            assert_eq!(d.observe(T, g, s(20.0), vec![-45.0, -45.0]), None);
        }
    }

    #[test]
    fn steps_askew_for_many_goals_are_a_change_once_the_world_is_old_enough() {
        use crate::askew::{LASTING_AFTER, LASTING_KEEP};
        let t = Thresholds {
            askew_lasting_deg: 15.0,
            ..T
        };
        let mut d = ChangeDetector::default();
        // Every goal's steps go 20° off from the start: not judged until the world is
        // LASTING_AFTER goals old, and then a change keeping the last few goals.
        for g in 0..LASTING_AFTER {
            assert_eq!(d.observe(t, g, s(1.0), vec![-20.0, -20.0]), None);
        }
        let from = LASTING_AFTER + 1 - LASTING_KEEP as u32;
        assert_eq!(d.observe(t, LASTING_AFTER, s(1.0), vec![-20.0]), Some(from));
        assert_eq!((d.since_goal, d.changes), (from, 1));
        assert_eq!(d.askew, AskewHistory::default());
        // The new world is young again: the same steps tell nothing until it is as old.
        for g in LASTING_AFTER + 1..from + LASTING_AFTER {
            assert_eq!(d.observe(t, g, s(1.0), vec![-20.0, -20.0]), None);
        }
        let at = from + LASTING_AFTER;
        assert!(d.observe(t, at, s(1.0), vec![-20.0, -20.0]).is_some());
        // A goal without steps judged tells nothing, however the last goals went.
        let mut d = ChangeDetector::default();
        for g in 0..LASTING_AFTER {
            assert_eq!(d.observe(t, g, s(1.0), vec![-20.0, -20.0]), None);
        }
        assert_eq!(d.observe(t, LASTING_AFTER, s(1.0), vec![]), None);
        // Off: never.
        let mut d = ChangeDetector::default();
        for g in 0..2 * LASTING_AFTER {
            assert_eq!(d.observe(T, g, s(1.0), vec![-20.0, -20.0]), None);
        }
    }

    #[test]
    fn when_both_signs_tell_a_change_at_once_the_later_goal_is_kept_from() {
        let t = TA;
        let mut d = ChangeDetector::default();
        scatter(&mut d, t, 0..12, 0.2);
        // Goal 12, the last of the old world, happens to go 15° off; the world turns at 13.
        assert_eq!(d.observe(t, 12, s(0.2), vec![-15.0, -15.0]), None);
        assert_eq!(d.observe(t, 13, s(100.0), vec![-45.0, -45.0]), None);
        // Askew from 12, surprised from 13: kept from 13.
        assert_eq!(d.observe(t, 14, s(100.0), vec![-45.0, -45.0]), Some(13));
    }
}
