//! Helpers of the cross-service tests: the workspace root and a default setup.

use std::path::PathBuf;

use gannet::config::{RunFile, SetupArg};
use gannet::setup::Setup;

/// The workspace root (tests run from their crate's folder).
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// A Setup I run of `robot` (a built-in name, or a URDF's path under the workspace root)
/// with `seed` and every other setting at its default.
pub fn setup(robot: &str, seed: u64) -> Setup {
    setup_of(SetupArg::Reach, robot, seed)
}

/// Setup I in lockstep with the learned controller: `goals` goals of the built-in arm with
/// `seed`, the camera never turned.
pub fn learned_reach(seed: u64, goals: u32) -> Vec<gannet_experiment::GoalRecord> {
    let s = setup("oscar6", seed);
    let services = s.services(gannet::setup::ControllerArg::Learned);
    gannet::lockstep::run(&s, services, s.experiment(goals, u32::MAX, 45.0), |_| {})
        .expect("the run ends")
}

/// A Setup II run of the built-in arm with `seed`, every other setting at its default.
pub fn land_setup(seed: u64) -> Setup {
    setup_of(SetupArg::Land, "oscar6", seed)
}

fn setup_of(which: SetupArg, robot: &str, seed: u64) -> Setup {
    let mut run = RunFile {
        setup: which,
        seed,
        ..RunFile::default()
    };
    if robot.ends_with(".urdf") {
        run.robot.urdf = root().join(robot).display().to_string();
    } else {
        run.robot.urdf = robot.to_string();
    }
    Setup::load(&run).expect("robot loads")
}

/// A goal's first settled observation, the object seen off-centre at its start joints: what a
/// test hands a controller to see whether (and when) it commands.
pub fn first_observation(
    header: gannet_schema::Header,
    goal: &gannet_schema::Goal,
) -> gannet_schema::Observation {
    let joints_rad = goal
        .scene
        .as_ref()
        .map(|s| s.start_joints_rad.clone())
        .unwrap_or_default();
    gannet_schema::Observation {
        header,
        goal: goal.index,
        step: 0,
        frame: 0,
        settled: true,
        sim_time_s: 0.0,
        joints_rad,
        visible: true,
        touches_border: false,
        xi: gannet_schema::Xi {
            x_px: 30.0,
            y_px: -20.0,
            area_px: 900.0,
        },
        velocities_rad_s: vec![],
        accelerations_rad_s2: vec![],
        edge: None,
        land_at_s: None,
        learn_every: 0,
    }
}

/// A test's seat on the bus in the experiment's place: it hears the controller's commands
/// and puts goals and settled observations (vision's, as a step-mode controller reads them).
#[allow(missing_debug_implementations)] // the bus's publishers and subscribers are not Debug
pub struct Experimenter {
    pub bus: gannet_bus::Bus,
    pub cmds: gannet_bus::Subscriber<gannet_schema::JointCommand>,
    pub goals: gannet_bus::Publisher<gannet_schema::Goal>,
    pub obs: gannet_bus::Publisher<gannet_schema::Observation>,
}

impl Experimenter {
    pub async fn open(client: &gannet_bus::ZenohOptions, robot: &str) -> Self {
        let bus = gannet_bus::Bus::open(client, robot, "experiment")
            .await
            .expect("bus opens");
        let keys = bus.keys().clone();
        Self {
            cmds: bus.subscribe(&keys.command()).await.expect("subscribes"),
            goals: bus.publisher(&keys.goal()).await.expect("publishes"),
            obs: bus.publisher(&keys.settled()).await.expect("publishes"),
            bus,
        }
    }
}

/// A Zenoh router on a free loopback port, and the options of a client of it (no multicast
/// scouting, so parallel tests never find each other).
pub async fn loopback_router() -> (zenoh::Session, gannet_bus::ZenohOptions) {
    let port = gannet_bus::free_port().expect("a free port");
    let config = gannet_bus::ZenohOptions::loopback_router(port)
        .to_config()
        .expect("router config");
    let router = zenoh::open(config).await.expect("router opens");
    (router, gannet_bus::ZenohOptions::loopback_client(port))
}
