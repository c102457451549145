//! Arms beyond the shipped ones: the KUKA LBR iiwa 14 and the FANUC LR Mate 200iD, published
//! descriptions used as they are with the profiles built in for them, learn in a short run with
//! the camera held down; and `gannet check` says what is wrong with a profile, naming it.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::{root, scratch};
use gannet::config::{ControllerArg, RunFile};
use gannet::lockstep;
use gannet::setup::Setup;

/// A description in ../shared/robots, or `None` (with why) when the checkout has none beside it.
fn shared(name: &str) -> Option<PathBuf> {
    let p = root().join("../shared/robots").join(name);
    if p.exists() {
        Some(p)
    } else {
        eprintln!(
            "skipped: {} not found (shared/ sits beside the checkout)",
            p.display()
        );
        None
    }
}

fn mean(v: impl Iterator<Item = f64>) -> f64 {
    let v: Vec<f64> = v.collect();
    v.iter().sum::<f64>() / v.len() as f64
}

/// 80 goals in lockstep on `urdf`: the error after step 2 falls by far from the first goals
/// to the last twenty, and the camera never tilts during the moves.
fn learns(urdf: &Path) {
    let mut run = RunFile {
        seed: 1,
        ..RunFile::default()
    };
    run.robot.urdf = urdf.display().to_string();
    let s = Setup::load(&run).unwrap();
    let task = s.experiment(80, u32::MAX, 0.0);
    let records = lockstep::run(&s, s.services(ControllerArg::Learned), task, |_| {}).unwrap();
    assert_eq!(records.len(), 80);
    let early = mean(records[..10].iter().map(|g| g.error_after(2)));
    let late = mean(records[60..].iter().map(|g| g.error_after(2)));
    assert!(
        late < 5e-3 && late < early / 10.0,
        "{}: error after step 2, goals 1–10 {:.2} mm, 61–80 {:.3} mm",
        urdf.display(),
        early * 1e3,
        late * 1e3
    );
    let tilt = records.iter().map(|g| g.max_tilt_deg).fold(0.0, f64::max);
    assert!(tilt < 0.1, "{}: the camera tilted {tilt}°", urdf.display());
}

#[test]
fn the_kuka_iiwa_learns_with_its_built_in_profile() {
    if let Some(u) = shared("kuka_lbr_iiwa_14_r820.urdf") {
        learns(&u);
    }
}

#[test]
fn the_fanuc_lr_mate_learns_with_its_built_in_profile() {
    if let Some(u) = shared("fanuc_lrmate200id.urdf") {
        learns(&u);
    }
}

/// `gannet check ARGS` from `dir`: whether it succeeded, and all it printed.
fn check(dir: &Path, args: &[&str]) -> (bool, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_gannet"))
        .arg("check")
        .args(args)
        .current_dir(dir)
        .output()
        .expect("gannet runs");
    let text =
        String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    assert!(!text.contains("panicked"), "{text}");
    (out.status.success(), text)
}

/// `gannet up` of one goal in lockstep on `urdf`, from `dir`: how it ended, and its stderr.
fn up_one_goal(dir: &Path, urdf: &Path) -> (std::process::Output, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_gannet"))
        .args(["up", "--quiet", "--no-bus", "--goals", "1", "--robot"])
        .arg(urdf)
        .arg("--out")
        .arg(dir.join("run"))
        .current_dir(dir)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    (out, stderr)
}

/// OSCAR-6 as files in `dir` (arm.urdf with its profile arm.toml beside it), each edited by
/// one replacement that must apply.
fn oscar(dir: &Path, urdf_edit: (&str, &str), profile_edit: (&str, &str)) -> PathBuf {
    let edit = |file: &str, (from, to): (&str, &str)| {
        let text = std::fs::read_to_string(root().join("deploy/robots").join(file)).unwrap();
        assert!(text.contains(from), "{file} holds {from:?}");
        text.replacen(from, to, 1)
    };
    std::fs::write(dir.join("arm.urdf"), edit("oscar6.urdf", urdf_edit)).unwrap();
    std::fs::write(dir.join("arm.toml"), edit("oscar6.toml", profile_edit)).unwrap();
    dir.join("arm.urdf")
}

#[test]
fn the_check_reports_the_shipped_arm_as_sound() {
    let dir = scratch("check-sound");
    let (ok, text) = check(&dir, &[]);
    assert!(ok, "{text}");
    for part in [
        "\"oscar6\"",
        "base_rotation",
        "hand 2 + context",
        "wrist",
        "start poses:",
        "camera height at the start",
        "margin",
        "nothing to change",
    ] {
        assert!(text.contains(part), "{part:?} in:\n{text}");
    }
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn a_wrist_too_slow_for_the_hand_is_reported_with_its_margin() {
    let dir = scratch("check-wrist");
    // wrist_pitch turns at 0.6 rad/s, a fifth of the shipped arm's.
    let urdf = oscar(
        &dir,
        (
            r#"lower="-0.5" upper="3.1" velocity="3.0""#,
            r#"lower="-0.5" upper="3.1" velocity="0.6""#,
        ),
        ("table_z_m = 0.0", "table_z_m = 0.0"),
    );
    let (ok, text) = check(&dir, &["--robot", urdf.to_str().unwrap()]);
    assert!(ok, "{text}");
    let finding = text
        .lines()
        .find(|l| l.starts_with("- the wrist cannot follow"))
        .unwrap_or_else(|| panic!("no wrist finding in:\n{text}"));
    assert!(
        finding.contains("wrist_pitch") && finding.contains("limit is 0.60 rad/s"),
        "{finding}"
    );
    let margin: f64 = finding
        .split("(margin ")
        .nth(1)
        .and_then(|m| m.split(')').next())
        .and_then(|m| m.parse().ok())
        .unwrap_or_else(|| panic!("a margin in {finding}"));
    assert!(margin > 0.1 && margin < 0.7, "{finding}");
    // Unslowed, the camera would tilt; the plant slowed the moves and it stayed down.
    let unslowed: f64 = finding
        .split("the camera would tilt by ")
        .nth(1)
        .and_then(|t| t.split('°').next())
        .and_then(|t| t.parse().ok())
        .unwrap_or_else(|| panic!("an unslowed tilt in {finding}"));
    assert!(unslowed > 1.0, "{finding}");
    // gannet up says so in one line at start.
    let (out, up) = up_one_goal(&dir, &urdf);
    let warned: Vec<_> = up.lines().filter(|l| l.contains("robot check:")).collect();
    assert!(
        out.status.success() && warned.len() == 1 && warned[0].contains("wrist margin 0."),
        "{up}"
    );
    let tilt: f64 = text
        .split("camera tilt up to ")
        .nth(1)
        .and_then(|t| t.split('°').next())
        .and_then(|t| t.parse().ok())
        .unwrap_or_else(|| panic!("a tilt in:\n{text}"));
    assert!(tilt < 0.1, "{text}");
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn a_table_too_high_names_the_table() {
    let dir = scratch("check-table");
    // Most starts too low above the table: the check says so, and how to mend it.
    let urdf = oscar(
        &dir,
        ("<robot name=\"oscar6\">", "<robot name=\"oscar6\">"),
        ("table_z_m = 0.0", "table_z_m = 0.45"),
    );
    let (ok, text) = check(&dir, &["--robot", urdf.to_str().unwrap()]);
    assert!(ok, "{text}");
    let finding = text
        .lines()
        .find(|l| l.starts_with("- only "))
        .unwrap_or_else(|| panic!("no start-pose finding in:\n{text}"));
    assert!(
        finding.contains("less than height_min_m") && finding.contains("lower table_z_m"),
        "{finding}"
    );
    // None at all: the check fails, and gannet up refuses with the same words.
    let urdf = oscar(
        &dir,
        ("<robot name=\"oscar6\">", "<robot name=\"oscar6\">"),
        ("table_z_m = 0.0", "table_z_m = 0.7"),
    );
    let (ok, text) = check(&dir, &["--robot", urdf.to_str().unwrap()]);
    assert!(!ok, "no goal can start with the table that high:\n{text}");
    assert!(text.contains("lower table_z_m"), "{text}");
    let (out, up) = up_one_goal(&dir, &urdf);
    assert!(
        !out.status.success() && up.contains("lower table_z_m") && up.contains("0.7 m"),
        "{up}"
    );
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn a_xacro_file_names_xacro() {
    let dir = scratch("check-xacro");
    let xacro = dir.join("arm.urdf.xacro");
    std::fs::write(
        &xacro,
        "<robot name=\"arm\" xmlns:xacro=\"http://www.ros.org/wiki/xacro\">\
         <xacro:include filename=\"$(find arm)/urdf/macro.xacro\"/><xacro:arm/></robot>",
    )
    .unwrap();
    let (ok, text) = check(&dir, &["--robot", xacro.to_str().unwrap()]);
    assert!(!ok);
    assert!(
        text.contains("arm.urdf.xacro") && text.contains("xacro file") && text.contains("xacro "),
        "{text}"
    );
    std::fs::remove_dir_all(dir).ok();
}
