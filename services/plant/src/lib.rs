//! gannet-plant: owns the robot. Today the simulator of `gannet-sim`, behind the same keys a
//! driver for a real arm would use.
//!
//! Step mode with the lockstep clock: on a goal the plant sets up the scene and publishes the
//! settled frame of step 0; on each command it moves the hand joints until they settle,
//! publishing a frame every camera period on the way (the learner uses them all) and a settled
//! one at the end (the controller acts on it), with the joint state and, in simulation, the
//! ground truth. Simulated time advances only when a command arrives, so a run is
//! deterministic and as fast as the machine allows.
//!
//! Stream mode (Setup II): an [`gannet_schema::CommandKind::Acceleration`] command is held
//! over one control period (the camera's; the "tick" of the paper's figures), and the frame
//! grabbed at its end is published with the joint state and the truth: every frame is one
//! the controller acts on, while the arm moves.
//!
//! [`plant`] is the logic; [`run`] the service. Frames and truth go out through cached
//! publishers, so a vision or experiment that restarts gets them again; with a state
//! directory the plant saves where it is before it acts on each input and, restarted on it,
//! acts on that input again (see [`plant`]).

pub mod plant;

pub use plant::{Input, Out, Plant, PlantError, PlantState, Refusal, REFUSALS};

use gannet_bus::throttle::Throttle;
use gannet_bus::{Bus, BusError, Publisher, Reask, Shutdown};
use gannet_schema::{CameraFrame, Goal, GroundTruth, JointCommand, JointState};
pub use gannet_store::Keep;
use gannet_store::{StateFile, StoreError};

/// The plant's state file; it needs only to survive the plant's process, so saves do not
/// wait for the disk.
pub const STATE: StateFile = StateFile {
    file: "plant-state.postcard",
    what: "plant",
    format: 1,
    sync: false,
};

/// Frames a restarted vision can get again: more than a move's (a move is cut off after
/// `max_move_s`, 150 frames at the shipped profiles).
pub const FRAME_CACHE: usize = 512;
/// Truths a restarted experiment can get again: a whole goal's, in either setup.
pub const TRUTH_CACHE: usize = 4096;

#[derive(Debug, thiserror::Error)]
pub enum ServiceError {
    #[error(transparent)]
    Bus(#[from] BusError),
    #[error(transparent)]
    Store(#[from] StoreError),
    #[error("resuming the plant: {0}")]
    Resume(#[from] gannet_sim::SimError),
}

struct Outs {
    frames: Publisher<CameraFrame>,
    states: Publisher<JointState>,
    truths: Publisher<GroundTruth>,
}

/// Runs the plant service until `shutdown` fires; with `keep`, resumes from its state and
/// saves it before each input it acts on.
pub async fn run(
    bus: Bus,
    plant: Plant,
    keep: Option<Keep>,
    mut shutdown: Shutdown,
) -> Result<(), ServiceError> {
    let keys = bus.keys().clone();
    let saved = match &keep {
        Some(k) => STATE.load_for::<PlantState>(&k.dir, &k.id)?,
        None => None,
    };
    let (plant, first) = match saved {
        Some(s) => {
            let (p, out) = Plant::resume(plant.sim, &s)?;
            tracing::info!(at = ?p.at(), "plant resumed from its state; publishing its last input's frames again");
            (p, out)
        }
        None => (plant, Vec::new()),
    };
    let mut goals = bus.subscribe_ordered::<Goal>(&keys.goal()).await?;
    let mut cmds = bus
        .subscribe_ordered::<JointCommand>(&keys.command())
        .await?;
    let outs = Outs {
        frames: bus
            .cached_publisher::<CameraFrame>(&keys.frame(), FRAME_CACHE)
            .await?,
        states: bus.publisher::<JointState>(&keys.state()).await?,
        truths: bus
            .cached_publisher::<GroundTruth>(&keys.truth(), TRUTH_CACHE)
            .await?,
    };
    let _alive = bus.alive().await?;
    publish(&bus, &outs, first).await?;
    let mut svc = Service {
        plant,
        keep,
        refusals: Throttle::default(),
        save_errors: Throttle::default(),
    };
    let mut reask = Reask::new();
    let mut inputs = asked(&bus).await?;
    loop {
        for input in inputs {
            let out = svc.on(input);
            if !out.is_empty() {
                reask.progressed();
            }
            publish(&bus, &outs, out).await?;
        }
        inputs = tokio::select! {
            _ = shutdown.wait() => break,
            g = goals.recv() => match g { Some(g) => vec![Input::Goal(g)], None => break },
            c = cmds.recv() => match c { Some(c) => vec![Input::Command(c)], None => break },
            _ = reask.due() => {
                reask.asked();
                asked(&bus).await?
            }
        };
    }
    Ok(())
}

/// The newest goals and commands of their caches, in the order the plant takes them.
async fn asked(bus: &Bus) -> Result<Vec<Input>, BusError> {
    let keys = bus.keys();
    let mut v: Vec<Input> = bus
        .history::<Goal>(&keys.goal(), Some(4), Reask::TIMEOUT)
        .await?
        .into_iter()
        .map(Input::Goal)
        .collect();
    v.extend(
        bus.history::<JointCommand>(&keys.command(), Some(4), Reask::TIMEOUT)
            .await?
            .into_iter()
            .map(Input::Command),
    );
    v.sort_by_key(order);
    Ok(v)
}

/// Inputs in the order the plant takes them: a goal before its steps.
fn order(i: &Input) -> (u32, u32) {
    match i {
        Input::Goal(g) => (g.index, 0),
        Input::Command(c) => (c.goal, c.step),
    }
}

struct Service {
    plant: Plant,
    keep: Option<Keep>,
    refusals: Throttle,
    save_errors: Throttle,
}

impl Service {
    /// Admits, saves and acts on one input; what to publish.
    fn on(&mut self, input: Input) -> Vec<Out> {
        match self.plant.admit(&input) {
            Ok(()) => {}
            Err(Refusal::Stale) => return Vec::new(),
            Err(why) => {
                if let Some(held) = self.refusals.check(std::time::Instant::now()) {
                    tracing::warn!(input = ?order(&input), at = ?self.plant.at(), refused = ?self.plant.refused, held_back = held, "plant refused an input: {why}");
                }
                return Vec::new();
            }
        }
        if let Some(k) = &self.keep {
            if let Err(e) = STATE.save(&k.dir, &k.id, &self.plant.before(&input)) {
                if let Some(held) = self.save_errors.check(std::time::Instant::now()) {
                    tracing::error!(
                        held_back = held,
                        "plant cannot save its state (a restart would lose its place): {e}"
                    );
                }
            }
        }
        match self.plant.act(&input) {
            Ok(o) => o,
            Err(e) => {
                tracing::error!(input = ?order(&input), "plant cannot act on the input: {e}");
                Vec::new()
            }
        }
    }
}

/// Publishes a batch: truth and state first (they belong to the settled frame that ends it).
async fn publish(bus: &Bus, outs: &Outs, out: Vec<Out>) -> Result<(), BusError> {
    for o in &out {
        match o {
            Out::Truth(t) => {
                let mut t = t.clone();
                t.header = bus.header();
                outs.truths.put(&t).await?;
            }
            Out::State(s) => {
                let mut s = s.clone();
                s.header = bus.header();
                outs.states.put(&s).await?;
            }
            Out::Frame(_) => {}
        }
    }
    for o in out {
        if let Out::Frame(mut f) = o {
            f.header = bus.header();
            outs.frames.put(&f).await?;
        }
    }
    Ok(())
}
