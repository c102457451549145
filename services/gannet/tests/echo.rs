//! `gannet echo --json` against a running `gannet up`: every line parses and names the type
//! its key carries.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

#[test]
fn echo_json_names_the_right_types() {
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let out = std::env::temp_dir().join(format!("gannet-echo-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let mut up = Command::new(env!("CARGO_BIN_EXE_gannet"))
        .args([
            "up",
            "--goals",
            "60",
            "--oracle-goals",
            "0",
            "--quiet",
            "-l",
            &endpoint,
            "--out",
            out.to_str().unwrap(),
        ])
        .current_dir(root())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    let text = loop {
        let o = Command::new(env!("CARGO_BIN_EXE_gannet"))
            .args([
                "echo",
                "gannet/**",
                "--json",
                "--count",
                "200",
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
            "echo never connected"
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    let _ = up.kill();
    let _ = up.wait();
    let want = |key: &str| match key.rsplit('/').next().unwrap() {
        "goal" => "Goal",
        "state" => "JointState",
        "frame" => "CameraFrame",
        "truth" => "GroundTruth",
        "observation" => "Observation",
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
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn monitor_sees_the_services_and_their_rates() {
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let out = std::env::temp_dir().join(format!("gannet-monitor-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let mut up = Command::new(env!("CARGO_BIN_EXE_gannet"))
        .args([
            "up",
            "--goals",
            "400",
            "--oracle-goals",
            "0",
            "--quiet",
            "-l",
            &endpoint,
            "--out",
            out.to_str().unwrap(),
        ])
        .current_dir(root())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    let text = loop {
        let o = Command::new(env!("CARGO_BIN_EXE_gannet"))
            .args([
                "monitor",
                "--duration",
                "2",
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
            "monitor never connected"
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    let _ = up.kill();
    let _ = up.wait();
    assert!(
        text.contains("alive: controller, experiment, learner, plant, vision"),
        "{text}"
    );
    assert!(
        text.contains("gannet/oscar6/vision/observation") && text.contains("msg/s"),
        "{text}"
    );
    assert!(text.contains("weights: version"), "{text}");
    std::fs::remove_dir_all(&out).ok();
}
