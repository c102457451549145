//! Bad input gets a clear error naming what is wrong, never a panic; good input writes a run
//! folder.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn gannet(args: &[&str]) -> (bool, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_gannet"))
        .args(args)
        .current_dir(root())
        .output()
        .expect("gannet runs");
    let text =
        String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    assert!(!text.contains("panicked"), "{text}");
    (out.status.success(), text)
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gannet-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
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
fn impossible_flags_are_refused() {
    let (ok, text) = gannet(&["up", "--goals", "many"]);
    assert!(!ok && text.contains("--goals"), "{text}");
    let (ok, text) = gannet(&["up", "--rotate-camera-deg", "NaN", "--goals", "1"]);
    assert!(!ok && text.contains("--rotate-camera-deg"), "{text}");
    let (ok, text) = gannet(&["up", "--max-steps", "0", "--goals", "1"]);
    assert!(!ok && text.contains("--max-steps"), "{text}");
    for (flag, arg) in [
        ("--land-relabel", "--land-relabel=-1"),
        ("--land-clean-above", "--land-clean-above=NaN"),
        ("--land-end-memory", "--land-end-memory=0"),
    ] {
        let (ok, text) = gannet(&["up", "--setup", "land", arg, "--goals", "1"]);
        assert!(!ok && text.contains(flag), "{arg}: {text}");
    }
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
        "--oracle-goals",
        "2",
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
