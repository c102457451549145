//! What the process tests share: the checkout, spawning `gannet`, killing what was spawned.

#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use gannet::config::{ControllerArg, RunFile, SetupArg};
use gannet::lockstep;
use gannet::setup::Setup;

/// The checkout (the shipped `deploy/` is found from it).
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Children killed (and reaped) when dropped, so a failing test leaves nothing behind.
pub struct Kill(pub Vec<Child>);

impl Drop for Kill {
    fn drop(&mut self) {
        for c in &mut self.0 {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// `gannet ARGS` from the checkout, its stdout dropped, its stderr shown.
pub fn spawn(args: &[&str]) -> Child {
    spawn_with(Command::new(env!("CARGO_BIN_EXE_gannet")).args(args))
}

/// Spawns a prepared command from the checkout, stdout dropped, stderr shown.
pub fn spawn_with(cmd: &mut Command) -> Child {
    cmd.current_dir(root())
        .stdout(Stdio::null())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("gannet starts")
}

/// `gannet ARGS` from the checkout, its stdout and stderr both written to `log`.
pub fn spawn_logged<S: AsRef<std::ffi::OsStr>>(args: &[S], log: &Path) -> Child {
    let f = std::fs::File::create(log).unwrap();
    Command::new(env!("CARGO_BIN_EXE_gannet"))
        .args(args)
        .current_dir(root())
        .stdout(Stdio::from(f.try_clone().unwrap()))
        .stderr(Stdio::from(f))
        .spawn()
        .expect("gannet starts")
}

/// A new, empty scratch folder `gannet-<name>-<pid>` in the temporary directory.
pub fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("gannet-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A run folder's report.json.
pub fn report(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap()
}

/// Waits for `child` to exit, at most `limit`.
pub fn wait(child: &mut Child, limit: Duration, what: &str) -> std::process::ExitStatus {
    let t0 = Instant::now();
    loop {
        if let Some(s) = child.try_wait().unwrap() {
            return s;
        }
        assert!(t0.elapsed() < limit, "{what} did not finish in {limit:?}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// The default run of `setup` on the built-in OSCAR-6 with `seed`.
pub fn default_setup(setup: SetupArg, seed: u64) -> Setup {
    Setup::load(&RunFile {
        setup,
        seed,
        ..RunFile::default()
    })
    .unwrap()
}

/// The records of `goals` Setup I goals in lockstep (camera turned from goal 800).
pub fn reach_lockstep(seed: u64, goals: u32) -> Vec<gannet_experiment::GoalRecord> {
    reach_lockstep_with(seed, goals, ControllerArg::Learned)
}

/// The same, with `which` controller.
pub fn reach_lockstep_with(
    seed: u64,
    goals: u32,
    which: ControllerArg,
) -> Vec<gannet_experiment::GoalRecord> {
    let s = default_setup(SetupArg::Reach, seed);
    let task = s.experiment(goals, 800, 45.0);
    lockstep::run(&s, s.services(which), task, |_| {}).unwrap()
}

/// The records of `goals` Setup II goals in lockstep.
pub fn land_lockstep(seed: u64, goals: u32) -> Vec<gannet_experiment::LandRecord> {
    let s = default_setup(SetupArg::Land, seed);
    lockstep::run(
        &s,
        s.services(ControllerArg::Learned),
        s.landing(goals),
        |_| {},
    )
    .unwrap()
}

/// The goal records of a run folder's report.json.
pub fn records(out: &Path) -> Vec<gannet_experiment::GoalRecord> {
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    serde_json::from_value(report["goals"].clone()).unwrap()
}
