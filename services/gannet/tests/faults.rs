//! Faults on the way, with every service its own process: the learner is killed mid-run (the
//! loop goes on with the last weights), restarted on its state directory (it resumes, catches
//! up from vision's cache and has lost no observation), and the run finishes.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::collections::BTreeMap;
use std::time::Duration;

use common::{spawn, wait, Kill};
use gannet::bench::client_args;
use gannet_bus::{free_port, Bus, ZenohOptions};
use gannet_schema::{GoalResult, Observation, Weights};

const GOALS: u32 = 40;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_killed_learner_leaves_the_loop_running_and_resumes_without_losing_a_sample() {
    let port = free_port().unwrap();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let dir = std::env::temp_dir().join(format!("gannet-faults-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let (state, out) = (dir.join("learner"), dir.join("run"));
    let [m, c, e, ep, ns] = client_args(&endpoint);
    let client = [
        m,
        c,
        e,
        ep,
        ns,
        "--seed",
        "7",
        "--set",
        "controller.learner_grace_s=1",
    ];
    let with = |svc: &[&str]| -> Vec<String> {
        svc.iter()
            .chain(client.iter())
            .map(|s| s.to_string())
            .collect()
    };
    let spawn_v = |a: Vec<String>| spawn(&a.iter().map(String::as_str).collect::<Vec<_>>());
    let learner_args = with(&["learner", "--state-dir", state.to_str().unwrap()]);
    let mut kids = Kill(vec![spawn(&[
        "router",
        "-l",
        &endpoint,
        "--no-multicast-scouting",
    ])]);

    // The test watches observations, weights and results like a monitor would.
    let me = Bus::open(&ZenohOptions::loopback_client(port), "oscar6", "monitor")
        .await
        .unwrap();
    let keys = me.keys().clone();
    let mut obs = me
        .subscribe::<Observation>(&keys.observation())
        .await
        .unwrap();
    let mut weights = me.subscribe::<Weights>(&keys.weights()).await.unwrap();
    let mut results = me.subscribe::<GoalResult>(&keys.result()).await.unwrap();

    for svc in ["plant", "vision", "controller"] {
        kids.0.push(spawn_v(with(&[svc])));
    }
    let mut learner = Kill(vec![spawn_v(learner_args.clone())]);
    let mut exp = Kill(vec![spawn_v(with(&[
        "experiment",
        "--goals",
        &GOALS.to_string(),
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]))]);

    let mut frames: BTreeMap<u32, u64> = BTreeMap::new();
    let mut ended: Vec<u32> = Vec::new();
    let mut versions: Vec<u64> = Vec::new();
    let mut killed_at: Option<(u32, u64)> = None; // (goals ended, weights version) at the kill
    let mut during_outage = 0;
    let mut restarted = false;
    let deadline = tokio::time::Instant::now() + Duration::from_secs(180);
    while ended.len() < GOALS as usize {
        tokio::select! {
            o = obs.recv() => *frames.entry(o.unwrap().goal).or_default() += 1,
            w = weights.recv() => versions.push(w.unwrap().version),
            r = results.recv() => {
                ended.push(r.unwrap().index);
                let n = ended.len() as u32;
                if n == 12 {
                    learner.0[0].kill().unwrap();
                    learner.0[0].wait().unwrap();
                    killed_at = Some((n, versions.last().copied().unwrap_or(0)));
                } else if let Some((k, _)) = killed_at {
                    if !restarted {
                        during_outage += 1;
                        // Five goals played with no learner, then it comes back.
                        if n >= k + 5 {
                            learner.0[0] = spawn_v(learner_args.clone());
                            restarted = true;
                        }
                    }
                }
            }
            _ = tokio::time::sleep_until(deadline) => panic!(
                "the run stalled: {} goals ended, learner killed at {killed_at:?}, restarted {restarted}",
                ended.len()
            ),
        }
    }
    assert!(wait(&mut exp.0[0], Duration::from_secs(30), "the experiment").success());
    let (_, version_at_kill) = killed_at.unwrap();
    assert!(during_outage >= 5, "the loop went on without a learner");
    assert!(
        versions.iter().any(|&v| v > version_at_kill + 5),
        "the restarted learner trained on: versions {versions:?}, {version_at_kill} at the kill"
    );
    // Let the learner save its last retrain, then stop everything.
    tokio::time::sleep(Duration::from_millis(1500)).await;
    drop(learner);
    drop(kids);

    let (_, s) = gannet_learner::store::load(&state).unwrap().unwrap();
    let through = s.trained_through_goal.unwrap();
    assert!(
        through + 2 >= GOALS - 1,
        "trained through goal {through} of {GOALS}"
    );
    let published: u64 = frames.range(..=through).map(|(_, n)| n).sum();
    assert_eq!(
        (s.observations, s.missed_frames, s.missed_goals),
        (published, 0, 0),
        "every observation of goals 0..={through} taken in exactly once"
    );
    std::fs::remove_dir_all(&dir).ok();
}
