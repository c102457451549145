//! The shipped robot and a real-world URDF load, lock the wrist and move as expected.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};

use gannet_schema::{Disc, Scene};
use gannet_sim::profile::load_robot as load_file;
use gannet_sim::Simulator;
use gannet_sim::{Profile, RobotModel, RobotSource};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Loads the URDF at `urdf`, its profile looked for beside it and in `dir`.
fn load_robot(
    urdf: &Path,
    profile: Option<&Path>,
    dir: &Path,
) -> Result<(RobotModel, Profile), gannet_sim::SimError> {
    load_file(&RobotSource::File(urdf.into()), profile, &[dir.into()])
}

fn scene(sim: &Simulator, hand: &[f64], seed: &[f64]) -> Scene {
    let mut start = vec![0.0; sim.model.chain.dof()];
    for (&w, &s) in sim.model.wrist.iter().zip(seed) {
        start[w] = s;
    }
    let (q, tilt) = sim.model.pose_with_hand(&start, hand);
    assert!(tilt < 1e-8, "tilt {tilt}");
    Scene {
        start_joints_rad: q,
        target: Disc {
            centre_in_world_m: [0.6, 0.0, 0.0],
            radius_m: 0.02,
        },
        camera_rotation_rad: 0.0,
        noise_centroid_px: 0.0,
        noise_area_frac: 0.0,
        noise_seed: 0,
    }
}

fn check(urdf: &Path, hand: [f64; 3], delta: [f64; 3]) {
    let (model, prof) = load_robot(urdf, None, &root().join("deploy/robots")).unwrap();
    let mut sim = Simulator::new(model, &prof);
    let sc = scene(&sim, &hand, &prof.start.wrist_seed_rad);
    sim.reset(&sc).unwrap();
    let h0 = sim.hand_in_world();
    assert!(h0.z > 0.1 && h0.z < 1.0, "camera height {}", h0.z);
    let mut frames = Vec::new();
    let n = sim.execute_delta(&delta, |f| frames.push(f));
    assert_eq!(n as usize, frames.len());
    let last = frames.last().unwrap();
    assert!(last.settled);
    assert!(frames[..frames.len() - 1].iter().all(|f| !f.settled));
    // The move took time, frames came at the camera period, and the hand joints arrived.
    assert!(frames.len() >= 5, "{} frames", frames.len());
    for (&h, (&a, &d)) in sim.model.hand.iter().zip(hand.iter().zip(&delta)) {
        assert!((last.joints_rad[h] - (a + d)).abs() < 1e-4, "joint {h}");
    }
    // The lock kept the optical axis down during the move and exactly at rest.
    let worst = frames.iter().map(|f| f.tilt_rad).fold(0.0, f64::max);
    assert!(worst < 0.02, "tilt during the move {worst}");
    assert!(last.tilt_rad < 1e-4, "tilt at rest {}", last.tilt_rad);
    eprintln!(
        "{}: {} frames over {:.2} s, worst tilt {:.2e}, height {:.3} -> {:.3}",
        urdf.display(),
        frames.len(),
        last.time_s,
        worst,
        h0.z,
        last.hand_in_world_m[2]
    );
}

#[test]
fn oscar6_moves_with_the_camera_down() {
    check(
        &root().join("deploy/robots/oscar6.urdf"),
        [0.1, 0.6, 1.5],
        [0.2, 0.15, 0.2],
    );
}

#[test]
fn kuka_kr6_loads_as_published_and_moves() {
    let urdf = root().join("../shared/robots/kuka_kr6.urdf");
    if !urdf.exists() {
        eprintln!(
            "skipped: {} not found (shared/ sits beside the checkout)",
            urdf.display()
        );
        return;
    }
    check(&urdf, [0.1, 0.6, 0.5], [-0.2, 0.1, 0.1]);
}

#[test]
fn the_builtin_arm_loads_from_anywhere() {
    let (model, prof) = load_file(&RobotSource::default(), None, &[]).unwrap();
    assert_eq!(model.chain.robot_name, "oscar6");
    assert_eq!(prof.hand_joints, ["base_rotation", "shoulder", "elbow"]);
    // The same as the shipped files.
    let (from_files, _) = load_robot(
        &root().join("deploy/robots/oscar6.urdf"),
        None,
        &root().join("deploy/robots"),
    )
    .unwrap();
    assert_eq!(format!("{model:?}"), format!("{from_files:?}"));
}

#[test]
fn non_finite_values_in_a_urdf_are_refused_by_joint() {
    let dir = std::env::temp_dir().join(format!("gannet-sim-nan-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let good = std::fs::read_to_string(root().join("deploy/robots/oscar6.urdf")).unwrap();
    for (from, to, what) in [
        ("xyz=\"0 0 0.20\"", "xyz=\"nan 0 0.20\"", "origin xyz"),
        (
            "rpy=\"0 0 0\"/><axis xyz=\"0 1 0\"",
            "rpy=\"0 inf 0\"/><axis xyz=\"0 1 0\"",
            "origin rpy",
        ),
    ] {
        assert!(good.contains(from), "{from}");
        std::fs::write(dir.join("arm.urdf"), good.replacen(from, to, 1)).unwrap();
        let e = load_robot(&dir.join("arm.urdf"), None, &root().join("deploy/robots"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("arm.urdf") && e.contains(what) && e.contains("finite"),
            "{what}: {e}"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn missing_and_malformed_inputs_name_the_file() {
    let dir = std::env::temp_dir().join(format!("gannet-sim-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let e = load_robot(&dir.join("none.urdf"), None, &dir)
        .unwrap_err()
        .to_string();
    assert!(e.contains("none.urdf"), "{e}");
    std::fs::write(dir.join("bad.urdf"), "<robot name=\"x\"><joint").unwrap();
    let e = load_robot(&dir.join("bad.urdf"), None, &dir)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("bad.urdf") && e.contains("not a valid URDF"),
        "{e}"
    );
    // A xacro file, given as the arm: named, with what to do.
    std::fs::write(
        dir.join("arm.urdf.xacro"),
        "<robot name=\"arm\" xmlns:xacro=\"http://www.ros.org/wiki/xacro\">\
         <xacro:include filename=\"$(find arm)/urdf/macro.xacro\"/><xacro:arm/></robot>",
    )
    .unwrap();
    let e = load_robot(&dir.join("arm.urdf.xacro"), None, &dir)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("arm.urdf.xacro") && e.contains("xacro file") && e.contains("expand it"),
        "{e}"
    );
    let good = std::fs::read_to_string(root().join("deploy/robots/oscar6.urdf")).unwrap();
    // A robot of a name with no profile anywhere, built-in ones included.
    std::fs::write(
        dir.join("other.urdf"),
        good.replace("<robot name=\"oscar6\">", "<robot name=\"other\">"),
    )
    .unwrap();
    let e = load_robot(&dir.join("other.urdf"), None, &dir)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("no robot profile") && e.contains("other.toml") && e.contains("built-in"),
        "{e}"
    );
    // A copy of OSCAR-6 with no profile beside it takes the built-in one of its name.
    std::fs::write(dir.join("arm.urdf"), &good).unwrap();
    let (_, prof) = load_robot(&dir.join("arm.urdf"), None, &dir).unwrap();
    assert_eq!(prof.robot, "oscar6");
    std::fs::write(dir.join("arm.toml"), "robot = 3").unwrap();
    let e = load_robot(&dir.join("arm.urdf"), None, &dir)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("arm.toml") && e.contains("not a valid robot profile"),
        "{e}"
    );
    let prof = std::fs::read_to_string(root().join("deploy/robots/oscar6.toml")).unwrap();
    std::fs::write(
        dir.join("arm.toml"),
        prof.replace("\"elbow\"]", "\"knee\"]"),
    )
    .unwrap();
    let e = load_robot(&dir.join("arm.urdf"), None, &dir)
        .unwrap_err()
        .to_string();
    assert!(e.contains("arm.toml") && e.contains("knee"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

/// Stream mode: accelerations held over a period each, frames at the period, and the joints
/// follow — accelerate for ten periods, decelerate for ten, and the arm stops where a double
/// integrator would, reporting θ, θ̇ and θ̈ with each frame.
#[test]
fn stream_mode_follows_acceleration_commands() {
    let (model, prof) = load_robot(
        &root().join("deploy/robots/oscar6.urdf"),
        None,
        &root().join("deploy/robots"),
    )
    .unwrap();
    let mut sim = Simulator::new(model, &prof);
    let hand0 = [0.1, 0.6, 1.5];
    let sc = scene(&sim, &hand0, &prof.start.wrist_seed_rad);
    sim.reset(&sc).unwrap();
    let accel = [0.5, -0.3, 0.4];
    let (k, period) = (10, sim.period_s);
    let mut frames = Vec::new();
    for i in 0..2 * k {
        let a: Vec<f64> = accel.iter().map(|a| if i < k { *a } else { -*a }).collect();
        frames.push(sim.execute_acceleration(&a));
    }
    for (f, g) in frames.iter().zip(&frames[1..]) {
        assert!(
            (g.time_s - f.time_s - period).abs() < 1e-9,
            "one frame a period"
        );
    }
    let t = period * f64::from(k);
    let (mid, last) = (&frames[k as usize / 2], frames.last().unwrap());
    for (i, (&h, &a)) in sim.model.hand.iter().zip(&accel).enumerate() {
        // Triangle velocity profile: Δθ = a t², at rest at the end.
        let want = hand0[i] + a * t * t;
        assert!(
            (last.joints_rad[h] - want).abs() < 2e-3,
            "joint {h}: {} want {want}",
            last.joints_rad[h]
        );
        assert!(
            last.velocities_rad_s[h].abs() < 5e-3,
            "joint {h} still moving"
        );
        assert!(
            (mid.accelerations_rad_s2[h] - a).abs() < 0.05 * a.abs(),
            "joint {h}: θ̈ {} while commanded {a}",
            mid.accelerations_rad_s2[h]
        );
    }
    let worst = frames.iter().map(|f| f.tilt_rad).fold(0.0, f64::max);
    assert!(
        worst < 0.02,
        "the wrist lock holds in stream mode too: {worst}"
    );
}

#[test]
fn the_kuka_iiwa_and_the_fanuc_load_as_published_and_move() {
    for (file, hand, delta) in [
        (
            "kuka_lbr_iiwa_14_r820.urdf",
            [0.1, 0.7, -1.2],
            [-0.2, 0.15, 0.2],
        ),
        ("fanuc_lrmate200id.urdf", [0.1, 0.4, -0.4], [-0.2, 0.1, 0.1]),
    ] {
        let urdf = root().join("../shared/robots").join(file);
        if !urdf.exists() {
            eprintln!(
                "skipped: {} not found (shared/ sits beside the checkout)",
                urdf.display()
            );
            continue;
        }
        check(&urdf, hand, delta);
    }
}

/// OSCAR-6 with its wrist pitch slowed to 0.5 rad/s, a sixth of the shipped arm's: the hand's
/// moves ask the wrist for more than it can, and step mode slows them so the camera's axis
/// stays down, where the unslowed move tilts it.
#[test]
fn a_wrist_too_slow_for_the_hand_is_kept_up_with() {
    let dir = std::env::temp_dir().join(format!("gannet-sim-slow-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let good = std::fs::read_to_string(root().join("deploy/robots/oscar6.urdf")).unwrap();
    let from = r#"lower="-0.5" upper="3.1" velocity="3.0""#;
    assert!(good.contains(from));
    let slow = good.replacen(from, r#"lower="-0.5" upper="3.1" velocity="0.5""#, 1);
    std::fs::write(dir.join("arm.urdf"), slow).unwrap();
    let (model, prof) =
        load_robot(&dir.join("arm.urdf"), None, &root().join("deploy/robots")).unwrap();
    let play = |pace: bool| {
        let mut sim = Simulator::new(model.clone(), &prof);
        sim.pace_wrist = pace;
        let sc = scene(&sim, &[0.1, 0.6, 1.5], &prof.start.wrist_seed_rad);
        sim.reset(&sc).unwrap();
        let mut tilt = 0.0f64;
        sim.execute_delta(&[0.1, 0.3, 0.3], |f| tilt = tilt.max(f.tilt_rad));
        (tilt, sim.time_s(), sim.take_wrist_demand(), sim.joints())
    };
    let (paced, t_paced, _, q) = play(true);
    let (unpaced, t_unpaced, asked_unpaced, _) = play(false);
    let pitch = model.chain.index_of("wrist_pitch").unwrap();
    // Asked for more than it allows.
    assert_eq!(asked_unpaced.joint, pitch);
    assert!(asked_unpaced.ratio > 2.0, "{asked_unpaced:?}");
    assert!(unpaced > 0.05, "unslowed, the camera tilts: {unpaced} rad");
    assert!(paced < 1e-3, "slowed, it stays down: {paced} rad");
    assert!(t_paced > t_unpaced, "{t_paced} s against {t_unpaced} s");
    // And the hand still gets where it was sent.
    for (&h, (&a, &d)) in model
        .hand
        .iter()
        .zip([0.1, 0.6, 1.5].iter().zip(&[0.1, 0.3, 0.3]))
    {
        assert!((q[h] - (a + d)).abs() < 1e-4, "joint {h}: {}", q[h]);
    }
    std::fs::remove_dir_all(&dir).ok();
}
