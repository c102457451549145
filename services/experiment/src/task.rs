//! The experiment's shell over one part per setup: goals out, observations and truth in, one
//! record per goal. The shell ([`Experiment`]) owns the run's bookkeeping — which goal is
//! under way, when the run is over, the records — and a setup's [`Part`] makes its goals
//! and scores them ([`crate::reaching::ReachTask`], [`crate::landing::LandTask`]).

use std::collections::BTreeMap;

use gannet_schema::{Goal, GoalResult, GroundTruth, Observation, World};
use serde::{de::DeserializeOwned, Serialize};

use crate::TaskError;

/// What an input did.
#[derive(Debug)]
pub enum Progress<R> {
    Nothing,
    /// A goal ended; the next one, unless the run is over.
    Ended(R, Option<Box<Goal>>),
}

/// A run of goals as the experiment service and the lockstep driver play it.
pub trait Task {
    type Record: Clone + Serialize + DeserializeOwned;
    /// Goals in the run.
    fn total(&self) -> u32;
    /// The first goal.
    fn start(&mut self) -> Result<Goal, TaskError>;
    /// Puts a new task where `records` (of this task's first goals, as it saved them) leave
    /// it, and returns the goal then under way; none when the run is over.
    fn resume(&mut self, records: Vec<Self::Record>) -> Result<Option<Goal>, TaskError>;
    fn on_observation(&mut self, o: Observation) -> Result<Progress<Self::Record>, TaskError>;
    fn on_truth(&mut self, t: GroundTruth) -> Result<Progress<Self::Record>, TaskError>;
    /// The learner's weights trained through goal `through` (`None`: before any training)
    /// say what its change detection had found by then; the records of the goals after it
    /// note it (the goals the controller ran on those weights, or on later ones), whether
    /// they ended before the weights came or end after. Whether a record was mended.
    fn on_world(&mut self, through: Option<u32>, w: World) -> bool;
    /// What monitors see of a record, on the result key (header filled in by the caller).
    fn result(&self, rec: &Self::Record) -> GoalResult;
    fn records(&self) -> &[Self::Record];
    /// Whether its goals are scored on every frame (stream mode) rather than on each step's
    /// settled one.
    fn stream(&self) -> bool;
}

/// A goal's score as it is made: the record once the goal is over.
pub trait Score<R> {
    fn on_observation(&mut self, o: Observation) -> Option<R>;
    fn on_truth(&mut self, t: GroundTruth) -> Option<R>;
}

/// A record's goal index.
pub trait Indexed {
    fn index(&self) -> u32;
}

/// What a record notes of the learner: what its change detection had found when the goal
/// ended (by default nothing, for a setup whose learner looks for no change).
pub trait Learnt {
    fn world(&self) -> World {
        World::default()
    }
    fn set_world(&mut self, _w: World) {}
}

/// One setup's part of the experiment: its goals, and how one is scored.
pub trait Part {
    type Record: Clone + Indexed + Learnt + Serialize + DeserializeOwned;
    type Scoring: Score<Self::Record>;
    /// Scored on every frame (stream mode), not on each step's settled one.
    const STREAM: bool;
    /// Goal `index` and its scoring.
    fn goal(&mut self, index: u32) -> Result<(Goal, Self::Scoring), TaskError>;
    /// What monitors see of a record.
    fn result(&self, rec: &Self::Record) -> GoalResult;
}

/// The experiment of one run: `goals` goals of `part`.
#[derive(Debug)]
pub struct Experiment<P: Part> {
    pub goals: u32,
    pub part: P,
    scoring: Option<P::Scoring>,
    pub records: Vec<P::Record>,
    /// What the learner's weights say of the world, by the first goal whose record notes it
    /// (the goal after the last they were trained through).
    worlds: BTreeMap<u32, World>,
    /// For each record, the goal under which its world is filed in `worlds`.
    noted: Vec<u32>,
}

impl<P: Part> Experiment<P> {
    pub fn new(goals: u32, part: P) -> Self {
        Self {
            goals,
            part,
            scoring: None,
            records: Vec::new(),
            worlds: BTreeMap::new(),
            noted: Vec::new(),
        }
    }

    fn goal(&mut self, index: u32) -> Result<Goal, TaskError> {
        let (g, scoring) = self.part.goal(index)?;
        self.scoring = Some(scoring);
        Ok(g)
    }

    fn after(&mut self, rec: Option<P::Record>) -> Result<Progress<P::Record>, TaskError> {
        let Some(mut rec) = rec else {
            return Ok(Progress::Nothing);
        };
        let (noted, world) = self
            .worlds
            .range(..=rec.index())
            .next_back()
            .map_or((0, World::default()), |(&k, &w)| (k, w));
        rec.set_world(world);
        self.noted.push(noted);
        self.records.push(rec.clone());
        let next = rec.index() + 1;
        let next = (next < self.goals).then(|| self.goal(next)).transpose()?;
        if next.is_none() {
            self.scoring = None;
        }
        Ok(Progress::Ended(rec, next.map(Box::new)))
    }
}

impl<P: Part> Task for Experiment<P> {
    type Record = P::Record;
    fn total(&self) -> u32 {
        self.goals
    }
    fn start(&mut self) -> Result<Goal, TaskError> {
        self.goal(0)
    }
    fn resume(&mut self, records: Vec<P::Record>) -> Result<Option<Goal>, TaskError> {
        // The goals before are made again, so that the part's makers are where they were.
        let next = records.len() as u32;
        for i in 0..next.min(self.goals) {
            self.part.goal(i)?;
        }
        // Each record noted the world of the weights of the goals before it.
        self.worlds.clear();
        if let Some(last) = records.last() {
            self.worlds.insert(last.index(), last.world());
        }
        self.noted = records.iter().map(Indexed::index).collect();
        self.records = records;
        (next < self.goals).then(|| self.goal(next)).transpose()
    }
    fn on_observation(&mut self, o: Observation) -> Result<Progress<P::Record>, TaskError> {
        let rec = self.scoring.as_mut().and_then(|s| s.on_observation(o));
        self.after(rec)
    }
    fn on_truth(&mut self, t: GroundTruth) -> Result<Progress<P::Record>, TaskError> {
        let rec = self.scoring.as_mut().and_then(|s| s.on_truth(t));
        self.after(rec)
    }
    fn on_world(&mut self, through: Option<u32>, w: World) -> bool {
        let first = through.map_or(0, |g| g.saturating_add(1));
        let mut mended = false;
        self.worlds.insert(first, w);
        // Records that ended before these weights came, noting older ones (the newest last).
        for (rec, noted) in self.records.iter_mut().zip(&mut self.noted).rev() {
            if rec.index() < first {
                break;
            }
            if *noted < first {
                mended |= rec.world() != w;
                rec.set_world(w);
                *noted = first;
            }
        }
        // A window: of the worlds filed for goals up to the next to end, only the latest can
        // still be noted.
        let next = self.records.last().map_or(0, |r| r.index() + 1);
        if let Some(&keep) = self.worlds.range(..=next).next_back().map(|(k, _)| k) {
            self.worlds = self.worlds.split_off(&keep);
        }
        mended
    }
    fn result(&self, rec: &P::Record) -> GoalResult {
        self.part.result(rec)
    }
    fn records(&self) -> &[P::Record] {
        &self.records
    }
    fn stream(&self) -> bool {
        P::STREAM
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stall::tests::obs as settled;
    use gannet_schema::{Header, Tolerance, Xi};
    use serde::Deserialize;

    /// A goal that ends on its first observation.
    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
    struct Rec {
        index: u32,
        world: World,
    }
    impl Indexed for Rec {
        fn index(&self) -> u32 {
            self.index
        }
    }
    impl Learnt for Rec {
        fn world(&self) -> World {
            self.world
        }
        fn set_world(&mut self, w: World) {
            self.world = w;
        }
    }
    struct Once(u32);
    impl Score<Rec> for Once {
        fn on_observation(&mut self, _o: Observation) -> Option<Rec> {
            Some(Rec {
                index: self.0,
                world: World::default(),
            })
        }
        fn on_truth(&mut self, _t: GroundTruth) -> Option<Rec> {
            None
        }
    }
    struct Quick;
    impl Part for Quick {
        type Record = Rec;
        type Scoring = Once;
        const STREAM: bool = false;
        fn goal(&mut self, index: u32) -> Result<(Goal, Once), TaskError> {
            let xi = Xi {
                x_px: 0.0,
                y_px: 0.0,
                area_px: 1.0,
            };
            let goal = Goal {
                header: Header::now(0),
                index,
                desired: xi,
                tolerance: Tolerance {
                    centroid_px: 1.0,
                    area_frac: 0.1,
                },
                max_steps: 5,
                scene: None,
                landing: None,
            };
            Ok((goal, Once(index)))
        }
        fn result(&self, rec: &Rec) -> GoalResult {
            GoalResult {
                header: Header::now(0),
                index: rec.index,
                steps: 0,
                errors_m: vec![],
                end: gannet_schema::EndReason::Reached,
            }
        }
    }

    #[test]
    fn a_record_notes_the_world_of_the_weights_of_the_goals_before_it_and_a_resumed_run_goes_on_from_it(
    ) {
        let found = World {
            changes: 1,
            from_goal: 1,
            new_ground: 2,
        };
        let again_found = World {
            changes: 2,
            from_goal: 3,
            new_ground: 2,
        };
        let mut e = Experiment::new(6, Quick);
        e.start().unwrap();
        e.on_observation(settled(0, 0)).unwrap();
        e.on_world(Some(0), found);
        e.on_observation(settled(1, 0)).unwrap();
        // Goal 2 ends before the weights trained through goal 1 come (over the bus, as it
        // may): its record notes them when they come, not the older ones it ended under.
        e.on_observation(settled(2, 0)).unwrap();
        assert!(e.on_world(Some(1), again_found));
        // Weights trained through goal 3 come before goal 3 ends: its record notes the
        // world of goal 2's weights, not theirs.
        assert!(!e.on_world(Some(3), World::default()));
        e.on_observation(settled(3, 0)).unwrap();
        let worlds: Vec<World> = e.records().iter().map(|r| r.world).collect();
        assert_eq!(worlds, [World::default(), found, again_found, again_found]);
        // Restarted on its records, before any weights come: the world of the last record.
        let mut again = Experiment::new(6, Quick);
        let next = again.resume(e.records().to_vec()).unwrap();
        assert_eq!(next.map(|g| g.index), Some(4));
        again.on_observation(settled(4, 0)).unwrap();
        assert_eq!(again.records()[4].world, again_found);
    }
}
