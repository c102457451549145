//! Every service as its own process on this machine, joined by `gannet router` on loopback:
//! the run folder is written and its records equal those of the same seed run in one thread.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::process::Command;
use std::time::Duration;

use common::{reach_lockstep, reach_lockstep_with, records, root, spawn, wait, Kill};
use gannet::bench::client_args;

/// A router and the five services as processes on loopback, each given `run` (the run's
/// settings); plays `goals` goals into a fresh folder named after `name` and returns it.
fn five_processes(name: &str, run: &[&str], goals: u32) -> std::path::PathBuf {
    let port = gannet_bus::free_port().unwrap();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let out = std::env::temp_dir().join(format!("gannet-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let mut client: Vec<&str> = client_args(&endpoint).to_vec();
    client.extend(run);
    let mut kids = Kill(vec![spawn(&[
        "router",
        "-l",
        &endpoint,
        "--no-multicast-scouting",
    ])]);
    for svc in ["plant", "vision", "controller", "learner"] {
        let mut a = vec![svc];
        a.extend(&client);
        kids.0.push(spawn(&a));
    }
    let goals = goals.to_string();
    let mut a = vec![
        "experiment",
        "--goals",
        &goals,
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ];
    a.extend(&client);
    let mut exp = spawn(&a);
    let status = wait(&mut exp, Duration::from_secs(120), "the experiment");
    assert!(status.success());
    drop(kids);
    out
}

#[test]
fn five_processes_and_a_router_play_the_same_run() {
    let out = five_processes("procs", &["--seed", "5"], 10);
    let over_processes = records(&out);
    let direct = reach_lockstep(5, 10);
    assert_eq!(over_processes, direct);
    std::fs::remove_dir_all(&out).ok();
}

/// A peer of the learned controller keeps its estimate in the controller's process from goal
/// to goal: over five processes, and over Zenoh in one, the records equal the lockstep run's.
#[test]
fn the_peers_play_the_same_run_over_processes_as_in_lockstep() {
    use gannet::config::ControllerArg;
    let goals = 8;
    // Broyden's peer, five processes; every process reads the policy from the run's settings.
    let out = five_processes(
        "peers",
        &["--seed", "4", "--set", "controller.policy=broyden"],
        goals,
    );
    let report = common::report(&out);
    assert_eq!(report["controller"], "broyden");
    let direct = reach_lockstep_with(4, goals, ControllerArg::Broyden);
    assert_eq!(records(&out), direct);
    // The lockstep run is the peer's own, not the learned controller's.
    assert_ne!(direct, common::reach_lockstep(4, goals));
    std::fs::remove_dir_all(&out).ok();

    // The IBVS peer, `gannet up` over Zenoh in one process.
    let out = std::env::temp_dir().join(format!("gannet-ibvs-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let mut up = spawn(&[
        "up",
        "--quiet",
        "--seed",
        "4",
        "--goals",
        &goals.to_string(),
        "--controller",
        "ibvs",
        "--set",
        "reach.experiment.oracle_goals=0",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(wait(&mut up, Duration::from_secs(120), "gannet up").success());
    assert_eq!(
        records(&out),
        reach_lockstep_with(4, goals, ControllerArg::Ibvs)
    );
    std::fs::remove_dir_all(&out).ok();
}

/// `gannet launch` with a launch file like deploy/local.toml (on a free port): the run equals
/// the in-thread one, and a process that dies is restarted with a line that says so.
#[test]
fn launch_runs_the_loop_and_restarts_what_dies() {
    let port = gannet_bus::free_port().unwrap();
    let shipped = std::fs::read_to_string(root().join("deploy/local.toml")).unwrap();
    let dir = std::env::temp_dir().join(format!("gannet-launch-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    // The shipped file on another port, plus a process that always fails at once.
    let text = shipped.replace("7447", &port.to_string())
        + "\n[[process]]\nname = \"flaky\"\nargs = [\"hz\", \"gannet/**\", \"--window\", \"-1\"]\ncommon = false\n";
    let file = dir.join("launch.toml");
    std::fs::write(&file, text).unwrap();
    let out = dir.join("run");
    let o = Command::new(env!("CARGO_BIN_EXE_gannet"))
        .args([
            "launch",
            file.to_str().unwrap(),
            "--seed",
            "6",
            "--goals",
            "8",
            "--out",
            out.to_str().unwrap(),
        ])
        .current_dir(root())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{stdout}\n{stderr}");
    assert!(
        stdout.contains("[experiment]"),
        "logs are prefixed: {stdout}"
    );
    assert!(
        stderr.contains("[launch] flaky exited") && stderr.contains("restarting in"),
        "{stderr}"
    );
    let launched = records(&out);
    let direct = reach_lockstep(6, 8);
    assert_eq!(launched, direct);
    std::fs::remove_dir_all(&dir).ok();
}
