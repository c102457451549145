//! `gannet echo --json` against a running `gannet up`: every line parses and names the type
//! its key carries.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// A run stopped when dropped, so that a failed assertion leaves none behind.
struct Stopped(std::process::Child);

impl Drop for Stopped {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Goals of the run the tools watch: more than a tool can take to connect.
const RUN_GOALS: &str = "20000";

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Runs the tool `args` (its Zenoh options appended) against a `gannet up` of `goals` goals
/// that listens on a free port, retrying until the tool connects; returns the tool's stdout.
/// The run is stopped once the tool is done: `goals` need only be enough that it outlasts a
/// busy machine's tries to connect (400 goals, about 15 s, did not once).
fn tool_against_up(goals: &str, args: &[&str]) -> String {
    let port = gannet_bus::free_port().unwrap();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let out = std::env::temp_dir().join(format!("gannet-tool-{}-{port}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let up = Stopped(
        Command::new(env!("CARGO_BIN_EXE_gannet"))
            .args([
                "up",
                "--goals",
                goals,
                "--set",
                "reach.experiment.oracle_goals=0",
                "--quiet",
                "-l",
                &endpoint,
                "--out",
                out.to_str().unwrap(),
            ])
            .current_dir(root())
            .stdout(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let t0 = Instant::now();
    // The tool's attempts to connect each wait for a timeout; start them once the router
    // listens, so they do not outlast the run.
    while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "gannet up never listened on {endpoint}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let text = loop {
        let o = Command::new(env!("CARGO_BIN_EXE_gannet"))
            .args(args)
            .args([
                "--mode",
                "client",
                "-e",
                &endpoint,
                "--no-multicast-scouting",
            ])
            .output()
            .unwrap();
        if o.status.success() {
            break String::from_utf8(o.stdout).unwrap();
        }
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "{args:?} never connected: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    drop(up);
    std::fs::remove_dir_all(&out).ok();
    text
}

#[test]
fn echo_json_names_the_right_types() {
    let text = tool_against_up(
        RUN_GOALS,
        &["echo", "gannet/**", "--json", "--count", "200"],
    );
    let want = |key: &str| match key.rsplit('/').next().unwrap() {
        "goal" => "Goal",
        "state" => "JointState",
        "frame" => "CameraFrame",
        "truth" => "GroundTruth",
        "observation" | "settled" => "Observation",
        "command" => "JointCommand",
        "weights" => "Weights",
        "result" => "GoalResult",
        other => panic!("unexpected topic {other}"),
    };
    let mut types = std::collections::BTreeSet::new();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 200);
    for line in lines {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        let key = v["key"].as_str().unwrap();
        assert_eq!(v["type"].as_str(), Some(want(key)), "{line}");
        assert!(v["message"]["header"]["version"].is_u64(), "{line}");
        types.insert(v["type"].as_str().unwrap().to_string());
    }
    // 200 messages of a running loop hold frames, observations and commands at least.
    for t in ["CameraFrame", "Observation", "JointCommand"] {
        assert!(types.contains(t), "{types:?}");
    }
}

#[test]
fn monitor_sees_the_services_and_their_rates() {
    let text = tool_against_up(RUN_GOALS, &["monitor", "--duration", "2"]);
    assert!(
        text.contains("alive: controller, experiment, learner, plant, vision"),
        "{text}"
    );
    assert!(
        text.contains("gannet/oscar6/vision/observation") && text.contains("msg/s"),
        "{text}"
    );
    assert!(text.contains("weights: version"), "{text}");
    assert!(
        text.contains("missed 0 frames and 0 goals"),
        "the learner's counts are shown: {text}"
    );
}
