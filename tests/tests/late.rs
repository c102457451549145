//! A controller started after the learner has trained gets the current weights before its
//! first command (the learner answers queries with its latest weights).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::time::Duration;

use gannet::play::{over_zenoh, How};
use gannet::setup::ControllerArg;
use gannet_bus::{shutdown, Bus};
use gannet_experiment::Task;
use gannet_tests::{first_observation, loopback_router, setup, Experimenter};

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn a_late_controller_gets_the_latest_weights_at_once() {
    let s = setup("oscar6", 3);
    let state = std::env::temp_dir().join(format!("gannet-late-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&state);
    // A short run leaves a learner state trained through goal 2.
    let mut services = s.services(ControllerArg::Learned);
    services.state_dir = Some(state.clone());
    over_zenoh(
        &s,
        services,
        s.experiment(4, 100, 0.0),
        &How::default(),
        |_| {},
    )
    .await
    .unwrap();

    let (router, client) = loopback_router().await;
    let (stop, stopped) = shutdown();
    let learner_bus = Bus::open(&client, &s.robot, "learner").await.unwrap();
    let learner = tokio::spawn(gannet_learner::run(
        learner_bus,
        s.services(ControllerArg::Learned).learner,
        Some(state.clone()),
        stopped.clone(),
    ));
    // The learner resumes and publishes its weights before any controller exists.
    tokio::time::sleep(Duration::from_millis(800)).await;

    let mut tester = Experimenter::open(&client, &s.robot).await;
    let ctl_bus = Bus::open(&client, &s.robot, "controller").await.unwrap();
    let ctl = tokio::spawn(gannet_controller::run(
        ctl_bus,
        s.services(ControllerArg::Learned).controller,
        stopped.clone(),
    ));
    tokio::time::sleep(Duration::from_millis(500)).await;

    // Goal 4 runs on weights trained through goal 2: only the queried ones can serve it.
    let mut goal = s.experiment(5, 100, 0.0).start().unwrap();
    goal.index = 4;
    tester.goals.put(&goal).await.unwrap();
    tester
        .obs
        .put(&first_observation(tester.bus.header(), &goal))
        .await
        .unwrap();
    let c = tokio::time::timeout(Duration::from_secs(10), tester.cmds.recv())
        .await
        .expect("the late controller commanded: it had the weights")
        .unwrap();
    assert_eq!((c.goal, c.step), (4, 1));
    stop.fire();
    learner.await.unwrap().unwrap();
    ctl.await.unwrap().unwrap();
    router.close().await.unwrap();
    std::fs::remove_dir_all(&state).ok();
}
