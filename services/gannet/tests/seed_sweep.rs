//! `gannet sweep`: one run per seed, the same figures however many run at once, each seed's
//! run the run `gannet up` gives alone, and failures named.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::Path;
use std::time::Duration;

use common::{land_lockstep, reach_lockstep, scratch, spawn_logged, wait};

/// `gannet sweep ARGS --quiet --out DIR/NAME`: whether it succeeded, its output, its folder.
fn sweep(dir: &Path, name: &str, args: &[&str]) -> (bool, String, std::path::PathBuf) {
    let out = dir.join(name);
    let log = dir.join(format!("{name}.log"));
    let mut full = vec!["sweep", "--quiet", "--out", out.to_str().unwrap()];
    full.extend(args);
    let mut c = spawn_logged(&full, &log);
    let status = wait(&mut c, Duration::from_secs(600), name);
    (
        status.success(),
        std::fs::read_to_string(&log).unwrap_or_default(),
        out,
    )
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// A figure's value for `seed` in a sweep.json figure.
fn at_seed(figure: &serde_json::Value, seed: u64) -> serde_json::Value {
    figure["per_seed"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p[0] == seed)
        .unwrap_or_else(|| panic!("no seed {seed} in {figure}"))[1]
        .clone()
}

/// The figure called `name` among a sweep.json's `figures`.
fn named<'a>(figures: &'a serde_json::Value, name: &str) -> &'a serde_json::Value {
    figures
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f["name"] == name)
        .unwrap_or_else(|| panic!("no figure {name:?} in {figures}"))
}

/// Every figure's value for `seed`, in order.
fn seed_values(figures: &serde_json::Value, seed: u64) -> Vec<serde_json::Value> {
    figures
        .as_array()
        .unwrap()
        .iter()
        .map(|f| at_seed(f, seed))
        .collect()
}

#[test]
fn two_seeds_at_once_give_what_they_give_one_at_a_time_and_alone() {
    let dir = scratch("seed-sweep");
    let (ok1, log1, one) = sweep(
        &dir,
        "one",
        &["--seeds", "1-2", "--jobs", "1", "--", "--goals", "12"],
    );
    assert!(ok1, "{log1}");
    let (ok2, log2, two) = sweep(
        &dir,
        "two",
        &["--seeds", "1-2", "--jobs", "2", "--", "--goals", "12"],
    );
    assert!(ok2, "{log2}");
    let (a, b) = (json(&one.join("sweep.json")), json(&two.join("sweep.json")));
    assert_eq!(a["setup"], "reach");
    assert_eq!((a["jobs"].as_u64(), b["jobs"].as_u64()), (Some(1), Some(2)));
    assert_eq!(
        a["figures"], b["figures"],
        "the figures do not depend on --jobs"
    );
    assert!(
        one.join("sweep.svg").exists() && log1.contains("goals lost"),
        "{log1}"
    );
    // Each seed's run is the lockstep run of that seed.
    for seed in [1u64, 2] {
        let report = json(&two.join(format!("seed-{seed}/report.json")));
        let want = serde_json::to_value(reach_lockstep(seed, 12)).unwrap();
        assert_eq!(report["goals"], want, "seed {seed}");
        let lost = want
            .as_array()
            .unwrap()
            .iter()
            .filter(|g| g["end"] == "Lost")
            .count() as f64;
        let fig = named(&a["figures"], "goals lost");
        let got = at_seed(fig, seed).as_f64();
        assert_eq!(got, Some(lost), "seed {seed}: {fig}");
    }
    // Seeds beside are run the same way and reported apart.
    let (ok3, log3, apart) = sweep(
        &dir,
        "apart",
        &["--seeds", "2", "--beside", "1", "--", "--goals", "12"],
    );
    assert!(ok3, "{log3}");
    assert!(log3.contains("beside, seeds 1:"), "{log3}");
    let c = json(&apart.join("sweep.json"));
    assert_eq!(c["figures"][0]["per_seed"].as_array().unwrap().len(), 1);
    assert_eq!(
        seed_values(&c["beside_figures"], 1),
        seed_values(&a["figures"], 1)
    );
    assert_eq!(seed_values(&c["figures"], 2), seed_values(&a["figures"], 2));
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn a_sweep_over_zenoh_gives_the_lockstep_records() {
    let dir = scratch("seed-sweep-bus");
    let (ok, log, out) = sweep(
        &dir,
        "bus",
        &["--seeds", "4", "--bus", "--", "--goals", "6"],
    );
    assert!(ok, "{log}");
    let s = json(&out.join("sweep.json"));
    assert_eq!(s["bus"], true);
    let report = json(&out.join("seed-4/report.json"));
    let want = serde_json::to_value(reach_lockstep(4, 6)).unwrap();
    assert_eq!(report["goals"], want);
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn a_landing_sweep_scores_each_seeds_landings() {
    let dir = scratch("seed-sweep-land");
    let (ok, log, out) = sweep(
        &dir,
        "land",
        &["--seeds", "3", "--", "--setup", "land", "--goals", "3"],
    );
    assert!(ok, "{log}");
    let s = json(&out.join("sweep.json"));
    assert_eq!(s["setup"], "land");
    let want = land_lockstep(3, 3);
    let mean = want.iter().map(|g| g.distance_at_tau_m * 1e3).sum::<f64>() / 3.0;
    let fig = named(&s["figures"], "mean distance at τd, goals 1-3");
    let got = fig["median"].as_f64().unwrap();
    assert!(
        (got - mean).abs() < 1e-9 * mean.max(1.0),
        "{got} against {mean}"
    );
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn a_seed_that_fails_is_named_with_its_log_and_the_sweep_fails() {
    let dir = scratch("seed-sweep-fail");
    // Far too little time for a run: every seed is stopped.
    let (ok, log, out) = sweep(
        &dir,
        "late",
        &[
            "--seeds",
            "1-2",
            "--seed-timeout",
            "0.001",
            "--",
            "--goals",
            "50",
        ],
    );
    assert!(!ok, "{log}");
    assert!(
        log.contains("2 of 2 seeds failed") && log.contains("seed-1.log"),
        "{log}"
    );
    let s = json(&out.join("sweep.json"));
    assert_eq!(s["failed"].as_array().unwrap().len(), 2, "{s}");
    // What the sweep sets itself is refused before anything runs.
    let (ok, log, out) = sweep(&dir, "own", &["--", "--seed", "4"]);
    assert!(!ok && log.contains("--seeds"), "{log}");
    assert!(!out.join("sweep.json").exists());
    let (ok, log, _) = sweep(&dir, "backwards", &["--seeds", "5-2"]);
    assert!(!ok && log.contains("backwards"), "{log}");
    let (ok, log, _) = sweep(&dir, "twice", &["--seeds", "1-3", "--beside", "3-4"]);
    assert!(!ok && log.contains("--beside: seed 3"), "{log}");
    std::fs::remove_dir_all(dir).ok();
}
