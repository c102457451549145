//! A noise sweep plays its levels at once where cores allow, and each level gives what it
//! gives played alone.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::time::Duration;

use common::{scratch, spawn_logged, wait};

/// `gannet up --setup land --noise-sweep 0:2 --goals 3 ARGS` in `dir`; its noise.json.
fn sweep(dir: &std::path::Path, name: &str, args: &[&str]) -> serde_json::Value {
    let out = dir.join(name);
    let log = dir.join(format!("{name}.log"));
    let mut full = vec![
        "up",
        "--setup",
        "land",
        "--noise-sweep",
        "0:2",
        "--goals",
        "3",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ];
    full.extend(args);
    let mut c = spawn_logged(&full, &log);
    let status = wait(&mut c, Duration::from_secs(600), name);
    assert!(
        status.success(),
        "{name}: {}",
        std::fs::read_to_string(&log).unwrap_or_default()
    );
    serde_json::from_str(&std::fs::read_to_string(out.join("noise.json")).unwrap()).unwrap()
}

#[test]
fn levels_played_at_once_give_what_they_give_one_at_a_time() {
    let dir = scratch("sweep");
    let alone = sweep(&dir, "alone", &["--no-bus", "--jobs", "1"]);
    let levels = alone["levels"].as_array().unwrap();
    assert_eq!(levels.len(), 3);
    assert!(levels
        .iter()
        .all(|l| l["mean_distance_m"].as_f64().unwrap() > 0.0));
    assert_eq!(sweep(&dir, "together", &["--no-bus", "--jobs", "3"]), alone);
    assert_eq!(sweep(&dir, "over-zenoh", &["--jobs", "2"]), alone);
    std::fs::remove_dir_all(&dir).ok();
}
