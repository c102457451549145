//! The first goals fit a turned camera better: a sign of a changed world in a world's first
//! few goals, which neither surprise nor steps gone askew can tell ([`crate::change`],
//! [`crate::askew`]).
//!
//! When the camera turns in a world's first goals, the network is still young and learns
//! from both worlds at once; by the world's 25th goal the new world's samples outnumber the
//! old, and the old ones, in bins the new goals do not revisit, keep misleading it. Those
//! first goals were seen through a camera turned the other way: their image positions and
//! moves, turned about the image centre, fit the newer goals' network better than as they
//! were seen.
//!
//! So at a world's [`AGES`], for each split of its first goals ([`SPLITS`]), a network is
//! trained (from the current weights) on the goals after the split alone, and the samples
//! before it are weighed against it as seen and turned by each of [`ANGLES_DEG`]: the median
//! sample cost at the best turn over the median as seen. Where a split's ratio is below the
//! threshold, the world changed there (at the latest such split: see [`weigh`]). A world that
//! did not change fits its first goals best as they were seen, or turned a little and hardly
//! better: the ratio stays near 1.
//!
//! A young network's first goals scatter, and a network of later goals, asked about where
//! they went, may by chance fit them better turned: a split among the first goals
//! ([`EARLY_SPLITS`]) is weighed only when no later one passes (and again, alone, at the later
//! of [`EARLY_AGES`]), and must pass twice: a stricter ratio ([`EARLY_RATIO`]), and a network
//! trained on all the samples, those before the split turned, must fit them better than one
//! trained on them as seen ([`REFIT_RATIO`]). Turned samples that only went where no later
//! goal went fit either way; ones that contradict the later goals where both went fit only
//! turned.
//!
//! A network asked about where no later goal went guesses, and the first goals of a young
//! world went far out: where neither network test passes, the early splits of the run's first
//! world are weighed once more at [`JACOBIAN_AGE`], against one linear map from the asked
//! change of ξ to the hand's rotation fitted to the goals after the split ([`jacobian`]),
//! which carries how the image moves over the whole view. The samples before the split must
//! fit it best under a turn of [`JACOBIAN_MIN_DEG`] or more, below a ratio of their own to as
//! seen. Only the first world: it alone began with a network that knew nothing, and a world
//! a change began starts where a test told it.

use gannet_neural::{Mlp, Reach, Sample};
use nalgebra::{DMatrix, DVector};

/// The world ages (goals since its start or the last change) at which its first goals are
/// weighed: by then the goals after a split are enough to train on, and the old samples are
/// still few.
pub const AGES: [u32; 2] = [25, 30];

/// The splits weighed: the new world starts this many goals into the world.
pub const SPLITS: std::ops::RangeInclusive<u32> = 5..=12;

/// The splits of a world's first goals, weighed when none of [`SPLITS`] passes.
pub const EARLY_SPLITS: std::ops::RangeInclusive<u32> = 1..=4;

/// The world ages at which the early splits are weighed: at [`AGES`] and, alone, a little
/// later, when the network of the goals after them has learnt more of the new world.
pub const EARLY_AGES: [u32; 4] = [25, 30, 35, 40];

/// The ratio an early split must be below, whatever the threshold of later ones.
pub const EARLY_RATIO: f64 = 0.25;

/// An early split's second test: a network trained on all the samples, those before the split
/// turned, must fit those (their median cost) better than this fraction of how a network
/// trained on them all as seen fits them.
pub const REFIT_RATIO: f64 = 0.3;

/// The age of the run's first world at which its early splits are weighed a third way, when
/// neither network test passes: by a linear map from the asked change of ξ to the hand's
/// rotation (the image Jacobian, one for all the view), fitted to the goals after the split
/// ([`jacobian`]).
pub const JACOBIAN_AGE: u32 = 25;

/// The least turn (degrees) under which the samples before an early split must fit the
/// linear map best. One map for all the view misfits a world's first goals, whose moves are
/// large and start far out, and a small turn may fit those better by chance; a camera turned
/// by 45° is told by a turn of 30° or more.
pub const JACOBIAN_MIN_DEG: f64 = 30.0;

/// The turns (degrees, about the image centre) the samples before a split are seen through.
pub const ANGLES_DEG: [f64; 12] = [
    -90.0, -75.0, -60.0, -45.0, -30.0, -15.0, 15.0, 30.0, 45.0, 60.0, 75.0, 90.0,
];

/// Samples before a split that it needs at least; fewer tell nothing.
pub const MIN_OLD_SAMPLES: usize = 10;

/// A world found to have turned at a split.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Turned {
    /// The first goal of the new world: samples are kept from it on.
    pub from: u32,
    /// The turn under which the samples before it fit best (degrees).
    pub deg: f64,
    /// Their median cost so turned over their median cost as seen.
    pub ratio: f64,
}

/// Whether a world `age` goals old has its first goals weighed.
pub fn due(age: u32) -> bool {
    AGES.contains(&age) || EARLY_AGES.contains(&age)
}

/// `samples` of the goals before `from`, and of `from` on.
fn split_at<'a>(samples: &[&'a Sample], from: u32) -> (Vec<&'a Sample>, Vec<&'a Sample>) {
    samples.iter().copied().partition(|s| s.goal < from)
}

/// The median of `v` (not empty), which it sorts.
fn median_of(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The cost under `net` of sample `s` seen through a camera turned by `deg` degrees.
fn turned_cost(reach: &Reach, net: &Mlp, s: &Sample, deg: f64) -> f64 {
    net.sample_cost(&reach.turned(&s.input, deg), &s.output)
}

/// The turn under which `samples` fit `net` best, and its ratio of median costs to theirs as
/// seen; `None` for fewer than [`MIN_OLD_SAMPLES`] samples or a cost as seen of 0. Samples
/// of a turned camera, under a network of the world before the turn, fit it far better
/// turned back ([`crate::change`] asks this of two surprising goals).
pub fn best_turn(reach: &Reach, net: &Mlp, samples: &[&Sample]) -> Option<(f64, f64)> {
    best_turn_by(samples, |s, deg| turned_cost(reach, net, s, deg))
}

/// The turn under which `old` fits best, by `cost` of a sample turned by some degrees, and
/// its ratio of median costs to that of `old` as seen; `None` for fewer than
/// [`MIN_OLD_SAMPLES`] samples or a cost as seen of 0.
fn best_turn_by(old: &[&Sample], cost: impl Fn(&Sample, f64) -> f64) -> Option<(f64, f64)> {
    if old.len() < MIN_OLD_SAMPLES {
        return None;
    }
    let median_at = |deg: f64| median_of(&mut old.iter().map(|s| cost(s, deg)).collect::<Vec<_>>());
    let seen = median_at(0.0);
    if !(seen > 0.0 && seen.is_finite()) {
        return None;
    }
    ANGLES_DEG
        .iter()
        .map(|&deg| (deg, median_at(deg) / seen))
        .filter(|(_, r)| r.is_finite())
        .min_by(|a, b| a.1.total_cmp(&b.1))
}

/// Weighs the first goals of the world that started at `since`, now `age` goals old, whose
/// kept samples are `samples`: `train` trains a network on some of them (`None`: none to train
/// on). Returns the latest split whose samples before it fit a turn better than `threshold`
/// times as seen (0: never; at [`AGES`]), or else the latest early split that passes both its
/// tests (at [`EARLY_AGES`]). The latest: a split before the turn keeps old samples, which go
/// on misleading the network, while one a little after it only forgets a few goals of the new
/// world (and passes only while most samples before it are of the old).
pub fn weigh(
    reach: &Reach,
    threshold: f64,
    since: u32,
    age: u32,
    samples: &[&Sample],
    mut train: impl FnMut(&[&Sample]) -> Option<Mlp>,
) -> Option<Turned> {
    weigh_by(reach, threshold, since, age, samples, |set| {
        let net = train(set)?;
        Some(move |s: &Sample, deg: f64| turned_cost(reach, &net, s, deg))
    })
}

/// [`weigh`] with, for a set of samples, the cost under a network trained on them of a sample
/// turned by some degrees given.
fn weigh_by<C: Fn(&Sample, f64) -> f64>(
    reach: &Reach,
    threshold: f64,
    since: u32,
    age: u32,
    samples: &[&Sample],
    mut fit: impl FnMut(&[&Sample]) -> Option<C>,
) -> Option<Turned> {
    if threshold <= 0.0 {
        return None;
    }
    let mut weigh_split = |split: u32, below: f64| -> Option<Turned> {
        let from = since + split;
        let (old, new) = split_at(samples, from);
        if old.len() < MIN_OLD_SAMPLES {
            return None;
        }
        let (deg, ratio) = best_turn_by(&old, fit(&new)?)?;
        (ratio < below).then_some(Turned { from, deg, ratio })
    };
    if AGES.contains(&age) {
        let found = SPLITS
            .filter_map(|split| weigh_split(split, threshold))
            .last();
        if found.is_some() {
            return found;
        }
    }
    if !EARLY_AGES.contains(&age) {
        return None;
    }
    let early: Vec<Turned> = EARLY_SPLITS
        .filter_map(|split| weigh_split(split, EARLY_RATIO))
        .collect();
    early
        .into_iter()
        .rev()
        .find(|t| refit_ratio(reach, samples, t, &mut fit).is_some_and(|r| r < REFIT_RATIO))
}

/// Weighs the early splits of the run's first world (`since` 0), at [`JACOBIAN_AGE`], against
/// the linear map of the goals after each ([`jacobian`]): the latest split whose samples
/// before it fit the map best under a turn of [`JACOBIAN_MIN_DEG`] or more, at a median cost
/// below `threshold` times that as seen (0: never). For where [`weigh`] found nothing.
pub fn by_jacobian(
    reach: &Reach,
    threshold: f64,
    since: u32,
    age: u32,
    samples: &[&Sample],
) -> Option<Turned> {
    if threshold <= 0.0 || since != 0 || age != JACOBIAN_AGE {
        return None;
    }
    EARLY_SPLITS.rev().find_map(|split| {
        let from = since + split;
        let (old, new) = split_at(samples, from);
        let (deg, ratio) = best_turn_by(&old, jacobian(reach, &new)?)?;
        (ratio < threshold && deg.abs() >= JACOBIAN_MIN_DEG).then_some(Turned { from, deg, ratio })
    })
}

/// The hand's rotation as one linear map of the asked change of ξ, fitted to `samples` by
/// least squares: the cost (squared error) under it of a sample turned by some degrees.
/// Unlike a network, which guesses anything where its goals did not go, the map carries
/// the way the image moves for a joint's turn over the whole view, so a world's first goals,
/// which start far out, are weighed against it wherever they went. `None` when the samples
/// asked for no move.
fn jacobian<'r>(
    reach: &'r Reach,
    samples: &[&Sample],
) -> Option<impl Fn(&Sample, f64) -> f64 + 'r> {
    let cols = reach.change_inputs();
    let outs = samples.first()?.output.len();
    let at = |v: &[f64], i: usize| v.get(i).copied().unwrap_or(0.0);
    let a = DMatrix::from_fn(samples.len(), cols.len(), |r, c| {
        at(&samples[r].input, cols[c])
    });
    let b = DMatrix::from_fn(samples.len(), outs, |r, c| at(&samples[r].output, c));
    let svd = a.svd(true, true);
    let largest = svd.singular_values.max();
    if !(largest > 0.0 && largest.is_finite()) {
        return None;
    }
    // Least norm along what the moves do not span (as an area that never changed).
    let map = svd.solve(&b, 1e-9 * largest).ok()?;
    Some(move |s: &Sample, deg: f64| {
        let turned = reach.turned(&s.input, deg);
        let x = DVector::from_iterator(cols.len(), cols.iter().map(|&i| at(&turned, i)));
        (map.transpose() * x)
            .iter()
            .zip(&s.output)
            .map(|(p, y)| (p - y).powi(2))
            .sum::<f64>()
    })
}

/// How much better a network trained on `samples`, those before `t.from` turned by `t.deg`,
/// fits those (median cost) than one trained on them all as seen.
fn refit_ratio<C: Fn(&Sample, f64) -> f64>(
    reach: &Reach,
    samples: &[&Sample],
    t: &Turned,
    fit: &mut impl FnMut(&[&Sample]) -> Option<C>,
) -> Option<f64> {
    let old = |s: &Sample| s.goal < t.from;
    let turned: Vec<Sample> = samples
        .iter()
        .map(|&s| {
            if old(s) {
                Sample {
                    input: reach.turned(&s.input, t.deg),
                    ..s.clone()
                }
            } else {
                s.clone()
            }
        })
        .collect();
    let seen = fit(samples)?;
    let refs: Vec<&Sample> = turned.iter().collect();
    let as_turned = fit(&refs)?;
    let median_by = |c: &C, set: &[&Sample]| {
        median_of(
            &mut set
                .iter()
                .filter(|s| old(s))
                .map(|s| c(s, 0.0))
                .collect::<Vec<_>>(),
        )
    };
    let seen = median_by(&seen, samples);
    (seen > 0.0).then(|| median_by(&as_turned, &refs) / seen)
}

#[cfg(test)]
mod tests {
    use super::*;
    use gannet_neural::AreaFeature;

    fn reach() -> Reach {
        Reach {
            area: AreaFeature::InvSqrt,
            hand: vec![0, 1],
            context: vec![],
        }
    }

    /// A sample of goal `goal` whose move (dx, dy) the hand makes by turning (dx, dy) through
    /// `world_deg` (the camera of that world).
    fn sample(goal: u32, i: u32, world_deg: f64) -> Sample {
        let a = f64::from(i) * 0.7;
        let (x, y) = (100.0 * a.cos(), 80.0 * a.sin());
        let (dx, dy) = (-x * 0.3, -y * 0.3 + 5.0);
        let (c, s) = (world_deg.to_radians().cos(), world_deg.to_radians().sin());
        Sample {
            input: vec![x, y, 0.1, dx, dy, 0.0],
            output: vec![c * dx - s * dy, s * dx + c * dy],
            goal,
        }
    }

    /// `samples` of a world that began `by` goals later.
    fn shifted(samples: &[Sample], by: u32) -> Vec<Sample> {
        samples
            .iter()
            .map(|s| Sample {
                goal: s.goal + by,
                ..s.clone()
            })
            .collect()
    }

    /// The cost of a sample turned by `deg` for the world of `world_deg` exactly known.
    fn exact(world_deg: f64) -> impl Fn(&Sample, f64) -> f64 {
        move |s, deg| {
            let i = reach().turned(&s.input, deg);
            let (c, sn) = (world_deg.to_radians().cos(), world_deg.to_radians().sin());
            let y = [c * i[3] - sn * i[4], sn * i[3] + c * i[4]];
            (y[0] - s.output[0]).powi(2) + (y[1] - s.output[1]).powi(2) + 1e-3
        }
    }

    /// A fit that knows only the first goal of the set it is given (from it, `model`).
    fn by_from<C>(model: impl Fn(u32) -> Option<C>) -> impl FnMut(&[&Sample]) -> Option<C> {
        move |set| model(set.iter().map(|s| s.goal).min()?)
    }

    /// The world (a camera turned by some degrees) that fits a set best by least squares.
    fn rotation_of(set: &[&Sample]) -> f64 {
        let (mut sin, mut cos) = (0.0, 0.0);
        for s in set {
            let (dx, dy, ox, oy) = (s.input[3], s.input[4], s.output[0], s.output[1]);
            sin += dx * oy - dy * ox;
            cos += dx * ox + dy * oy;
        }
        f64::atan2(sin, cos).to_degrees()
    }

    #[test]
    fn samples_of_a_turned_camera_fit_best_turned_back() {
        // The old world's camera at 0°, the new one's at 45°: the old samples, turned by 45°,
        // fit the new world.
        let old: Vec<Sample> = (0..20).map(|i| sample(0, i, 0.0)).collect();
        let refs: Vec<&Sample> = old.iter().collect();
        let (deg, ratio) = best_turn_by(&refs, exact(45.0)).unwrap();
        assert_eq!(deg, -45.0);
        assert!(ratio < 0.01, "{ratio}");
        // Samples of the new world itself fit best as seen: no turn beats that.
        let same: Vec<Sample> = (0..20).map(|i| sample(0, i, 45.0)).collect();
        let refs: Vec<&Sample> = same.iter().collect();
        let (_, ratio) = best_turn_by(&refs, exact(45.0)).unwrap();
        assert!(ratio > 1.0, "{ratio}");
        // Too few samples tell nothing.
        assert_eq!(
            best_turn_by(&refs[..MIN_OLD_SAMPLES - 1], exact(45.0)),
            None
        );
    }

    #[test]
    fn turning_moves_the_image_position_and_move_about_the_centre_and_nothing_else() {
        let r = reach();
        let t = r.turned(&[10.0, 0.0, 0.3, 0.0, -2.0, 0.1, 0.7], 90.0);
        let want = [0.0, 10.0, 0.3, 2.0, 0.0, 0.1, 0.7];
        for (a, b) in t.iter().zip(want) {
            assert!((a - b).abs() < 1e-12, "{t:?}");
        }
    }

    #[test]
    fn the_latest_split_whose_first_goals_fit_a_turn_is_the_change() {
        // The camera turned 45° from goal 7 on; the old world's goals had 4 samples each, the
        // new world's 30. A network of the goals after a split before 7 still holds some of
        // the old world (here: turned 20°), and the samples before it fit a 20° turn.
        let mut samples: Vec<Sample> = (0..7 * 4).map(|i| sample(i / 4, i, 0.0)).collect();
        samples.extend((0..18 * 30).map(|i| sample(7 + i / 30, i, 45.0)));
        let late = |from: u32| Some(exact(if from >= 7 { 45.0 } else { 20.0 }));
        let all: Vec<&Sample> = samples.iter().collect();
        let found = weigh_by(&reach(), 0.5, 0, 25, &all, by_from(late)).unwrap();
        assert_eq!((found.from, found.deg), (7, -45.0));
        assert!(found.ratio < 0.01, "{found:?}");
        // Only splits before the turn can be weighed (none trains after it): the latest.
        let late = |from: u32| (from < 7).then(|| exact(20.0));
        assert_eq!(
            weigh_by(&reach(), 0.5, 0, 25, &all, by_from(late)).map(|f| f.from),
            Some(6)
        );
        // Counted from the world's start.
        let later = shifted(&samples, 40);
        let late40 = |from: u32| Some(exact(if from >= 47 { 45.0 } else { 20.0 }));
        let later: Vec<&Sample> = later.iter().collect();
        let found = weigh_by(&reach(), 0.5, 40, 25, &later, by_from(late40)).unwrap();
        assert_eq!(found.from, 47);
        // The later splits are weighed at AGES only.
        let at35 = weigh_by(&reach(), 0.5, 40, 35, &later, by_from(late40));
        assert!(
            at35.is_none_or(|t| t.from < 40 + SPLITS.start()),
            "{at35:?}"
        );
        // A world that did not turn: no split's first goals fit a turn better.
        let same: Vec<Sample> = (0..100).map(|i| sample(i / 4, i, 45.0)).collect();
        let same: Vec<&Sample> = same.iter().collect();
        let none = weigh_by(&reach(), 0.5, 0, 25, &same, |set| {
            Some(exact(rotation_of(set)))
        });
        assert_eq!(none, None);
    }

    #[test]
    fn a_turn_in_the_first_goals_is_found_at_an_early_split_when_the_goals_after_contradict_them() {
        // The camera turned 45° from goal 3 on: goals 0-2 gave 4 samples each, the 22 after
        // 30 each. Every later split keeps goals of the new world before it, which fit as
        // seen; the early split at 3 fits a -45° turn, and a fit of all the samples with
        // those before it so turned fits them far better than one of them as seen.
        let mut samples: Vec<Sample> = (0..3 * 4).map(|i| sample(i / 4, i, 0.0)).collect();
        samples.extend((0..22 * 30).map(|i| sample(3 + i / 30, i, 45.0)));
        let all: Vec<&Sample> = samples.iter().collect();
        let found = weigh_by(&reach(), 0.4, 0, 25, &all, |set| {
            Some(exact(rotation_of(set)))
        })
        .unwrap();
        assert_eq!((found.from, found.deg), (3, -45.0));
        assert!(found.ratio < EARLY_RATIO, "{found:?}");
        // The early splits are weighed a little later too, and then no more.
        let at = |age| {
            weigh_by(&reach(), 0.4, 0, age, &all, |set| {
                Some(exact(rotation_of(set)))
            })
        };
        assert_eq!(at(40).map(|t| t.from), Some(3));
        assert_eq!(at(45), None);
        // Seen as they were, a fit of them all is not better turned: nothing from the splits
        // after 4, and none at all.
        let as_seen: Vec<Sample> = (0..25 * 30).map(|i| sample(i / 30, i, 45.0)).collect();
        let as_seen: Vec<&Sample> = as_seen.iter().collect();
        assert_eq!(
            weigh_by(&reach(), 0.4, 0, 25, &as_seen, |set| Some(exact(
                rotation_of(set)
            ))),
            None
        );
    }

    #[test]
    fn first_goals_that_fit_a_turn_only_where_no_later_goal_went_are_no_change() {
        // The world did not turn, but the later goals' samples tell nothing of the first
        // goals' moves (they asked for none), and a network of them alone guesses a world
        // turned 45°: the early split at 3 passes the first test. A fit of all the samples
        // fits the first goals as well as seen as turned: the second test fails.
        let mut samples: Vec<Sample> = (0..3 * 4).map(|i| sample(i / 4, i, 0.0)).collect();
        samples.extend((0..22 * 30).map(|i| Sample {
            input: vec![0.0, 0.0, 0.1, 0.0, 0.0, 0.0],
            output: vec![0.0, 0.0],
            goal: 3 + i / 30,
        }));
        let all: Vec<&Sample> = samples.iter().collect();
        let fit = |set: &[&Sample]| match set.iter().all(|s| s.goal >= 3) {
            true => Some(exact(45.0)),
            false => Some(exact(rotation_of(set))),
        };
        let old: Vec<&Sample> = all.iter().copied().filter(|s| s.goal < 3).collect();
        let (deg, ratio) = best_turn_by(&old, exact(45.0)).unwrap();
        assert_eq!(deg, -45.0);
        assert!(ratio < EARLY_RATIO, "{ratio}");
        assert_eq!(weigh_by(&reach(), 0.4, 0, 25, &all, fit), None);
    }

    #[test]
    fn first_goals_are_found_turned_under_the_linear_map_at_its_age() {
        // The camera turned 45° from goal 3 on: at the world's 25th goal the samples before
        // the split at 3, turned
        // back by 45°, fit the linear map of the goals after it; at no later split does the
        // map fit its samples before better turned, and at other ages it is not asked.
        let mut samples: Vec<Sample> = (0..3 * 4).map(|i| sample(i / 4, i, 0.0)).collect();
        samples.extend((0..22 * 30).map(|i| sample(3 + i / 30, i, 45.0)));
        let all: Vec<&Sample> = samples.iter().collect();
        let found = by_jacobian(&reach(), 0.4, 0, JACOBIAN_AGE, &all).unwrap();
        assert_eq!((found.from, found.deg), (3, -45.0));
        assert!(found.ratio < 0.01, "{found:?}");
        assert_eq!(by_jacobian(&reach(), 0.4, 0, 30, &all), None);
        // Off at 0, and in a world a change began.
        assert_eq!(by_jacobian(&reach(), 0.0, 0, JACOBIAN_AGE, &all), None);
        let later = shifted(&samples, 40);
        let later: Vec<&Sample> = later.iter().collect();
        assert_eq!(by_jacobian(&reach(), 0.4, 40, JACOBIAN_AGE, &later), None);
        // A world that did not turn fits best as seen.
        let same: Vec<Sample> = (0..25 * 30).map(|i| sample(i / 30, i, 45.0)).collect();
        let same: Vec<&Sample> = same.iter().collect();
        assert_eq!(by_jacobian(&reach(), 0.4, 0, JACOBIAN_AGE, &same), None);
        // Nor is a turn of 15°, however well it fits.
        let mut small: Vec<Sample> = (0..3 * 4).map(|i| sample(i / 4, i, 30.0)).collect();
        small.extend((0..22 * 30).map(|i| sample(3 + i / 30, i, 45.0)));
        let small: Vec<&Sample> = small.iter().collect();
        let old: Vec<&Sample> = small.iter().copied().filter(|s| s.goal < 3).collect();
        let new: Vec<&Sample> = small.iter().copied().filter(|s| s.goal >= 3).collect();
        let (deg, ratio) = best_turn_by(&old, jacobian(&reach(), &new).unwrap()).unwrap();
        assert!(deg == -15.0 && ratio < 0.01, "{deg} {ratio}");
        assert_eq!(by_jacobian(&reach(), 0.4, 0, JACOBIAN_AGE, &small), None);
        // Goals after the split that asked for no move tell no map.
        let still: Vec<Sample> = (0..30)
            .map(|i| Sample {
                input: vec![0.0, 0.0, 0.1, 0.0, 0.0, 0.0],
                output: vec![0.0, 0.0],
                goal: 3 + i,
            })
            .collect();
        assert!(jacobian(&reach(), &still.iter().collect::<Vec<_>>()).is_none());
    }

    #[test]
    fn weighing_is_due_at_its_ages_and_off_at_a_threshold_of_zero() {
        assert!(due(AGES[0]) && due(AGES[1]) && due(EARLY_AGES[3]));
        assert!(!due(AGES[0] - 1) && !due(0) && !due(EARLY_AGES[3] + 1));
        let samples: Vec<Sample> = (0..40).map(|i| sample(i / 4, i, 0.0)).collect();
        let mut trained = 0;
        let samples: Vec<&Sample> = samples.iter().collect();
        let found = weigh_by(&reach(), 0.0, 0, 25, &samples, |_| {
            trained += 1;
            Some(exact(45.0))
        });
        assert_eq!((found, trained), (None, 0));
    }
}
