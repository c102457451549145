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
//! turned. The second test is the stricter at the turn itself, where the goals after the split
//! are all of the new world, and may pass only at the split before it: so the split that
//! passes moves on past the goals after it that the image map says are of the old world
//! ([`EARLY_WALK_ON`]).
//!
//! A network asked about where no later goal went guesses, and the first goals of a young
//! world went far out: where neither network test passes, the world is weighed once more
//! against the image map of the goals after each split ([`ImageMap`]): one linear
//! map from the hand's rotation to the object's move in the image, which holds over the whole
//! view. Each sample before the split tells a turn of its own, the angle from the move it saw
//! to the move the map gives for its rotation; where most of them agree on one turn
//! ([`MAP_AGREE`]) and it is large, the world changed there ([`by_image_map`]). It is cheap (a
//! least-squares fit per split), so it weighs every split with [`MAP_MIN_NEW`] goals after
//! it, at each age: a turn anywhere in the first 32 goals, which the young network's surprise
//! may not tell. The map misfits each of a young world's goals its own way, so a turned
//! world's samples may scatter about the turn too widely to agree; the goals then vote, each by
//! its samples' median ([`MAP_VOTE`]), where the goals after the split fit their own map
//! ([`MAP_FIT`]). The early splits and the vote only in the run's first world, which alone
//! began with a network that knew nothing: the first goals of a world a change began were
//! steered by a network of the world before, and a map of the goals after them misfits their
//! moves. A later split there tells old samples a change kept, from an early split that was
//! not the turn, but needs a larger turn than the first world's ([`STRICT_MAP_DEG`]), as do
//! the early splits.
//!
//! Where none of these finds a split, a looser ratio than the threshold is asked
//! ([`Weighed::looser`]): a young world's samples before the turn may fit a turn better by
//! less, but a looser ratio asked first would pass splits after the turn that the stricter
//! tests find at the turn itself. The last resort is the early splits once more, both their
//! tests weighing every sample of the world's first goals as it came
//! ([`Weighed::first_goals`]): a young network steers a few far moves, so its first goals
//! give few samples, and by the world's 25th goal newer ones have taken over most of their
//! bins (a refit weighing the one or two left, often of a hand at rest, tells nothing).
//! Asked before the others, those samples pass an early split in the old world where the
//! turn came a few goals later (goal 1's samples fit a network of mostly new goals turned),
//! or fail one the binned ones pass. Its two tests pass together ([`FIRST_GOALS_RATIO`]):
//! the many samples of one far-out goal may tell the turn strongly in one and weakly in the
//! other.

use crate::askew::wrapped;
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

/// The most goals an early split that passed moves on, past goals whose samples moved the
/// image as the samples before it did against the image map of the goals from it on.
pub const EARLY_WALK_ON: u32 = 2;

/// The ratio an early split must be below, whatever the threshold of later ones.
pub const EARLY_RATIO: f64 = 0.25;

/// The least median turn (degrees) an early split, or any split of a world a change began,
/// must show against the image map ([`by_image_map`]), whatever the least of the run's first
/// world's later splits: a map of the goals after an early split misfits the first goals of a
/// network that knew nothing widely, and one of a changed world's later goals misfits its
/// first goals, steered by a network of the world before; a smaller turn there is as often
/// the misfit.
pub const STRICT_MAP_DEG: f64 = 35.0;

/// An early split's second test: a network trained on all the samples, those before the split
/// turned, must fit those (their median cost) better than this fraction of how a network
/// trained on them all as seen fits them.
pub const REFIT_RATIO: f64 = 0.3;

/// The last resort's first test ([`Weighed::first_goals`]): the ratio an early split must be
/// below, weighing the first goals' samples as they came. Its two tests then pass together,
/// the product of their ratios below [`EARLY_RATIO`] × [`REFIT_RATIO`]: the many samples of
/// a young network's far-out first goal may fit the later goals' network only a little better
/// turned and a refit of them with the later goals far better, or the other way round.
pub const FIRST_GOALS_RATIO: f64 = 0.5;

/// The last resort's refit ratio must be below this, whatever the first test's: samples that
/// went only where no later goal went fit a refit as well as seen as turned, and the first
/// test alone, however strong, passes them ([`REFIT_RATIO`]).
pub const FIRST_GOALS_REFIT: f64 = 0.75;

/// The age of the run's first world at which its early splits are weighed a third way, when
/// neither network test passes: by the image map of the goals after each ([`ImageMap`]).
pub const MAP_AGE: u32 = 25;

/// The fewest goals after a split the image map of a later split is fitted to.
pub const MAP_MIN_NEW: u32 = 8;

/// The fewest samples before a split the image map weighs. Each tells the turn on its
/// own (the angle between the move it saw and the map's), so a few that agree are enough.
pub const MAP_MIN_OLD: usize = 3;

/// The least share of the samples before a split whose turns lie near their median
/// ([`MAP_AGREE_DEG`]): one map for all the view misfits a young world's far moves, each its
/// own way; a turned camera turns them all alike.
pub const MAP_AGREE: f64 = 0.6;

/// How near (degrees) a sample's turn must lie to the median to agree with it.
pub const MAP_AGREE_DEG: f64 = 20.0;

/// Where no split's samples agree ([`MAP_AGREE`]), the least share of the goals before a
/// split that vote for its median turn, each by its own samples' median ([`ImageMap::of_old`]):
/// a map of later goals misfits each old goal's far moves its own way, so many samples of a
/// turned world scatter about the turn, but goal by goal they still lie nearer it than 0.
pub const MAP_VOTE: f64 = 0.75;

/// A split passed by the goals' vote ([`MAP_VOTE`]) needs at least this share of the goals
/// from it on to fit their own map, each with its samples' median turn within half the old
/// samples' turn of 0: a map of goals of both worlds fits neither, and goals before a split
/// that lies before the turn would vote for a turn against it too.
pub const MAP_FIT: f64 = 0.6;

/// The turns (degrees, about the image centre) the samples before a split are seen through.
pub const ANGLES_DEG: [f64; 12] = [
    -90.0, -75.0, -60.0, -45.0, -30.0, -15.0, 15.0, 30.0, 45.0, 60.0, 75.0, 90.0,
];

/// Samples before a split that it needs at least; fewer tell nothing.
pub const MIN_OLD_SAMPLES: usize = 10;

/// A world's first goals whose every sample is kept as it came, for the early splits
/// ([`WorldSamples::first`]): as many as the early splits reach.
pub const FIRST_GOALS: u32 = *EARLY_SPLITS.end();

/// A world's samples, as the network tests weigh them.
#[derive(Debug, Clone, Copy)]
pub struct WorldSamples<'a> {
    /// The samples the bins keep.
    pub binned: &'a [&'a Sample],
    /// Every sample of the world's first [`FIRST_GOALS`] goals as it came: a young network
    /// steers a few far moves, which give a few samples, and by the world's 25th goal newer
    /// samples have taken over most of their bins.
    pub first: &'a [&'a Sample],
}

impl WorldSamples<'_> {
    /// The world's samples as the last resort weighs them: every sample of the first goals as
    /// it came, and the binned ones of the other goals.
    fn as_came(&self) -> Vec<&Sample> {
        // The goals held as they came, once: the bins hold thousands of samples.
        let mut held: Vec<u32> = self.first.iter().map(|s| s.goal).collect();
        held.sort_unstable();
        held.dedup();
        let binned = self
            .binned
            .iter()
            .filter(|s| held.binary_search(&s.goal).is_err());
        binned.chain(self.first).copied().collect()
    }
}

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

/// What [`weigh`] found in a world's first goals.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Weighed {
    /// The split that passed the network tests, if any.
    pub turned: Option<Turned>,
    /// Where none passed, the latest split whose ratio is below the looser one: for where the
    /// image map ([`by_image_map`]) too finds nothing.
    pub looser: Option<Turned>,
    /// Where none passed, the latest early split that passes its two tests together
    /// ([`FIRST_GOALS_RATIO`]) weighing every sample of the world's first goals as it came
    /// ([`WorldSamples::first`]): the last resort, after the looser ratio too finds nothing.
    pub first_goals: Option<Turned>,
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
/// samples are `samples`: `train` trains a network on some of the binned ones (`None`: none
/// to train on). Finds the latest split whose samples before it fit a turn better than
/// `threshold` times as seen (0: never; at [`AGES`]), or else the latest early split that
/// passes both its tests (at [`EARLY_AGES`]); where neither passes, the latest split below
/// `loose` (above `threshold`; 0 or below it: none; at [`AGES`]), and the latest early split
/// that passes both together on the first goals' samples as they came, for the caller to ask
/// last ([`Weighed`]). The latest: a split before the turn keeps old samples, which go on
/// misleading the network, while one a little after it only forgets a few goals of the new
/// world (and passes only while most samples before it are of the old). The looser ratio
/// last: splits after the turn pass it too, where the stricter tests find the turn itself.
pub fn weigh(
    reach: &Reach,
    threshold: f64,
    loose: f64,
    since: u32,
    age: u32,
    samples: WorldSamples<'_>,
    mut train: impl FnMut(&[&Sample]) -> Option<Mlp>,
) -> Weighed {
    weigh_by(reach, threshold, loose, since, age, samples, |set| {
        let net = train(set)?;
        Some(move |s: &Sample, deg: f64| turned_cost(reach, &net, s, deg))
    })
}

/// [`weigh`] with, for a set of samples, the cost under a network trained on them of a sample
/// turned by some degrees given.
fn weigh_by<C: Fn(&Sample, f64) -> f64>(
    reach: &Reach,
    threshold: f64,
    loose: f64,
    since: u32,
    age: u32,
    world: WorldSamples<'_>,
    mut fit: impl FnMut(&[&Sample]) -> Option<C>,
) -> Weighed {
    if threshold <= 0.0 {
        return Weighed::default();
    }
    let samples = world.binned;
    // A split's old samples, its new ones' network, and the best turn of the old ones by it.
    let mut weigh_split = |split: u32, below: f64| -> Option<Turned> {
        let from = since + split;
        let (old, new) = split_at(samples, from);
        if old.len() < MIN_OLD_SAMPLES {
            return None;
        }
        let (deg, ratio) = best_turn_by(&old, fit(&new)?)?;
        (ratio < below).then_some(Turned { from, deg, ratio })
    };
    let passed: Vec<Turned> = match AGES.contains(&age) {
        true => SPLITS
            .filter_map(|split| weigh_split(split, threshold.max(loose)))
            .collect(),
        false => Vec::new(),
    };
    let latest_below = |below: f64| passed.iter().rev().find(|t| t.ratio < below).copied();
    if let Some(found) = latest_below(threshold) {
        return Weighed {
            turned: Some(found),
            ..Weighed::default()
        };
    }
    // Each early split's network, trained once: the first goals' samples as they came are
    // weighed by the same network as the binned ones. The splits the binned samples can weigh
    // are trained first, in their order, so that what they find does not hang on the others.
    let enough = |split: &u32| split_at(samples, since + split).0.len() >= MIN_OLD_SAMPLES;
    let early_splits = || EARLY_SPLITS.filter(|_| EARLY_AGES.contains(&age));
    let mut nets: Vec<(u32, C)> = Vec::new();
    for split in early_splits().filter(enough) {
        nets.extend(fit(&split_at(samples, since + split).1).map(|c| (split, c)));
    }
    let binned = early_passed(since, &nets, Bounds::Each, |from| split_at(samples, from).0);
    let turned = refit_passed(reach, samples, binned, Bounds::Each, &mut fit);
    if turned.is_some() {
        return Weighed {
            turned,
            ..Weighed::default()
        };
    }
    let first_goals = match world.first.is_empty() {
        true => None,
        false => {
            for split in early_splits().filter(|s| !enough(s)) {
                nets.extend(fit(&split_at(samples, since + split).1).map(|c| (split, c)));
            }
            let as_came = world.as_came();
            let old_of = |from| split_at(&as_came, from).0;
            let first = early_passed(since, &nets, Bounds::Together, old_of);
            refit_passed(reach, &as_came, first, Bounds::Together, &mut fit)
        }
    };
    Weighed {
        turned: None,
        looser: latest_below(loose),
        first_goals,
    }
}

/// How an early split's two tests are passed: each by itself, or in the last resort together
/// ([`FIRST_GOALS_RATIO`]).
#[derive(Debug, Clone, Copy)]
enum Bounds {
    /// The first ratio below [`EARLY_RATIO`] and the refit's below [`REFIT_RATIO`].
    Each,
    /// The first ratio below [`FIRST_GOALS_RATIO`], the refit's below [`FIRST_GOALS_REFIT`],
    /// and the two ratios' product below [`EARLY_RATIO`] × [`REFIT_RATIO`].
    Together,
}

impl Bounds {
    /// The bound of the first test.
    fn first(self) -> f64 {
        match self {
            Bounds::Each => EARLY_RATIO,
            Bounds::Together => FIRST_GOALS_RATIO,
        }
    }

    /// The bound of the refit's ratio.
    fn refit(self) -> f64 {
        match self {
            Bounds::Each => REFIT_RATIO,
            Bounds::Together => FIRST_GOALS_REFIT,
        }
    }

    /// Whether a split whose first test gave `first` passes with the refit's ratio `refit`:
    /// each below its bound, and together, their product below the early bounds' product.
    fn passes(self, first: f64, refit: f64) -> bool {
        let together = match self {
            Bounds::Each => true,
            Bounds::Together => first * refit < EARLY_RATIO * REFIT_RATIO,
        };
        first < self.first() && refit < self.refit() && together
    }
}

/// The early splits of the world that started at `since` whose samples before them
/// (`old_of` the split's first goal) fit the network of the goals after them turned better
/// than as seen, below the first bound of `bounds`, earliest first; `nets` holds each split's
/// network.
fn early_passed<'a, C: Fn(&Sample, f64) -> f64>(
    since: u32,
    nets: &[(u32, C)],
    bounds: Bounds,
    old_of: impl Fn(u32) -> Vec<&'a Sample>,
) -> Vec<Turned> {
    let mut passed: Vec<Turned> = nets
        .iter()
        .filter_map(|(split, c)| {
            let from = since + split;
            let old = old_of(from);
            if old.len() < MIN_OLD_SAMPLES {
                return None;
            }
            let (deg, ratio) = best_turn_by(&old, c)?;
            (ratio < bounds.first()).then_some(Turned { from, deg, ratio })
        })
        .collect();
    passed.sort_by_key(|t| t.from);
    passed
}

/// The latest of the early splits `passed` that passes the refit too, by `bounds`, moved on
/// past the goals after it that are of the old world ([`walk_on`]).
fn refit_passed<C: Fn(&Sample, f64) -> f64>(
    reach: &Reach,
    samples: &[&Sample],
    passed: Vec<Turned>,
    bounds: Bounds,
    fit: &mut impl FnMut(&[&Sample]) -> Option<C>,
) -> Option<Turned> {
    passed
        .into_iter()
        .rev()
        .find(|t| refit_ratio(reach, samples, t, fit).is_some_and(|r| bounds.passes(t.ratio, r)))
        .map(|t| Turned {
            from: walk_on(reach, samples, t.from),
            ..t
        })
}

/// The first goal of the new world, for an early split at `from` that passed: on past at most
/// [`EARLY_WALK_ON`] goals whose samples the image map of the goals from `from` on says are of
/// the old world, as the samples before `from` are by the median of their turns (at least
/// [`MAP_MIN_OLD`] of them; else `from`).
fn walk_on(reach: &Reach, samples: &[&Sample], from: u32) -> u32 {
    match turns_before(reach, samples, from) {
        Some((map, _, deg)) => map.walk_on(samples, from, from + EARLY_WALK_ON, deg),
        None => from,
    }
}

/// The image map of the goals from a split on, the turns it tells of the samples before the
/// split (sorted), and their median.
type TurnsBefore = (ImageMap, Vec<f64>, f64);

/// The image map of `samples` from goal `from` on, the turns it tells of the samples before
/// `from` (sorted), and their median; `None` without a map or with fewer than [`MAP_MIN_OLD`]
/// turns.
fn turns_before(reach: &Reach, samples: &[&Sample], from: u32) -> Option<TurnsBefore> {
    let (old, new) = split_at(samples, from);
    let map = ImageMap::fit(reach, &new)?;
    let mut turns: Vec<f64> = old.iter().filter_map(|s| map.turn_of(s)).collect();
    if turns.len() < MAP_MIN_OLD {
        return None;
    }
    let deg = median_of(&mut turns);
    Some((map, turns, deg))
}

/// Weighs the splits of the world that started at `since` against the image map of the goals
/// after each ([`ImageMap`]), at each age its first goals are weighed ([`due`]): a split
/// passes where the samples before it moved the image turned from what the map says their
/// hand's rotations make, by a median of `least_deg` degrees or more (an early split and one
/// of a world a change began: [`STRICT_MAP_DEG`] too; 0: never), with at least [`MAP_AGREE`]
/// of them (and [`MAP_MIN_OLD`]) within [`MAP_AGREE_DEG`] of that median. The latest passing
/// split from the first of [`SPLITS`] to [`MAP_MIN_NEW`] goals before `age`, or else, at
/// [`MAP_AGE`] of the run's first world (`since` 0), the latest passing early split; or else,
/// in the run's first world, the latest later split whose median turn is as large and whose
/// goals vote for it ([`MAP_VOTE`], [`MAP_FIT`]). For where [`weigh`] found nothing. The
/// [`Turned::ratio`] it gives is the share of those samples that disagree.
pub fn by_image_map(
    reach: &Reach,
    least_deg: f64,
    since: u32,
    age: u32,
    samples: &[&Sample],
) -> Option<Turned> {
    if least_deg <= 0.0 || !due(age) {
        return None;
    }
    // A split's map and the turns it tells, fitted once: the vote weighs the later splits
    // that failed the samples' test.
    let fitted = |split: u32| (split, turns_before(reach, samples, since + split));
    // The least turn: the given one at the later splits of the run's first world only.
    let strict = least_deg.max(STRICT_MAP_DEG);
    let later_least = if since > 0 { strict } else { least_deg };
    let weigh_split = |(split, fit): &(u32, Option<TurnsBefore>), least: f64, by_goals: bool| {
        let from = since + split;
        let (map, turns, deg) = fit.as_ref()?;
        let deg = *deg;
        let agree = turns
            .iter()
            .filter(|&&t| wrapped(t - deg).abs() < MAP_AGREE_DEG)
            .count();
        let share = agree as f64 / turns.len() as f64;
        let passes = if by_goals {
            map.votes_for(samples, from, deg)
                .is_some_and(|votes| votes >= MAP_VOTE)
                && map.fits_from(samples, from, deg) >= MAP_FIT
        } else {
            agree >= MAP_MIN_OLD && share >= MAP_AGREE
        };
        (deg.abs() >= least && passes).then(|| Turned {
            from: the_turn(map, samples, since, from, deg),
            deg,
            ratio: 1.0 - share,
        })
    };
    let mut later = Vec::new();
    for split in (*SPLITS.start()..=age.saturating_sub(MAP_MIN_NEW)).rev() {
        let split = fitted(split);
        if let Some(found) = weigh_split(&split, later_least, false) {
            return Some(found);
        }
        later.push(split);
    }
    (since == 0 && age == MAP_AGE)
        .then(|| {
            EARLY_SPLITS
                .rev()
                .find_map(|split| weigh_split(&fitted(split), strict, false))
        })
        .flatten()
        .or_else(|| {
            (since == 0)
                .then(|| {
                    later
                        .iter()
                        .find_map(|split| weigh_split(split, later_least, true))
                })
                .flatten()
        })
}

/// The first goal of the new world, for a split at `from` whose samples before it moved the
/// image turned by `deg` from what `map` (of the goals from `from` on) says. The latest split
/// that passes may lie a few goals off the turn: after it, while most samples before it are
/// of the old world; before it, while most goals after it are of the new one. Each goal near
/// the split tells which world it saw by its own samples' median turn, nearer 0 (the new) or
/// `deg` (the old): walking on from `from` past goals of the old world, or else back past
/// goals of the new, never to the world's first, `since` (a goal without samples tells
/// nothing).
fn the_turn(map: &ImageMap, samples: &[&Sample], since: u32, from: u32, deg: f64) -> u32 {
    let last = samples.iter().map(|s| s.goal).max().unwrap_or(from);
    let mut start = map.walk_on(samples, from, last, deg);
    if start > from {
        return start;
    }
    for goal in (since + 1..from).rev() {
        match map.of_old(samples, goal, deg) {
            Some(false) => start = goal,
            Some(true) => break,
            None => {}
        }
    }
    start
}

/// The image map: the move of the object in the image (ξx, ξy, area) that a rotation of the
/// hand makes, as one linear map for all the view, fitted by least squares to some samples.
/// It is the image Jacobian of the world those samples saw; a sample of a camera turned from
/// that world moved the object turned about the image centre from what the map says.
struct ImageMap {
    /// One row per hand joint, one column per feature of the move.
    map: DMatrix<f64>,
    /// The inputs of a sample that hold the move ([`Reach::change_inputs`]).
    moves: Vec<usize>,
}

impl ImageMap {
    /// The map of `samples`; `None` without any or when their hands did not turn.
    fn fit(reach: &Reach, samples: &[&Sample]) -> Option<Self> {
        let moves = reach.change_inputs();
        let joints = samples.first()?.output.len();
        let a = DMatrix::from_fn(samples.len(), joints, |r, c| at(&samples[r].output, c));
        let b = DMatrix::from_fn(samples.len(), moves.len(), |r, c| {
            at(&samples[r].input, moves[c])
        });
        let svd = a.svd(true, true);
        let largest = svd.singular_values.max();
        if !(largest > 0.0 && largest.is_finite()) {
            return None;
        }
        // Least norm along what the rotations do not span (a joint that never turned).
        let map = svd.solve(&b, 1e-9 * largest).ok()?;
        Some(Self { map, moves })
    }

    /// Where the new world starts, walking on from `from`: past each goal before `until`
    /// whose samples saw the old world ([`ImageMap::of_old`]), up to the first that saw the
    /// new; a goal without samples is passed over.
    fn walk_on(&self, samples: &[&Sample], from: u32, until: u32, deg: f64) -> u32 {
        let mut start = from;
        for goal in from..until {
            match self.of_old(samples, goal, deg) {
                Some(true) => start = goal + 1,
                Some(false) => break,
                None => {}
            }
        }
        start
    }

    /// The share of the goals of `samples` before `from` that saw the old world
    /// ([`ImageMap::of_old`]); `None` with fewer than [`MAP_MIN_OLD`] goals that tell.
    fn votes_for(&self, samples: &[&Sample], from: u32, deg: f64) -> Option<f64> {
        let (told, share) = goals_telling(samples, |g| g < from, |g| self.of_old(samples, g, deg));
        (told >= MAP_MIN_OLD).then_some(share)
    }

    /// The share of the goals of `samples` from `from` on whose samples' median turn lies
    /// within half of `deg` of 0 (0 without any).
    fn fits_from(&self, samples: &[&Sample], from: u32, deg: f64) -> f64 {
        let fits = |g| {
            self.median_turn(samples, g)
                .map(|t| t.abs() < deg.abs() / 2.0)
        };
        goals_telling(samples, |g| g >= from, fits).1
    }

    /// Whether goal `goal` of `samples` saw the old world: its samples' median turn lies
    /// nearer `deg` (the old world's) than 0; `None` for a goal without samples.
    fn of_old(&self, samples: &[&Sample], goal: u32, deg: f64) -> Option<bool> {
        let t = self.median_turn(samples, goal)?;
        Some(wrapped(t - deg).abs() < wrapped(t).abs())
    }

    /// The median turn of goal `goal`'s samples; `None` for a goal without samples.
    fn median_turn(&self, samples: &[&Sample], goal: u32) -> Option<f64> {
        let mut turns: Vec<f64> = samples
            .iter()
            .filter(|s| s.goal == goal)
            .filter_map(|s| self.turn_of(s))
            .collect();
        (!turns.is_empty()).then(|| median_of(&mut turns))
    }

    /// The turn (degrees) from the image move `s` saw to the one the map gives for its
    /// hand's rotation: what `s`, seen through a camera turned by it, would have seen.
    /// `None` when either move is nil in the image plane.
    fn turn_of(&self, s: &Sample) -> Option<f64> {
        let rotation = DVector::from_iterator(
            self.map.nrows(),
            (0..self.map.nrows()).map(|i| at(&s.output, i)),
        );
        let p = self.map.transpose() * rotation;
        let (&mx, &my) = (self.moves.first()?, self.moves.get(1)?);
        let (ox, oy) = (at(&s.input, mx), at(&s.input, my));
        let (px, py) = (p[0], p[1]);
        let nil = |x: f64, y: f64| !(x.hypot(y) > 0.0);
        if nil(ox, oy) || nil(px, py) {
            return None;
        }
        Some((ox * py - oy * px).atan2(ox * px + oy * py).to_degrees())
    }
}

/// Of the goals of `samples` that `which` picks, how many `tell` something of, and the share
/// of those it tells true (0 of none).
fn goals_telling(
    samples: &[&Sample],
    which: impl Fn(u32) -> bool,
    tell: impl Fn(u32) -> Option<bool>,
) -> (usize, f64) {
    let mut goals: Vec<u32> = samples
        .iter()
        .map(|s| s.goal)
        .filter(|&g| which(g))
        .collect();
    goals.sort_unstable();
    goals.dedup();
    let told: Vec<bool> = goals.into_iter().filter_map(tell).collect();
    let yes = told.iter().filter(|&&t| t).count();
    let share = if told.is_empty() {
        0.0
    } else {
        yes as f64 / told.len() as f64
    };
    (told.len(), share)
}

/// Element `i` of `v`, 0 past its end.
fn at(v: &[f64], i: usize) -> f64 {
    v.get(i).copied().unwrap_or(0.0)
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
    // No old sample tells nothing.
    let median_by = |c: &C, set: &[&Sample]| {
        let mut costs: Vec<f64> = set.iter().filter(|s| old(s)).map(|s| c(s, 0.0)).collect();
        match costs.is_empty() {
            true => f64::NAN,
            false => median_of(&mut costs),
        }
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

    /// Samples the bins keep, and none of the first goals' kept as they came.
    fn binned<'a>(samples: &'a [&'a Sample]) -> WorldSamples<'a> {
        WorldSamples {
            binned: samples,
            first: &[],
        }
    }

    /// [`weigh_by`] without a looser ratio: what the network tests found.
    fn weigh_strict<C: Fn(&Sample, f64) -> f64>(
        reach: &Reach,
        threshold: f64,
        since: u32,
        age: u32,
        samples: &[&Sample],
        fit: impl FnMut(&[&Sample]) -> Option<C>,
    ) -> Option<Turned> {
        let w = weigh_by(reach, threshold, 0.0, since, age, binned(samples), fit);
        assert_eq!(w.looser, None, "no looser ratio, no split by it");
        w.turned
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
        let found = weigh_strict(&reach(), 0.5, 0, 25, &all, by_from(late)).unwrap();
        assert_eq!((found.from, found.deg), (7, -45.0));
        assert!(found.ratio < 0.01, "{found:?}");
        // Only splits before the turn can be weighed (none trains after it): the latest.
        let late = |from: u32| (from < 7).then(|| exact(20.0));
        assert_eq!(
            weigh_strict(&reach(), 0.5, 0, 25, &all, by_from(late)).map(|f| f.from),
            Some(6)
        );
        // Counted from the world's start.
        let later = shifted(&samples, 40);
        let late40 = |from: u32| Some(exact(if from >= 47 { 45.0 } else { 20.0 }));
        let later: Vec<&Sample> = later.iter().collect();
        let found = weigh_strict(&reach(), 0.5, 40, 25, &later, by_from(late40)).unwrap();
        assert_eq!(found.from, 47);
        // The later splits are weighed at AGES only: at 35 an early split at most, perhaps
        // moved on past goals of the old world, not the turn at 47.
        let at35 = weigh_strict(&reach(), 0.5, 40, 35, &later, by_from(late40));
        assert!(
            at35.is_none_or(|t| t.from <= 40 + EARLY_SPLITS.end() + EARLY_WALK_ON),
            "{at35:?}"
        );
        // A world that did not turn: no split's first goals fit a turn better.
        let same: Vec<Sample> = (0..100).map(|i| sample(i / 4, i, 45.0)).collect();
        let same: Vec<&Sample> = same.iter().collect();
        let none = weigh_strict(&reach(), 0.5, 0, 25, &same, |set| {
            Some(exact(rotation_of(set)))
        });
        assert_eq!(none, None);
    }

    /// A cost of a sample turned by some degrees.
    type Cost = Box<dyn Fn(&Sample, f64) -> f64>;

    /// A fit whose networks of the goals from each of [`SPLITS`] on fit the samples before it
    /// by `by_split`'s ratio at a -45° turn (1 at every other), and of the goals from an
    /// earlier split on, the world that fits them best.
    fn by_ratio(by_split: fn(u32) -> f64) -> impl FnMut(&[&Sample]) -> Option<Cost> {
        move |set| {
            let from = set.iter().map(|s| s.goal).min()?;
            if from < *SPLITS.start() {
                return Some(Box::new(exact(rotation_of(set))));
            }
            let r = by_split(from);
            Some(Box::new(move |_, deg| if deg == -45.0 { r } else { 1.0 }))
        }
    }

    #[test]
    fn the_looser_ratio_is_asked_only_where_the_network_tests_find_nothing() {
        let found = |w: Weighed| (w.turned.map(|t| t.from), w.looser.map(|t| t.from));
        // A world seen as it was: no early split passes.
        let samples: Vec<Sample> = (0..25 * 4).map(|i| sample(i / 4, i, 0.0)).collect();
        let all: Vec<&Sample> = samples.iter().collect();
        let weigh = |loose, by_split| {
            found(weigh_by(
                &reach(),
                0.4,
                loose,
                0,
                25,
                binned(&all),
                by_ratio(by_split),
            ))
        };
        let near = |split| match split {
            7 => 0.45,
            9 => 0.48,
            _ => 1.0,
        };
        // No split passes 0.4: the latest below the looser one, or none without it.
        assert_eq!(weigh(0.5, near), (None, Some(9)));
        assert_eq!(weigh(0.46, near), (None, Some(7)));
        assert_eq!(weigh(0.0, near), (None, None));
        // A looser ratio below the stricter one changes nothing.
        assert_eq!(weigh(0.2, near), (None, None));
        // A split below 0.4 is the one, though a later split passes the looser ratio.
        let strict = |split| match split {
            6 => 0.3,
            9 => 0.45,
            _ => 1.0,
        };
        assert_eq!(weigh(0.5, strict), (Some(6), None));
        // And so is an early split that passes its tests: the camera turned 45° from goal 3
        // on, as in the test below.
        let mut turned: Vec<Sample> = (0..3 * 4).map(|i| sample(i / 4, i, 0.0)).collect();
        turned.extend((0..22 * 30).map(|i| sample(3 + i / 30, i, 45.0)));
        let turned: Vec<&Sample> = turned.iter().collect();
        let w = weigh_by(&reach(), 0.4, 0.5, 0, 25, binned(&turned), by_ratio(near));
        assert_eq!(found(w), (Some(3), None));
        // Not at an age the later splits are not weighed at.
        assert_eq!(
            found(weigh_by(
                &reach(),
                0.4,
                0.5,
                0,
                35,
                binned(&all),
                by_ratio(near)
            )),
            (None, None)
        );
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
        let found = weigh_strict(&reach(), 0.4, 0, 25, &all, |set| {
            Some(exact(rotation_of(set)))
        })
        .unwrap();
        assert_eq!((found.from, found.deg), (3, -45.0));
        assert!(found.ratio < EARLY_RATIO, "{found:?}");
        // The early splits are weighed a little later too, and then no more.
        let at = |age| {
            weigh_strict(&reach(), 0.4, 0, age, &all, |set| {
                Some(exact(rotation_of(set)))
            })
        };
        assert_eq!(at(40).map(|t| t.from), Some(3));
        assert_eq!(at(45), None);
        // An early split that passes one or two goals before the turn moves on to it, past
        // goals whose samples the image map of the goals after it tells are of the old world;
        // at most EARLY_WALK_ON goals, and not past a goal of the new world.
        assert_eq!(walk_on(&reach(), &all, 2), 3);
        assert_eq!(walk_on(&reach(), &all, 1), 3);
        assert_eq!(walk_on(&reach(), &all, 3), 3);
        let mut late: Vec<Sample> = (0..4 * 4).map(|i| sample(i / 4, i, 0.0)).collect();
        late.extend((0..21 * 30).map(|i| sample(4 + i / 30, i, 45.0)));
        let late: Vec<&Sample> = late.iter().collect();
        assert_eq!(walk_on(&reach(), &late, 1), 1 + EARLY_WALK_ON);
        // Seen as they were, a fit of them all is not better turned: nothing from the splits
        // after 4, and none at all.
        let as_seen: Vec<Sample> = (0..25 * 30).map(|i| sample(i / 30, i, 45.0)).collect();
        let as_seen: Vec<&Sample> = as_seen.iter().collect();
        assert_eq!(
            weigh_strict(&reach(), 0.4, 0, 25, &as_seen, |set| Some(exact(
                rotation_of(set)
            ))),
            None
        );
    }

    #[test]
    fn the_early_splits_weigh_the_first_goals_samples_as_they_came_last() {
        // The camera turned 45° from goal 2 on. The bins keep 2 samples of each of goals 0
        // and 1, too few to weigh; the first goals' samples as they came hold 8 of each.
        let old = |per_goal: u32, at: u32| -> Vec<Sample> {
            (0..2 * per_goal)
                .map(|i| sample(i / per_goal, at + i, 0.0))
                .collect()
        };
        let new = |goals: u32| -> Vec<Sample> {
            (0..goals * 30)
                .map(|i| sample(2 + i / 30, i, 45.0))
                .collect()
        };
        let binned: Vec<Sample> = old(2, 0).into_iter().chain(new(23)).collect();
        let first: Vec<Sample> = old(8, 100).into_iter().chain(new(2)).collect();
        let (binned, first): (Vec<&Sample>, Vec<&Sample>) =
            (binned.iter().collect(), first.iter().collect());
        let fit = |set: &[&Sample]| Some(exact(rotation_of(set)));
        assert_eq!(weigh_strict(&reach(), 0.4, 0, 25, &binned, fit), None);
        let world = WorldSamples {
            binned: &binned,
            first: &first,
        };
        let w = weigh_by(&reach(), 0.4, 0.0, 0, 25, world, fit);
        assert_eq!(w.turned, None, "the binned samples alone found nothing");
        let found = w.first_goals.unwrap();
        assert_eq!((found.from, found.deg), (2, -45.0));
        assert!(found.ratio < EARLY_RATIO, "{found:?}");
        // Where the binned samples tell the split, it is theirs, and the first goals' are not
        // asked.
        let kept: Vec<Sample> = old(8, 0).into_iter().chain(new(23)).collect();
        let kept: Vec<&Sample> = kept.iter().collect();
        let world = WorldSamples {
            binned: &kept,
            first: &first,
        };
        let w = weigh_by(&reach(), 0.4, 0.0, 0, 25, world, fit);
        assert_eq!((w.turned.map(|t| t.from), w.first_goals), (Some(2), None));
        // With none of the old goals in the bins, the refit weighs the first goals' samples as
        // they came too: the split at 2 still.
        let young: Vec<&Sample> = binned.iter().copied().filter(|s| s.goal >= 2).collect();
        let world = WorldSamples {
            binned: &young,
            first: &first,
        };
        let w = weigh_by(&reach(), 0.4, 0.0, 0, 25, world, fit);
        assert_eq!(w.first_goals.map(|t| (t.from, t.deg)), Some((2, -45.0)));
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
        assert_eq!(weigh_strict(&reach(), 0.4, 0, 25, &all, fit), None);
        // Nor as the last resort, with the bins keeping none of the first goals' samples and
        // those kept as they came: the refit weighs them as they came, and fails as well.
        let young: Vec<&Sample> = all.iter().copied().filter(|s| s.goal >= 3).collect();
        let world = WorldSamples {
            binned: &young,
            first: &old,
        };
        assert_eq!(
            weigh_by(&reach(), 0.4, 0.0, 0, 25, world, fit),
            Weighed::default()
        );
    }

    #[test]
    fn first_goals_are_found_turned_under_the_image_map_at_its_age() {
        // The camera turned 45° from goal 3 on: at the world's 25th goal each sample before
        // the split at 3 moved the image 45° from what the map of the goals after it says;
        // at no later split do most samples before it agree on a turn, and at other ages it
        // is not asked.
        let mut samples: Vec<Sample> = (0..3 * 4).map(|i| sample(i / 4, i, 0.0)).collect();
        samples.extend((0..22 * 30).map(|i| sample(3 + i / 30, i, 45.0)));
        let all: Vec<&Sample> = samples.iter().collect();
        let found = by_image_map(&reach(), 30.0, 0, MAP_AGE, &all).unwrap();
        assert_eq!(found.from, 3);
        assert!(
            (found.deg + 45.0).abs() < 1e-6 && found.ratio == 0.0,
            "{found:?}"
        );
        assert_eq!(by_image_map(&reach(), 30.0, 0, MAP_AGE + 5, &all), None);
        // Off at 0; and in a world a change began, the early splits are not weighed.
        assert_eq!(by_image_map(&reach(), 0.0, 0, MAP_AGE, &all), None);
        let later = shifted(&samples, 40);
        let later: Vec<&Sample> = later.iter().collect();
        assert_eq!(by_image_map(&reach(), 30.0, 40, MAP_AGE, &later), None);
        // A world that did not turn moved the image as the map says.
        let same: Vec<Sample> = (0..25 * 30).map(|i| sample(i / 30, i, 45.0)).collect();
        let same: Vec<&Sample> = same.iter().collect();
        assert_eq!(by_image_map(&reach(), 30.0, 0, MAP_AGE, &same), None);
        // Nor is a turn below the least: 15°, however well all agree.
        let mut small: Vec<Sample> = (0..3 * 4).map(|i| sample(i / 4, i, 30.0)).collect();
        small.extend((0..22 * 30).map(|i| sample(3 + i / 30, i, 45.0)));
        let small: Vec<&Sample> = small.iter().collect();
        assert_eq!(by_image_map(&reach(), 30.0, 0, MAP_AGE, &small), None);
        // An early split needs STRICT_MAP_DEG whatever the least of later ones; a later split
        // of the run's first world needs the least it is given, and one of a world a change
        // began STRICT_MAP_DEG again.
        assert_eq!(by_image_map(&reach(), 10.0, 0, MAP_AGE, &small), None);
        let mut small: Vec<Sample> = (0..16 * 10).map(|i| sample(i / 10, i, 30.0)).collect();
        small.extend((0..9 * 30).map(|i| sample(16 + i / 30, i, 45.0)));
        let small_later = shifted(&small, 40);
        let small: Vec<&Sample> = small.iter().collect();
        assert_eq!(by_image_map(&reach(), 30.0, 0, MAP_AGE, &small), None);
        let found = by_image_map(&reach(), 10.0, 0, MAP_AGE, &small).unwrap();
        assert!(
            found.from == 16 && (found.deg + 15.0).abs() < 1e-6,
            "{found:?}"
        );
        let small_later: Vec<&Sample> = small_later.iter().collect();
        assert_eq!(
            by_image_map(&reach(), 10.0, 40, MAP_AGE, &small_later),
            None
        );
        // Samples that disagree tell no turn, however large their median: of four before
        // the split, three tell a turn of -45°, one of 45° and two of -80°.
        let after = |n: u32| (0..24 * 30).map(move |i| sample(1 + i / 30, n + i, 45.0));
        let mut split: Vec<Sample> = [0.0, 0.0, 0.0, 90.0, -35.0, -35.0]
            .iter()
            .zip(0..)
            .map(|(&w, i)| sample(0, i, w))
            .collect();
        split.extend(after(6));
        let split: Vec<&Sample> = split.iter().collect();
        assert_eq!(by_image_map(&reach(), 30.0, 0, MAP_AGE, &split), None);
        // Nor do fewer than MAP_MIN_OLD, however well they agree.
        let mut few: Vec<Sample> = (0..2).map(|i| sample(0, i, 0.0)).collect();
        few.extend(after(2));
        let few: Vec<&Sample> = few.iter().collect();
        assert_eq!(by_image_map(&reach(), 30.0, 0, MAP_AGE, &few), None);
        let mut three: Vec<Sample> = (0..3).map(|i| sample(0, i, 0.0)).collect();
        three.extend(after(3));
        let three: Vec<&Sample> = three.iter().collect();
        assert_eq!(
            by_image_map(&reach(), 30.0, 0, MAP_AGE, &three).map(|t| t.from),
            Some(1)
        );
        // A turn later in the first world is weighed at each age, at splits from 5 to 8
        // goals before it. Turned from goal 16: the latest split that passes is one whose
        // samples before it are still mostly of the old world, and the goals between the
        // turn and it, whose samples agree with the map, start the new world.
        let mut later: Vec<Sample> = (0..16 * 10).map(|i| sample(i / 10, i, 0.0)).collect();
        later.extend((0..14 * 30).map(|i| sample(16 + i / 30, i, 45.0)));
        let upto = |age: u32| -> Vec<&Sample> { later.iter().filter(|s| s.goal < age).collect() };
        let found = by_image_map(&reach(), 30.0, 0, MAP_AGE, &upto(25)).unwrap();
        assert!(
            found.from == 16 && (found.deg + 45.0).abs() < 1e-6,
            "{found:?}"
        );
        // So it is in a world a change began (at goal 40), which kept the old samples of an
        // early split that was not the turn.
        let kept: Vec<Sample> = upto(25).into_iter().cloned().collect();
        let kept = shifted(&kept, 40);
        let kept: Vec<&Sample> = kept.iter().collect();
        let found = by_image_map(&reach(), 30.0, 40, MAP_AGE, &kept).unwrap();
        assert!(found.from == 56 && found.deg < -30.0, "{found:?}");
        // At age 24 it is not asked; at 30 the latest passing split is 19, and goals 16-18
        // are of the new world.
        assert_eq!(
            by_image_map(&reach(), 30.0, 0, MAP_AGE - 1, &upto(24)),
            None
        );
        let found = by_image_map(&reach(), 30.0, 0, 30, &upto(30)).unwrap();
        assert!(found.from == 16 && found.ratio > 0.3, "{found:?}");
        // Turned from goal 20: at age 25 the latest split weighed, 17, lies before the turn,
        // and its goals 17-19, of the old world, move the image turned from the map too.
        let mut before: Vec<Sample> = (0..20 * 10).map(|i| sample(i / 10, i, 0.0)).collect();
        before.extend((0..5 * 40).map(|i| sample(20 + i / 40, i, 45.0)));
        let before: Vec<&Sample> = before.iter().collect();
        let found = by_image_map(&reach(), 30.0, 0, MAP_AGE, &before).unwrap();
        assert!(found.from == 20 && found.deg < -30.0, "{found:?}");
        // The walk back past goals of the new world stops at the world's second goal: a
        // change from its first would forget nothing.
        let all_new: Vec<Sample> = (0..10 * 30).map(|i| sample(i / 30, i, 45.0)).collect();
        let all_new: Vec<&Sample> = all_new.iter().collect();
        let map = ImageMap::fit(&reach(), &all_new).unwrap();
        assert_eq!(the_turn(&map, &all_new, 0, 3, -45.0), 1);
        assert_eq!(the_turn(&map, &all_new, 2, 5, -45.0), 3);
        // Goals after the split whose hands did not turn tell no map.
        let still: Vec<Sample> = (0..30)
            .map(|i| Sample {
                input: vec![0.0, 0.0, 0.1, 0.0, 0.0, 0.0],
                output: vec![0.0, 0.0],
                goal: 3 + i,
            })
            .collect();
        assert!(ImageMap::fit(&reach(), &still.iter().collect::<Vec<_>>()).is_none());
    }

    #[test]
    fn goals_whose_samples_scatter_about_a_turn_vote_for_it() {
        // The camera turned 45° from goal 10 on. Before it, each goal's three samples scatter
        // 30° either way about the turn, as a map of later goals misfits far moves; goals 2
        // and 6 (also scattered) saw the new world's camera. Too few samples lie near the
        // median turn for the samples to agree, but goal by goal 8 of 10 lie nearer it than 0.
        let old = |unturned: &[u32]| -> Vec<Sample> {
            let mut v: Vec<Sample> = (0..10 * 3)
                .map(|i| {
                    let goal = i / 3;
                    let world = if unturned.contains(&goal) { 45.0 } else { 0.0 };
                    sample(goal, i, world + [0.0, 30.0, -30.0][i as usize % 3])
                })
                .collect();
            v.extend((0..20 * 30).map(|i| sample(10 + i / 30, i, 45.0)));
            v
        };
        let two_samples = old(&[2, 6]);
        let two: Vec<&Sample> = two_samples.iter().collect();
        let (_, turns, deg) = turns_before(&reach(), &two, 10).unwrap();
        let near = turns
            .iter()
            .filter(|&&t| wrapped(t - deg).abs() < MAP_AGREE_DEG);
        assert!((near.count() as f64) < MAP_AGREE * turns.len() as f64);
        let found = by_image_map(&reach(), 20.0, 0, 30, &two).unwrap();
        assert!(
            found.from == 10 && (found.deg + 45.0).abs() < 1e-6,
            "{found:?}"
        );
        // The goals from a split on fit their own map, those of the old world do not: of
        // the goals from 5 on, 4 of 25 (5, 7, 8 and 9) saw the old world.
        let map = ImageMap::fit(&reach(), &two[10 * 3..]).unwrap();
        assert_eq!(map.fits_from(&two, 10, found.deg), 1.0);
        assert_eq!(map.fits_from(&two, 5, found.deg), 0.84);
        assert_eq!(map.fits_from(&two, 30, found.deg), 0.0);
        // In a world a change began, goals do not vote.
        let later = shifted(&two_samples, 40);
        let later: Vec<&Sample> = later.iter().collect();
        assert_eq!(by_image_map(&reach(), 20.0, 40, 30, &later), None);
        // With three such goals, 7 of 10 vote for it, and no fewer goals before a later
        // split vote more: too few.
        let three = old(&[1, 4, 7]);
        let three: Vec<&Sample> = three.iter().collect();
        assert_eq!(by_image_map(&reach(), 20.0, 0, 30, &three), None);
    }

    #[test]
    fn the_last_resorts_two_tests_pass_together_and_the_others_each() {
        // A first ratio a little above the early bound, with a refit far better turned.
        assert!(!Bounds::Each.passes(0.3, 0.1));
        assert!(Bounds::Together.passes(0.3, 0.1));
        // One far below it, with a refit a little better turned.
        assert!(!Bounds::Each.passes(0.04, 0.6));
        assert!(Bounds::Together.passes(0.04, 0.6));
        // Both only a little better turned: neither.
        assert!(!Bounds::Together.passes(0.3, 0.3));
        // Past the last resort's first bound, however good the refit, or its refit's bound,
        // however good the first.
        assert!(!Bounds::Together.passes(0.55, 0.01));
        assert!(!Bounds::Together.passes(1e-6, 0.8));
        assert!(Bounds::Each.passes(0.2, 0.25));
        assert_eq!(Bounds::Together.first(), FIRST_GOALS_RATIO);
    }

    #[test]
    fn weighing_is_due_at_its_ages_and_off_at_a_threshold_of_zero() {
        assert!(due(AGES[0]) && due(AGES[1]) && due(EARLY_AGES[3]));
        assert!(!due(AGES[0] - 1) && !due(0) && !due(EARLY_AGES[3] + 1));
        let samples: Vec<Sample> = (0..40).map(|i| sample(i / 4, i, 0.0)).collect();
        let mut trained = 0;
        let samples: Vec<&Sample> = samples.iter().collect();
        let found = weigh_strict(&reach(), 0.0, 0, 25, &samples, |_| {
            trained += 1;
            Some(exact(45.0))
        });
        assert_eq!((found, trained), (None, 0));
    }
}
