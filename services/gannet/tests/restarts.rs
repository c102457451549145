//! Every service restartable with the same results. In `gannet launch` of the shipped local
//! deployments (moved to a free port), one process is SIGKILLed at a random goal; the launch
//! restarts it, the run finishes by itself, and its records equal, bit for bit, those of the
//! undisturbed run of the same seed (played in lockstep here, which the bus equals). Also in
//! a launch: a frozen service makes the run stop with its name, and commands forged for the
//! plant are refused or kept within its envelope, and reported.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use common::{report, root, scratch, spawn_logged, wait, Kill};
use gannet_bus::{free_port, Bus, ZenohOptions};
use gannet_schema::{GoalResult, JointCommand};

/// When the victim is killed once its goal is under way.
#[derive(Debug, Clone, Copy, PartialEq)]
enum When {
    /// As the goal's first result-free moment comes: its goal just went out.
    GoalStart,
    /// Right as a command of the goal (or a later one), its second step or later, is seen:
    /// the plant is executing it, between the command and its frames, with the arm away from
    /// where the goal put it.
    MidStep,
}

/// A goal in `lo..hi`, different from run to run (printed, so a failure can be replayed).
fn random_goal(lo: u32, hi: u32) -> u32 {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .subsec_nanos();
    lo + (nanos ^ std::process::id()) % (hi - lo)
}

/// The child of `parent` that runs `gannet <service> …`.
fn child_running(parent: u32, service: &str) -> Option<u32> {
    for e in std::fs::read_dir("/proc").ok()?.flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) else {
            continue;
        };
        // pid (comm) state ppid …; comm may hold spaces, so read after the last ')'.
        let ppid = stat
            .rsplit_once(')')
            .and_then(|(_, rest)| rest.split_whitespace().nth(1))
            .and_then(|p| p.parse::<u32>().ok());
        if ppid != Some(parent) {
            continue;
        }
        let cmd = std::fs::read(format!("/proc/{pid}/cmdline")).unwrap_or_default();
        let args: Vec<&[u8]> = cmd.split(|&b| b == 0).collect();
        if args.get(1) == Some(&service.as_bytes()) {
            return Some(pid);
        }
    }
    None
}

/// The shipped launch file `name`, moved from its port to `port`, written into `dir`.
fn launch_file(name: &str, port: u16, dir: &Path) -> PathBuf {
    launch_file_with(name, port, dir, "")
}

/// The same, with `extra` (quoted arguments, comma first) appended to its `common`.
fn launch_file_with(name: &str, port: u16, dir: &Path, extra: &str) -> PathBuf {
    let text = std::fs::read_to_string(root().join("deploy").join(name)).unwrap();
    let moved = text
        .replace("tcp/127.0.0.1:7447", &format!("tcp/127.0.0.1:{port}"))
        .replace("tcp/127.0.0.1:7448", &format!("tcp/127.0.0.1:{port}"))
        .replace(r#""--seed", "1""#, &format!(r#""--seed", "1"{extra}"#));
    assert_ne!(moved, text, "{name} names its router's endpoint");
    let p = dir.join(name);
    std::fs::write(&p, moved).unwrap();
    p
}

/// Runs `file` (a shipped launch file) for `goals` goals of `seed`, kills `victim` once goal
/// `at` is under way, and returns the report's records and the run folder.
async fn killed(
    file: &str,
    seed: u64,
    goals: u32,
    victim: &str,
    at: u32,
    when: When,
) -> (serde_json::Value, PathBuf) {
    let port = free_port().unwrap();
    let dir = scratch(&format!(
        "restart-{}-{victim}-{when:?}",
        file.trim_end_matches(".toml")
    ));
    let (out, log) = (dir.join("run"), dir.join("launch.log"));
    let launch_toml = launch_file(file, port, &dir);
    let (seed_s, goals_s) = (seed.to_string(), goals.to_string());
    let mut launch = Kill(vec![spawn_logged(
        &[
            "launch".as_ref(),
            launch_toml.as_os_str(),
            "--seed".as_ref(),
            seed_s.as_ref(),
            "--goals".as_ref(),
            goals_s.as_ref(),
            "--out".as_ref(),
            out.as_os_str(),
        ],
        &log,
    )]);
    let launch_pid = launch.0[0].id();
    eprintln!(
        "{file}: killing {victim} ({when:?}) at goal {at} of {goals}, seed {seed}; log {log:?}"
    );

    // Watch the results (and commands) like a monitor.
    let me = Bus::open(&ZenohOptions::loopback_client(port), "oscar6", "monitor")
        .await
        .unwrap();
    let keys = me.keys().clone();
    let mut results = me.subscribe::<GoalResult>(&keys.result()).await.unwrap();
    let mut cmds = me.subscribe::<JointCommand>(&keys.command()).await.unwrap();
    let deadline = tokio::time::Instant::now() + Duration::from_secs(300);
    let mut killed = false;
    while !killed {
        tokio::select! {
            r = results.recv() => {
                let r = r.unwrap();
                if r.index + 1 >= at && when == When::GoalStart {
                    killed = kill(launch_pid, victim);
                }
            }
            c = cmds.recv() => {
                let c = c.unwrap();
                if c.goal >= at && c.step >= 2 && when == When::MidStep {
                    killed = kill(launch_pid, victim);
                }
            }
            _ = tokio::time::sleep_until(deadline) => {
                panic!("goal {at} never came; log:\n{}", std::fs::read_to_string(&log).unwrap_or_default())
            }
        }
    }
    let status = wait(&mut launch.0[0], Duration::from_secs(300), "the launch");
    let text = std::fs::read_to_string(&log).unwrap_or_default();
    assert!(
        status.success(),
        "the launch failed ({status}); log:\n{text}"
    );
    assert!(
        text.contains(&format!("[launch] {victim} exited (signal: 9")),
        "{victim} was killed and restarted; log:\n{text}"
    );
    (report(&out)["goals"].clone(), dir)
}

/// Kills the launch's child that runs `service`; whether there was one.
fn kill(launch: u32, service: &str) -> bool {
    let Some(pid) = child_running(launch, service) else {
        return false;
    };
    Command::new("kill")
        .args(["-KILL", &pid.to_string()])
        .status()
        .unwrap()
        .success()
}

/// What a killed Setup I run's learner says it missed: (frames, goals).
type Missed = (u64, u64);

/// A Setup I launch of 60 goals with `victim` killed at a random goal: its records equal the
/// undisturbed run's.
async fn reach(victim: &str, seed: u64, when: When) -> Missed {
    const GOALS: u32 = 60;
    let at = random_goal(5, 50);
    let (got, dir) = killed("local.toml", seed, GOALS, victim, at, when).await;
    let want = serde_json::to_value(common::reach_lockstep(seed, GOALS)).unwrap();
    assert!(
        got == want,
        "Setup I, {victim} killed at goal {at}: the records differ from the undisturbed run's ({dir:?})"
    );
    let (_, s) = gannet_learner::store::load(&dir.join("run/state/learner"))
        .unwrap()
        .unwrap();
    std::fs::remove_dir_all(dir).ok();
    (s.missed_frames, s.missed_goals)
}

/// The same for a Setup II launch of 16 goals.
async fn land(victim: &str, seed: u64, when: When) {
    const GOALS: u32 = 16;
    let at = random_goal(3, 13);
    let (got, dir) = killed("land.toml", seed, GOALS, victim, at, when).await;
    let want = serde_json::to_value(common::land_lockstep(seed, GOALS)).unwrap();
    assert!(
        got == want,
        "Setup II, {victim} killed at goal {at}: the records differ from the undisturbed run's ({dir:?})"
    );
    std::fs::remove_dir_all(dir).ok();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_killed_plant_resumes_the_arm_where_it_was() {
    reach("plant", 2, When::GoalStart).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_plant_killed_between_a_command_and_its_frames_acts_on_it_again() {
    reach("plant", 3, When::MidStep).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_killed_vision_takes_the_frames_it_missed_from_the_plant() {
    reach("vision", 4, When::MidStep).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_killed_controller_takes_its_goal_from_the_start_on_the_same_weights() {
    reach("controller", 5, When::MidStep).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_killed_learner_resumes_from_its_state() {
    reach("learner", 6, When::GoalStart).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_killed_experiment_goes_on_from_the_goal_under_way() {
    reach("experiment", 7, When::MidStep).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_killed_router_loses_nothing() {
    assert_eq!(
        reach("router", 8, When::MidStep).await,
        (0, 0),
        "the learner lost nothing across the router's restart"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_landing_survives_a_killed_plant() {
    land("plant", 1, When::MidStep).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_landing_survives_a_killed_controller() {
    land("controller", 2, When::MidStep).await;
}

/// Sends `signal` to the launch's child that runs `service`, if it runs.
fn signal(launch: u32, service: &str, signal: &str) -> bool {
    child_running(launch, service).is_some_and(|pid| {
        Command::new("kill")
            .args([signal, &pid.to_string()])
            .status()
            .is_ok_and(|s| s.success())
    })
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_stalled_loop_names_its_waiter_writes_the_goals_played_and_fails() {
    let port = free_port().unwrap();
    let dir = scratch("stall");
    let (out, log) = (dir.join("run"), dir.join("launch.log"));
    let file = launch_file_with(
        "local.toml",
        port,
        &dir,
        r#", "--set", "stall_timeout_s=3""#,
    );
    let mut launch = Kill(vec![spawn_logged(
        &[
            "launch".as_ref(),
            file.as_os_str(),
            "--goals".as_ref(),
            "60".as_ref(),
            "--out".as_ref(),
            out.as_os_str(),
        ],
        &log,
    )]);
    let pid = launch.0[0].id();
    let me = Bus::open(&ZenohOptions::loopback_client(port), "oscar6", "monitor")
        .await
        .unwrap();
    let mut results = me
        .subscribe::<GoalResult>(&me.keys().result())
        .await
        .unwrap();
    // The controller freezes (alive, token held, but silent) once goal 10 is under way.
    let deadline = tokio::time::Instant::now() + Duration::from_secs(120);
    loop {
        tokio::select! {
            r = results.recv() => if r.unwrap().index >= 9 { break },
            _ = tokio::time::sleep_until(deadline) => panic!("goal 10 never came"),
        }
    }
    assert!(signal(pid, "controller", "-STOP"));
    let status = wait(&mut launch.0[0], Duration::from_secs(120), "the launch");
    let text = std::fs::read_to_string(&log).unwrap();
    assert!(!status.success(), "a stalled run fails; log:\n{text}");
    assert!(
        text.contains(
            "no progress for 3 s: waiting on the controller (gannet/oscar6/controller/command)"
        ),
        "the waiter, its key and goal are named; log:\n{text}"
    );
    let played = report(&out)["goals"].as_array().unwrap().len();
    assert!(
        (10..60).contains(&played),
        "the goals played are reported: {played}"
    );
    drop(launch);
    std::fs::remove_dir_all(dir).ok();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn commands_forged_for_the_plant_are_refused_or_kept_in_its_envelope_and_reported() {
    use gannet_schema::{encode, CommandKind, JointState};
    let port = free_port().unwrap();
    let dir = scratch("forged");
    let (out, log) = (dir.join("run"), dir.join("launch.log"));
    let file = launch_file("local.toml", port, &dir);
    let mut launch = Kill(vec![spawn_logged(
        &[
            "launch".as_ref(),
            file.as_os_str(),
            "--goals".as_ref(),
            "30".as_ref(),
            "--out".as_ref(),
            out.as_os_str(),
        ],
        &log,
    )]);
    let me = Bus::open(&ZenohOptions::loopback_client(port), "oscar6", "monitor")
        .await
        .unwrap();
    let keys = me.keys().clone();
    let mut results = me.subscribe::<GoalResult>(&keys.result()).await.unwrap();
    let mut states = me.subscribe::<JointState>(&keys.state()).await.unwrap();
    let mut weights = me
        .subscribe::<gannet_schema::Weights>(&keys.weights())
        .await
        .unwrap();
    let model = common::default_setup(gannet::config::SetupArg::Reach, 1).model;
    let forge = |goal, step, v: f64| JointCommand {
        header: gannet_schema::Header::now(0),
        goal,
        step,
        kind: CommandKind::DeltaPosition,
        values: vec![v, -v, v],
    };
    // As each goal starts: a command for a step no goal is at, one beyond any joint's reach,
    // and one that pre-empts the controller's first move (the bus cannot tell it from the
    // controller's; the plant obeys it, within its envelope). Once, weights forged as the
    // learner's next.
    let (mut forged, mut outside, mut weights_forged) = (0, Vec::new(), false);
    let deadline = tokio::time::Instant::now() + Duration::from_secs(240);
    while forged < 11 {
        tokio::select! {
            r = results.recv() => {
                let next = r.unwrap().index + 1;
                for c in [forge(next, u32::MAX, 0.01), forge(next, 1, 1e4), forge(next, 1, 0.02)] {
                    me.session().put(keys.command(), encode(&c).unwrap()).await.unwrap();
                }
                forged += 1;
            }
            w = weights.recv() => {
                // The learner's next version and epoch, with its own step limit of 100 rad
                // and outputs that overflow: the controller caps the steps, holds the arm
                // still for what is not finite, and the plant stays in its envelope.
                let mut w = w.unwrap();
                if w.samples > 0 && forged == 3 && w.net.is_some() {
                    w.version += 1;
                    w.step_limit_rad = vec![100.0; w.step_limit_rad.len()];
                    if let Some(n) = w.net.as_mut() {
                        n.output_scale.iter_mut().for_each(|s| *s = f64::MAX);
                    }
                    me.session().put(keys.weights(), encode(&w).unwrap()).await.unwrap();
                    forged += 1;
                    weights_forged = true;
                }
            }
            s = states.recv() => {
                let s = s.unwrap();
                for (j, q) in model.chain.joints.iter().zip(&s.position_rad) {
                    if *q < j.lower - 1e-9 || *q > j.upper + 1e-9 {
                        outside.push((s.goal, s.step, *q));
                    }
                }
            }
            _ = tokio::time::sleep_until(deadline) => panic!("the run did not get to goal 10"),
        }
    }
    let status = wait(&mut launch.0[0], Duration::from_secs(240), "the launch");
    let text = std::fs::read_to_string(&log).unwrap();
    assert!(status.success(), "the run finishes; log:\n{text}");
    assert!(weights_forged, "the forged weights went out");
    assert!(outside.is_empty(), "joints left their limits: {outside:?}");
    let held = plain(&text)
        .split("held_still=")
        .skip(1)
        .any(|rest| rest.starts_with(|c: char| c.is_ascii_digit() && c != '0'));
    assert!(
        held,
        "the overflowing network's commands were held still; log:\n{text}"
    );
    let report = report(&out);
    let refused = &report["plant_refused"];
    let not_next = refused["not_next"].as_u64().unwrap();
    assert!(
        not_next >= 10,
        "the report says what the plant refused: {refused}"
    );
    eprintln!("plant_refused: {refused}");
    drop(launch);
    std::fs::remove_dir_all(dir).ok();
}

/// `text` without its terminal colour codes (ESC [ … m).
fn plain(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut chars = text.chars();
    while let Some(c) = chars.next() {
        if c == '\u{1b}' {
            chars.by_ref().find(|&c| c == 'm');
        } else {
            out.push(c);
        }
    }
    out
}
