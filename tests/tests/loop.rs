//! The loop over Zenoh: the services really talk over the bus, a run is reproducible, and it
//! matches the same logic run without a bus.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::BTreeSet;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use gannet::lockstep;
use gannet::play::{over_zenoh, How};
use gannet::setup::ControllerArg;
use gannet::setup::Setup;
use gannet_bus::{free_port, ZenohOptions};
use gannet_schema::Keys;
use gannet_tests::setup;

/// Setup I in lockstep: `goals` goals with `which` controller, the camera turned by `deg`
/// from goal `at` on.
fn reach(
    s: &Setup,
    which: ControllerArg,
    goals: u32,
    at: u32,
    deg: f64,
) -> Vec<gannet_experiment::GoalRecord> {
    lockstep::run(s, s.services(which), s.experiment(goals, at, deg), |_| {}).unwrap()
}

/// The same over Zenoh, with the learned controller.
async fn reach_over_zenoh(
    s: &Setup,
    goals: u32,
    at: u32,
    deg: f64,
) -> Vec<gannet_experiment::GoalRecord> {
    let services = s.services(ControllerArg::Learned);
    over_zenoh(
        s,
        services,
        s.experiment(goals, at, deg),
        &How::default(),
        |_| {},
    )
    .await
    .unwrap()
    .records
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn services_talk_over_zenoh_and_a_run_is_reproducible() {
    let s = setup("oscar6", 7);
    let port = free_port().unwrap();
    let listen = vec![format!("tcp/127.0.0.1:{port}")];
    let keys = Keys::new(&s.robot).unwrap();

    // A monitor on its own session, attached to the router through the extra endpoint.
    let seen = Arc::new(Mutex::new(BTreeSet::new()));
    let alive = Arc::new(Mutex::new(BTreeSet::new()));
    let run = {
        let s = s.clone();
        let listen = listen.clone();
        tokio::spawn(async move {
            let services = s.services(ControllerArg::Learned);
            over_zenoh(
                &s,
                services,
                s.experiment(12, 8, 45.0),
                &How {
                    listen,
                    ..How::default()
                },
                |_| {},
            )
            .await
            .map(|p| p.records)
        })
    };
    let monitor = loop {
        match zenoh::open(ZenohOptions::loopback_client(port).to_config().unwrap()).await {
            Ok(m) => break m,
            Err(_) => tokio::time::sleep(Duration::from_millis(20)).await,
        }
    };
    let seen2 = seen.clone();
    let _sub = monitor
        .declare_subscriber("gannet/**")
        .callback(move |sample| {
            seen2
                .lock()
                .unwrap()
                .insert(sample.key_expr().as_str().to_string());
        })
        .await
        .unwrap();
    let alive2 = alive.clone();
    let _tokens = monitor
        .liveliness()
        .declare_subscriber("gannet/**")
        .history(true)
        .callback(move |sample| {
            alive2
                .lock()
                .unwrap()
                .insert(sample.key_expr().as_str().to_string());
        })
        .await
        .unwrap();
    let on_bus = run.await.unwrap().unwrap();
    assert_eq!(on_bus.len(), 12);

    let seen = seen.lock().unwrap().clone();
    for key in keys.all_topics() {
        assert!(seen.contains(&key), "monitor never saw {key}; saw {seen:?}");
    }
    let alive = alive.lock().unwrap().clone();
    for svc in gannet_schema::SERVICES {
        assert!(
            alive.contains(&keys.alive(svc)),
            "no liveliness token of {svc}: {alive:?}"
        );
    }

    // Same seed, same records: again over Zenoh, and without a bus.
    let again = reach_over_zenoh(&s, 12, 8, 45.0).await;
    assert_eq!(on_bus, again);
    let direct = reach(&s, ControllerArg::Learned, 12, 8, 45.0);
    assert_eq!(on_bus, direct);
    // The camera turned where asked.
    assert!(direct
        .iter()
        .all(|g| (g.camera_rotation_deg != 0.0) == (g.index >= 8)));
}

#[test]
fn another_seed_gives_another_run() {
    let a = reach(&setup("oscar6", 1), ControllerArg::Learned, 4, 100, 0.0);
    let b = reach(&setup("oscar6", 2), ControllerArg::Learned, 4, 100, 0.0);
    assert_ne!(a, b);
}

#[test]
fn the_oracle_reaches_within_a_millimetre() {
    let recs = reach(&setup("oscar6", 3), ControllerArg::Oracle, 20, 100, 0.0);
    let mean2: f64 = recs.iter().map(|g| g.error_after(2)).sum::<f64>() / recs.len() as f64;
    assert!(mean2 < 1e-3, "oracle mean error after 2 steps {mean2}");
}

/// The learner learns an arm it was never tuned for: the KUKA KR6 as published, with only a
/// robot profile written for it. A short run must bring the error after two steps well down.
#[test]
fn learns_the_kuka_kr6_as_it_is() {
    let urdf = gannet_tests::root().join("../shared/robots/kuka_kr6.urdf");
    if !urdf.exists() {
        eprintln!(
            "skipped: {} not found (shared/ sits beside the checkout)",
            urdf.display()
        );
        return;
    }
    let s = setup("../shared/robots/kuka_kr6.urdf", 1);
    let recs = reach(&s, ControllerArg::Learned, 80, 1000, 0.0);
    let mean = |r: &[gannet_experiment::GoalRecord]| {
        r.iter().map(|g| g.error_after(2)).sum::<f64>() / r.len() as f64
    };
    let (first, last) = (mean(&recs[..20]), mean(&recs[60..]));
    eprintln!("KR6: mean error after step 2, goals 1-20 {first:.4} m, goals 61-80 {last:.4} m");
    assert!(last < 0.01, "goals 61-80: {last} m");
    assert!(last < first / 3.0, "{first} -> {last}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn the_change_the_learner_finds_is_in_the_records_over_zenoh_as_in_lockstep() {
    // The camera turns at goal 40 (0-based), once the network has learnt the world.
    let s = setup("oscar6", 3);
    let on_bus = reach_over_zenoh(&s, 48, 40, 45.0).await;
    let direct = reach(&s, ControllerArg::Learned, 48, 40, 45.0);
    let found = gannet_experiment::report::changes_found(&direct);
    assert!(
        found.len() == 1 && found[0].world_from_goal > 40,
        "the turn is found, and nothing before it: {found:?}"
    );
    assert_eq!(on_bus, direct);
}
