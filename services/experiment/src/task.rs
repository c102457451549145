//! The experiment's shell over one part per setup: goals out, observations and truth in, one
//! record per goal. The shell ([`Experiment`]) owns the run's bookkeeping — which goal is
//! under way, when the run is over, the records — and a setup's [`Part`] makes its goals
//! and scores them ([`crate::reaching::ReachTask`], [`crate::landing::LandTask`]).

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
    /// The learner's newest weights say what its change detection has found; the goals that
    /// end from now on note it in their records.
    fn on_world(&mut self, w: World);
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
    /// What the learner's newest weights say of the world.
    world: World,
}

impl<P: Part> Experiment<P> {
    pub fn new(goals: u32, part: P) -> Self {
        Self {
            goals,
            part,
            scoring: None,
            records: Vec::new(),
            world: World::default(),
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
        rec.set_world(self.world);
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
        self.world = records.last().map(Learnt::world).unwrap_or_default();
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
    fn on_world(&mut self, w: World) {
        self.world = w;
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
    fn a_record_notes_the_world_of_the_newest_weights_and_a_resumed_run_goes_on_from_it() {
        let found = World {
            changes: 1,
            from_goal: 1,
            new_ground: 2,
        };
        let mut e = Experiment::new(4, Quick);
        e.start().unwrap();
        e.on_observation(settled(0, 0)).unwrap();
        e.on_world(found);
        e.on_observation(settled(1, 0)).unwrap();
        let worlds: Vec<World> = e.records().iter().map(|r| r.world).collect();
        assert_eq!(worlds, [World::default(), found]);
        // Restarted on its records, before any weights come: the world of the last record.
        let mut again = Experiment::new(4, Quick);
        let next = again.resume(e.records().to_vec()).unwrap();
        assert_eq!(next.map(|g| g.index), Some(2));
        again.on_observation(settled(2, 0)).unwrap();
        assert_eq!(again.records()[2].world, found);
    }
}
