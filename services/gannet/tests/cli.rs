//! Bad input gets a clear error naming what is wrong, never a panic; good input writes a run
//! folder.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// `gannet ARGS` run in an empty folder of its own: nothing is found from the checkout.
fn gannet(args: &[&str]) -> (bool, String) {
    gannet_in(&tmp("cwd"), args)
}

fn gannet_in(dir: &Path, args: &[&str]) -> (bool, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_gannet"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("gannet runs");
    let text =
        String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    assert!(!text.contains("panicked"), "{text}");
    (out.status.success(), text)
}

/// A folder of the test's own under the system's temporary folder, removed when dropped.
struct Scratch(PathBuf);

impl std::ops::Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn tmp(name: &str) -> Scratch {
    static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let d = std::env::temp_dir().join(format!("gannet-cli-{}-{name}-{n}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    Scratch(d)
}

#[test]
fn a_missing_urdf_is_named() {
    let (ok, text) = gannet(&["up", "--robot", "no/such/arm.urdf", "--goals", "1"]);
    assert!(!ok);
    assert!(text.contains("no/such/arm.urdf"), "{text}");
}

#[test]
fn a_malformed_profile_is_named() {
    let d = tmp("profile");
    std::fs::copy(root().join("deploy/robots/oscar6.urdf"), d.join("arm.urdf")).unwrap();
    std::fs::write(d.join("arm.toml"), "robot = \"oscar6\"\ncamera_link = 4\n").unwrap();
    let urdf = d.join("arm.urdf");
    let (ok, text) = gannet(&["up", "--robot", urdf.to_str().unwrap(), "--goals", "1"]);
    assert!(!ok);
    assert!(
        text.contains("arm.toml") && text.contains("camera_link"),
        "{text}"
    );
}

#[test]
fn impossible_settings_are_refused_by_name() {
    let (ok, text) = gannet(&["up", "--goals", "many"]);
    assert!(!ok && text.contains("--goals"), "{text}");
    let (ok, text) = gannet(&["up", "--goals", "0"]);
    assert!(
        !ok && text.contains("--goals") && text.contains("at least 1"),
        "{text}"
    );
    for (setup, set, name) in [
        (
            "reach",
            "reach.experiment.rotate_camera_deg=nan",
            "rotate_camera_deg",
        ),
        ("reach", "reach.experiment.max_steps=0", "max_steps"),
        ("reach", "learner.hiden=3", "hiden"),
        ("reach", "learner.hidden=100000000", "hidden"),
        ("reach", "vision.observation_cache=0", "observation_cache"),
        ("reach", "goals=0", "goals"),
        ("land", "land.learner.relabel=-1", "relabel"),
        ("land", "land.learner.clean_above=nan", "clean_above"),
        ("land", "land.controller.end_memory=0", "end_memory"),
    ] {
        let (ok, text) = gannet(&["up", "--setup", setup, "--set", set, "--goals", "1"]);
        assert!(!ok && text.contains(name), "{set}: {text}");
    }
    for peer in ["oracle", "broyden", "ibvs"] {
        let (ok, text) = gannet(&["up", "--setup", "land", "--controller", peer]);
        assert!(
            !ok && text.contains(peer) && text.contains("only the learned"),
            "{text}"
        );
    }
    let (ok, text) = gannet(&[
        "up",
        "--set",
        "reach.ibvs.interaction=guess",
        "--goals",
        "1",
    ]);
    assert!(!ok && text.contains("interaction"), "{text}");
    let (ok, text) = gannet(&["up", "--noise-level", "3", "--goals", "1"]);
    assert!(!ok && text.contains("--noise-level"), "{text}");
    let (ok, text) = gannet(&["up", "--robot", "oscar7"]);
    assert!(
        !ok && text.contains("oscar7") && text.contains("oscar6"),
        "{text}"
    );
    // A run file with a setting it does not know is named, file and key.
    let d = tmp("bad-run-file");
    std::fs::write(d.join("run.toml"), "[learner]\nhidden = 10\nlayers = 3\n").unwrap();
    let (ok, text) = gannet_in(&d, &["up", "--config", "run.toml"]);
    assert!(
        !ok && text.contains("run.toml") && text.contains("layers"),
        "{text}"
    );
}

#[test]
fn the_printed_run_file_runs() {
    let d = tmp("config-print");
    let (ok, text) = gannet_in(&d, &["config", "print", "--setup", "land"]);
    assert!(ok && text.contains("setup = \"land\""), "{text}");
    std::fs::write(d.join("run.toml"), &text).unwrap();
    let (ok, text) = gannet_in(
        &d,
        &[
            "up", "--config", "run.toml", "--goals", "2", "--no-bus", "--quiet", "--out", "r",
        ],
    );
    assert!(ok, "{text}");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("r/report.json")).unwrap()).unwrap();
    assert_eq!(report["setup"], "land");
    assert_eq!(report["goals"].as_array().unwrap().len(), 2);
}

/// The binary needs nothing from the checkout: the default arm is built in, and a run in an
/// empty folder writes its run folder there.
#[test]
fn the_default_run_works_in_an_empty_folder() {
    let d = tmp("empty");
    let (ok, text) = gannet_in(&d, &["up", "--goals", "20", "--quiet"]);
    assert!(ok, "{text}");
    let runs: Vec<_> = std::fs::read_dir(d.join("runs")).unwrap().collect();
    assert_eq!(runs.len(), 1, "one run folder under runs/");
    let folder = runs[0].as_ref().unwrap().path();
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(folder.join("report.json")).unwrap())
            .unwrap();
    assert_eq!(report["goals"].as_array().unwrap().len(), 20);
    assert_eq!(report["robot"], "oscar6");
}

#[test]
fn a_short_run_writes_the_run_folder() {
    let d = tmp("run");
    let out = d.join("run");
    let (ok, text) = gannet(&[
        "up",
        "--goals",
        "6",
        "--rotate-camera-at",
        "3",
        "--set",
        "reach.experiment.oracle_goals=2",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{text}");
    assert!(text.contains("oracle") && text.contains("step 1"), "{text}");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let goals = report["goals"].as_array().unwrap();
    assert_eq!(goals.len(), 6);
    for (i, g) in goals.iter().enumerate() {
        assert_eq!(g["index"].as_u64(), Some(i as u64));
        let steps = g["steps"].as_u64().unwrap() as usize;
        assert_eq!(g["errors_m"].as_array().unwrap().len(), steps);
    }
    assert!(report["timing"]["wall_s"].as_f64().unwrap() > 0.0);
    assert!(report["timing"]["steps"].as_u64().unwrap() > 0);
    let csv = std::fs::read_to_string(out.join("goals.csv")).unwrap();
    assert_eq!(csv.lines().count(), 7);
    let svg = std::fs::read_to_string(out.join("fig8.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("step 3"));
    // A second run into the same folder would overwrite the report: refused.
    let (ok, text) = gannet(&[
        "up",
        "--goals",
        "1",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!ok && text.contains("report.json"), "{text}");
}

#[test]
fn bench_train_prints_and_writes_its_figures() {
    let dir = tmp("bench-train");
    let json = dir.join("train.json");
    let (ok, text) = gannet_in(
        &dir,
        &[
            "bench",
            "train",
            "--repeats",
            "1",
            "--samples",
            "100",
            "--train-samples",
            "100",
            "--json",
            json.to_str().unwrap(),
        ],
    );
    assert!(ok, "{text}");
    assert!(text.contains("blob, one 256² frame"), "{text}");
    let b: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let figures = b["figures"].as_array().unwrap();
    assert!(figures.len() >= 9, "{b}");
    for f in figures {
        let (min, median) = (f["min"].as_f64().unwrap(), f["median"].as_f64().unwrap());
        assert!(min > 0.0 && min <= median, "{f}");
    }
    // Every retrain took a step down from where it started.
    for r in b["retrains"].as_array().unwrap() {
        assert!(r["cost_after"].as_f64() <= r["cost_before"].as_f64(), "{r}");
        assert!(r["evaluations"].as_u64().unwrap() > 0, "{r}");
    }
}

/// `gannet compare` plays each controller on the same seeds, clean and under noise: a column
/// per controller and condition in compare.json, a run folder per run, the table and the plot.
#[test]
fn compare_sets_the_controllers_side_by_side() {
    let d = tmp("compare");
    let out = d.join("cmp");
    let (ok, text) = gannet(&[
        "compare",
        "--quiet",
        "--seeds",
        "1-2",
        "--controllers",
        "broyden,oracle",
        "--out",
        out.to_str().unwrap(),
        "--",
        "--goals",
        "4",
    ]);
    assert!(ok, "{text}");
    assert!(
        text.contains("broyden") && text.contains("oracle"),
        "{text}"
    );
    assert!(text.contains("noise 1 px, 2% area"), "{text}");
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("compare.json")).unwrap()).unwrap();
    assert_eq!(r["controllers"], serde_json::json!(["broyden", "oracle"]));
    let columns = r["columns"].as_array().unwrap();
    assert_eq!(columns.len(), 4, "{r}");
    for c in columns {
        let lost = c["figures"]
            .as_array()
            .unwrap()
            .iter()
            .find(|f| f["name"] == "goals lost")
            .unwrap();
        assert_eq!(lost["per_seed"].as_array().unwrap().len(), 2, "{c}");
    }
    // Each run is its controller's; the same seed plays other records under noise.
    let report = |run: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(out.join(run).join("report.json")).unwrap())
            .unwrap()
    };
    for run in ["broyden-clean-s1", "oracle-noise-s2"] {
        let r = report(run);
        assert_eq!(r["controller"], run.split('-').next().unwrap(), "{run}");
        assert_eq!(r["goals"].as_array().unwrap().len(), 4, "{run}");
    }
    assert_ne!(
        report("oracle-clean-s2")["goals"],
        report("oracle-noise-s2")["goals"]
    );
    assert_eq!(
        report("oracle-clean-s2")["goals"][0]["start_error_m"],
        report("oracle-noise-s2")["goals"][0]["start_error_m"],
        "the same scenes"
    );
    let svg = std::fs::read_to_string(out.join("compare.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("broyden"));
}
