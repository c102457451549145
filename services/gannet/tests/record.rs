//! Recordings: `gannet up --record` writes run.mcap, which an independent reader (the Python
//! `mcap` package, tests/support/read_mcap.py) reads back with the run's counts and the
//! camera's image size; `gannet learn --from` and `gannet replay` into a fresh learner both
//! give the recorded run's weights, bit for bit.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use common::{default_setup, report, root, spawn, spawn_logged, wait, Kill};
use gannet::config::{ControllerArg, SetupArg};
use gannet::learn::content;
use gannet_recording::Recording;
use gannet_schema::{decode, Weights};

const SEED: u64 = 3;
const GOALS: u32 = 12;

/// One recorded run shared by the tests of this file (they run at once, so it is made once).
fn recorded() -> &'static Path {
    static RUN: OnceLock<PathBuf> = OnceLock::new();
    RUN.get_or_init(|| {
        let out = std::env::temp_dir().join(format!("gannet-record-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        let o = Command::new(env!("CARGO_BIN_EXE_gannet"))
            .args(["up", "--record", "--quiet", "--seed", &SEED.to_string()])
            .args(["--goals", &GOALS.to_string(), "--out"])
            .arg(&out)
            .current_dir(root())
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        out
    })
}

/// The weights the run's learner published, from the recording.
fn recorded_weights(file: &Path) -> Vec<Weights> {
    Recording::open(file)
        .unwrap()
        .wire(Some(&["weights".to_string()]))
        .unwrap()
        .iter()
        .map(|m| decode::<Weights>(&m.data).unwrap())
        .collect()
}

fn python_mcap() -> Option<String> {
    let ok = Command::new("python3")
        .args(["-c", "import mcap, zstandard"])
        .status()
        .is_ok_and(|s| s.success());
    (!ok).then(|| {
        "the Python packages mcap and zstandard are not installed (`pip install mcap \
         zstandard`; .ci/run installs them)"
            .to_string()
    })
}

#[test]
fn an_independent_reader_finds_the_runs_messages_and_images_of_the_cameras_size() {
    if let Some(why) = python_mcap() {
        // CI installs them: there a missing package is a failure, not a skip.
        assert!(std::env::var_os("GANNET_CI").is_none(), "{why}");
        eprintln!("skipped: {why}");
        return;
    }
    let out = recorded();
    let o = Command::new("python3")
        .arg(root().join("services/gannet/tests/support/read_mcap.py"))
        .arg(out.join("run.mcap"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let read: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(read["profile"], "gannet");
    let meta = &read["metadata"]["gannet"];
    assert_eq!(
        meta["schema_version"],
        gannet_schema::SCHEMA_VERSION.to_string()
    );
    assert!(meta["run_file"]
        .as_str()
        .unwrap()
        .contains(&format!("seed = {SEED}")));

    let r = report(out);
    let goals = r["goals"].as_array().unwrap();
    let sum = |k: &str| goals.iter().map(|g| g[k].as_u64().unwrap()).sum::<u64>();
    let (frames, steps) = (sum("frames"), sum("steps"));
    let (_, learner) = gannet_learner::store::load(&out.join("learned-learner"))
        .unwrap()
        .unwrap();
    let ch = &read["channels"];
    let count = |topic: &str| ch[topic]["count"].as_u64().unwrap_or(0);
    let key = |t: &str| format!("gannet/oscar6/{t}");
    assert_eq!(goals.len() as u32, GOALS);
    for (topic, want) in [
        (key("experiment/goal"), u64::from(GOALS)),
        (key("experiment/result"), u64::from(GOALS)),
        (key("plant/frame"), frames),
        (key("vision/observation"), frames),
        // The settled frame of each goal's start and of each step.
        (key("vision/settled"), u64::from(GOALS) + steps),
        (key("plant/truth"), u64::from(GOALS) + steps),
        (key("controller/command"), steps),
        (key("learner/weights"), learner.version),
        ("/camera/image".into(), frames),
        ("/camera/blob".into(), frames),
        ("/goal/errors".into(), u64::from(GOALS)),
    ] {
        assert_eq!(count(&topic), want, "{topic}");
    }
    assert!(frames > u64::from(GOALS) * 10 && learner.version > 0);
    // Every wire message opens with the schema version its channel's schema names.
    for (topic, c) in ch.as_object().unwrap() {
        if c["encoding"] == "postcard" {
            let v = gannet_schema::SCHEMA_VERSION;
            assert_eq!(c["versions"], serde_json::json!([v]), "{topic}");
            assert!(c["schema"].as_str().unwrap().ends_with(&format!(".v{v}")));
        }
    }
    let cam = &default_setup(SetupArg::Reach, SEED).profile.camera;
    assert_eq!(
        ch["/camera/image"]["images"],
        serde_json::json!([[cam.width_px, cam.height_px]])
    );
}

#[test]
fn learning_from_the_recording_makes_the_runs_weights_version_for_version() {
    let out = recorded();
    let state = out.join("offline-learner");
    let o = Command::new(env!("CARGO_BIN_EXE_gannet"))
        .args(["learn", "--check", "--from"])
        .arg(out.join("run.mcap"))
        .arg("--state-dir")
        .arg(&state)
        .current_dir(root())
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{said}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let n = recorded_weights(&out.join("run.mcap")).len();
    assert!(
        said.contains(&format!(
            "every version equals the recording's, bit for bit ({n} of {n})"
        )),
        "{said}"
    );
    // Another learner on the same samples is told apart.
    let o = Command::new(env!("CARGO_BIN_EXE_gannet"))
        .args(["learn", "--check", "--set", "learner.hidden=20", "--from"])
        .arg(out.join("run.mcap"))
        .arg("--state-dir")
        .arg(out.join("other-learner"))
        .current_dir(root())
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stdout).contains("version 1 is the first that differs"));
    // A state directory in use is refused by name.
    let o = Command::new(env!("CARGO_BIN_EXE_gannet"))
        .args(["learn", "--from"])
        .arg(out.join("run.mcap"))
        .arg("--state-dir")
        .arg(&state)
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("holds a learner's state already"));
}

#[test]
fn a_replay_into_a_fresh_learner_gives_the_runs_final_weights() {
    let out = recorded();
    let file = out.join("run.mcap");
    let port = gannet_bus::free_port().unwrap();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let client = [
        "--mode",
        "client",
        "-e",
        &endpoint,
        "--no-multicast-scouting",
    ];
    let mut kids = Kill(vec![spawn(&[
        "router",
        "-l",
        &endpoint,
        "--no-multicast-scouting",
    ])]);
    let state = out.join("replayed-learner");
    let seed = SEED.to_string();
    let mut learner = vec!["learner", "--seed", &seed, "--state-dir"];
    learner.push(state.to_str().unwrap());
    learner.extend(client);
    kids.0.push(spawn(&learner));
    let log = out.join("replay.log");
    let mut replay = vec![
        "replay".to_string(),
        file.display().to_string(),
        "--keys".into(),
        "observation".into(),
        "--as-fast-as-possible".into(),
        "--linger".into(),
        "1".into(),
    ];
    replay.extend(client.iter().map(|s| s.to_string()));
    let mut r = spawn_logged(&replay, &log);
    assert!(
        wait(&mut r, Duration::from_secs(120), "the replay").success(),
        "{}",
        std::fs::read_to_string(&log).unwrap_or_default()
    );
    let recorded = recorded_weights(&file);
    let last = recorded.last().unwrap();
    // The learner saves after each retrain; its last is the run's last.
    let t0 = Instant::now();
    let learned = loop {
        if let Ok(Some((_, s))) = gannet_learner::store::load(&state) {
            if s.version >= last.version {
                break s;
            }
        }
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "the replayed learner did not reach version {} in 120 s",
            last.version
        );
        std::thread::sleep(Duration::from_millis(100));
    };
    drop(kids);
    let cfg = default_setup(SetupArg::Reach, SEED)
        .services(ControllerArg::Learned)
        .learner;
    let mine = gannet_learner::Learner::new(cfg, Some(learned))
        .unwrap()
        .weights();
    assert_eq!(content(&mine), content(last));
    assert!(last.net.is_some());
}

/// The shipped deploy/local.toml with its recorder uncommented (on a free port): the launch
/// gives the recorder run.mcap in the run folder, and it holds the whole run when the launch
/// ends.
#[test]
fn a_recorder_in_a_launch_file_records_the_run_into_its_folder() {
    let port = gannet_bus::free_port().unwrap();
    let shipped = std::fs::read_to_string(root().join("deploy/local.toml")).unwrap();
    let commented = "# [[process]]\n# name = \"recorder\"\n# args = [\"record\"]\n";
    assert!(shipped.contains(commented));
    let file = shipped
        .replace(
            commented,
            "[[process]]\nname = \"recorder\"\nargs = [\"record\"]\n",
        )
        .replace("127.0.0.1:7447", &format!("127.0.0.1:{port}"));
    let dir = std::env::temp_dir().join(format!("gannet-record-launch-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let launch = dir.join("local.toml");
    std::fs::write(&launch, file).unwrap();
    let out = dir.join("run");
    let mut run = Kill(vec![common::spawn_with(
        Command::new(env!("CARGO_BIN_EXE_gannet"))
            .arg("launch")
            .arg(&launch)
            .args(["--seed", "2", "--goals", "6", "--out"])
            .arg(&out),
    )]);
    assert!(wait(&mut run.0[0], Duration::from_secs(180), "the launch").success());
    let rec = Recording::open(&out.join("run.mcap")).unwrap();
    let n = |topic: &str| rec.wire(Some(&[topic.to_string()])).unwrap().len();
    assert_eq!((n("goal"), n("result")), (6, 6));
    assert_eq!(
        n("command") as u64,
        report(&out)["goals"]
            .as_array()
            .unwrap()
            .iter()
            .map(|g| g["steps"].as_u64().unwrap())
            .sum::<u64>()
    );
    std::fs::remove_dir_all(&dir).ok();
}
