//! Setup II over Zenoh: the five services fly, learn and score landing goals, and the run is
//! record for record the one lockstep plays, learning within goals (the default) or only
//! after each.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use gannet::lockstep;
use gannet::play::{over_zenoh, How};
use gannet::setup::Setup;
use gannet_tests::land_setup;

async fn zenoh_run(
    s: &Setup,
    goals: u32,
    progress: impl FnMut(&gannet_experiment::LandRecord),
) -> Vec<gannet_experiment::LandRecord> {
    let services = s.services(gannet::config::ControllerArg::Learned);
    let played = over_zenoh(s, services, s.landing(goals), &How::default(), progress)
        .await
        .unwrap();
    assert_eq!(played.stalled, None);
    played.records
}

fn lockstep_run(s: &Setup, goals: u32) -> Vec<gannet_experiment::LandRecord> {
    let services = s.services(gannet::config::ControllerArg::Learned);
    lockstep::run(s, services, s.landing(goals), |_| {}).unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn landing_over_zenoh_equals_lockstep() {
    let s = land_setup(3);
    let mut seen = 0;
    let bus = zenoh_run(&s, 24, |_| seen += 1).await;
    assert_eq!(seen, 24, "progress saw every goal");
    let lock = lockstep_run(&s, 24);
    assert_eq!(bus, lock);
    // The controller flew on learned weights: the later goals land far closer than the first.
    let d: Vec<f64> = bus.iter().map(|r| r.distance_at_tau_m).collect();
    let mean = |d: &[f64]| d.iter().sum::<f64>() / d.len() as f64;
    assert!(
        mean(&d[16..]) < mean(&d[..4]) / 4.0,
        "goals 1–4 {:.1} mm, 17–24 {:.1} mm",
        mean(&d[..4]) * 1e3,
        mean(&d[16..]) * 1e3
    );
    // Learning only after each goal (goal k on the weights through goal k − 2).
    let mut s = s;
    s.run.land.learn_every = 0;
    let bus = zenoh_run(&s, 8, |_| {}).await;
    assert_eq!(bus, lockstep_run(&s, 8));
    assert_ne!(bus, lock[..8], "a different run: it learns at other times");
}
