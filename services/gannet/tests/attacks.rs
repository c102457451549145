//! Messages that must not hang or poison a run. While `gannet up` plays (its router opened to
//! this test on a free loopback port), a client publishes on the loop's keys: random bytes,
//! truncated and wrong-version payloads, goal, step and frame indices out of every window,
//! far-future, replayed and other-epoch weights, commands of the wrong kind or for no goal,
//! and a flood. The run finishes, every such message is refused (the log names each kind,
//! rate-limited), and the records equal the undisturbed run's, bit for bit.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::time::Duration;

use common::{report, scratch, spawn_logged, wait, Kill};
use gannet_bus::{free_port, Bus, ZenohOptions};
use gannet_schema::{
    encode, CommandKind, Goal, GoalResult, JointCommand, Message, Observation, Weights,
};

/// `payload` as raw bytes on `key`, as a hostile or broken client sends it.
async fn raw(bus: &Bus, key: &str, payload: Vec<u8>) {
    bus.session().put(key.to_string(), payload).await.unwrap();
}

/// A real message made bad three ways: truncated, of an unknown version, and trailing junk.
async fn spoiled<M: Message>(bus: &Bus, key: &str, m: &M) {
    let good = encode(m).unwrap();
    raw(bus, key, good[..good.len() / 2].to_vec()).await;
    let mut version = good.clone();
    version[0] = 99; // the header's version, a one-byte varint
    raw(bus, key, version).await;
    let mut long = good;
    long.extend([1, 2, 3]);
    raw(bus, key, long).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn hostile_and_broken_messages_are_refused_and_change_no_record() {
    const GOALS: u32 = 40;
    const SEED: u64 = 5;
    let port = free_port().unwrap();
    let dir = scratch("attacks");
    let (out, log) = (dir.join("run"), dir.join("up.log"));
    let listen = format!("tcp/127.0.0.1:{port}");
    let (seed, goals) = (SEED.to_string(), GOALS.to_string());
    let mut up = Kill(vec![spawn_logged(
        &[
            "up".as_ref(),
            "--quiet".as_ref(),
            "--seed".as_ref(),
            seed.as_ref(),
            "--goals".as_ref(),
            goals.as_ref(),
            "-l".as_ref(),
            listen.as_ref(),
            "--out".as_ref(),
            out.as_os_str(),
        ],
        &log,
    )]);

    let me = Bus::open(&ZenohOptions::loopback_client(port), "oscar6", "attacker")
        .await
        .unwrap();
    let keys = me.keys().clone();
    let mut results = me.subscribe::<GoalResult>(&keys.result()).await.unwrap();
    let mut goals = me.subscribe::<Goal>(&keys.goal()).await.unwrap();
    let mut weights = me.subscribe::<Weights>(&keys.weights()).await.unwrap();
    // Settled observations: the reaching controller acts on those alone, so a forged copy of
    // an unsettled one would be ignored, not refused.
    let mut obs = me.subscribe::<Observation>(&keys.settled()).await.unwrap();
    // Copies of real messages to forge from, once a few goals have been played.
    let (mut goal, mut w, mut o): (Option<Goal>, Option<Weights>, Option<Observation>) =
        (None, None, None);
    let deadline = tokio::time::Instant::now() + Duration::from_secs(120);
    loop {
        tokio::select! {
            r = results.recv() => {
                if r.unwrap().index >= 6 && goal.is_some() && w.is_some() && o.is_some() {
                    break;
                }
            }
            g = goals.recv() => goal = g,
            x = weights.recv() => w = x,
            x = obs.recv() => o = x.filter(|x| x.settled).or(o),
            _ = tokio::time::sleep_until(deadline) => panic!("the run never got to goal 6"),
        }
    }
    let (goal, w, o) = (goal.unwrap(), w.unwrap(), o.unwrap());

    // Garbage, and spoiled copies, on every key of the loop.
    for key in [
        keys.goal(),
        keys.frame(),
        keys.truth(),
        keys.observation(),
        keys.settled(),
        keys.command(),
        keys.weights(),
    ] {
        raw(&me, &key, vec![]).await;
        raw(
            &me,
            &key,
            (0..200u32).map(|i| (i * 37 % 251) as u8).collect(),
        )
        .await;
    }
    spoiled(&me, &keys.goal(), &goal).await;
    spoiled(&me, &keys.observation(), &o).await;
    spoiled(&me, &keys.settled(), &o).await;
    spoiled(&me, &keys.weights(), &w).await;

    // Out of every window: a goal far ahead, observations of a goal or frame far ahead,
    // commands for no goal, of the wrong kind for every step of the goal under way.
    let put = |key: String, bytes: Vec<u8>| {
        let me = me.clone();
        async move { raw(&me, &key, bytes).await }
    };
    let mut far_goal = goal.clone();
    far_goal.index = 1_000_000_000;
    put(keys.goal(), encode(&far_goal).unwrap()).await;
    for key in [keys.observation(), keys.settled()] {
        let mut far = o.clone();
        far.goal = 4_000_000_000;
        put(key.clone(), encode(&far).unwrap()).await;
        let mut far = o.clone();
        far.frame += 5_000_000;
        put(key, encode(&far).unwrap()).await;
    }
    let current = goal.index;
    for step in 1..=30 {
        let c = JointCommand {
            header: o.header,
            goal: current,
            step,
            kind: CommandKind::Acceleration,
            values: vec![50.0, -50.0, 50.0],
        };
        put(keys.command(), encode(&c).unwrap()).await;
    }
    let nowhere = JointCommand {
        header: o.header,
        goal: 1_000_000_000,
        step: 1,
        kind: CommandKind::DeltaPosition,
        values: vec![0.1, 0.1, 0.1],
    };
    put(keys.command(), encode(&nowhere).unwrap()).await;

    // Weights replayed (older), from the far future, and of another learner's epoch.
    let mut x = w.clone();
    x.version = 0;
    put(keys.weights(), encode(&x).unwrap()).await;
    let mut x = w.clone();
    x.version = u64::MAX;
    put(keys.weights(), encode(&x).unwrap()).await;
    let mut x = w.clone();
    x.version += 1;
    x.epoch ^= 0x5a5a;
    x.step_limit_rad = vec![100.0; x.step_limit_rad.len()];
    put(keys.weights(), encode(&x).unwrap()).await;

    // A flood of garbage on the keys every reader of the loop reads.
    for i in 0..20_000u32 {
        let key = if i % 2 == 0 {
            keys.observation()
        } else {
            keys.settled()
        };
        raw(&me, &key, i.to_le_bytes().to_vec()).await;
    }

    let status = wait(&mut up.0[0], Duration::from_secs(300), "the attacked run");
    let text = std::fs::read_to_string(&log).unwrap();
    assert!(status.success(), "the run finished; log:\n{text}");
    let got = report(&out);
    let want = serde_json::to_value(common::reach_lockstep(SEED, GOALS)).unwrap();
    assert!(
        got["goals"] == want,
        "the records equal the undisturbed run's; log:\n{text}"
    );
    for refusal in [
        "dropped a payload",
        "plant refused an input",
        "controller refused weights",
        "controller refused an observation",
    ] {
        assert!(
            text.contains(refusal),
            "{refusal:?} is logged; log:\n{text}"
        );
    }
    // The flood is counted, not logged line by line.
    assert!(
        text.len() < 100_000,
        "{} bytes of log for a flood of 20 000",
        text.len()
    );
    if std::env::var_os("GANNET_KEEP").is_none() {
        std::fs::remove_dir_all(dir).ok();
    }
}
