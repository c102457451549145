//! A learner that is alive but sends none of the weights the controller waits for (one given
//! other settings, say) does not hang the loop: after `controller.learner_stall_s` the controller goes on
//! with the newest weights it holds.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::time::{Duration, Instant};

use gannet::setup::ControllerArg;
use gannet_bus::{shutdown, Bus};
use gannet_experiment::Task;
use gannet_tests::{first_observation, loopback_router, setup, Experimenter};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_silent_learner_holds_the_controller_up_only_for_the_stall_time() {
    let s = setup("oscar6", 3);
    let (router, client) = loopback_router().await;
    let (stop, stopped) = shutdown();
    // The "learner": alive, and silent.
    let learner = Bus::open(&client, &s.robot, "learner").await.unwrap();
    let _token = learner.alive().await.unwrap();

    let mut tester = Experimenter::open(&client, &s.robot).await;
    let mut cfg = s.services(ControllerArg::Learned).controller;
    let stall = 1.5;
    cfg.learner_stall_s = stall;
    let ctl_bus = Bus::open(&client, &s.robot, "controller").await.unwrap();
    let ctl = tokio::spawn(gannet_controller::run(ctl_bus, cfg, stopped.clone()));
    tokio::time::sleep(Duration::from_millis(500)).await;

    // Goal 4 waits for the weights trained through goal 2, which never come.
    let mut goal = s.experiment(5, 100, 0.0).start().unwrap();
    goal.index = 4;
    tester.goals.put(&goal).await.unwrap();
    let asked = Instant::now();
    tester
        .obs
        .put(&first_observation(tester.bus.header(), &goal))
        .await
        .unwrap();
    let c = tokio::time::timeout(Duration::from_secs(30), tester.cmds.recv())
        .await
        .expect("the controller went on after the stall time")
        .unwrap();
    let waited = asked.elapsed().as_secs_f64();
    assert_eq!((c.goal, c.step), (4, 1));
    // The timer cannot fire early; a late one is only a busy machine.
    assert!(
        waited >= 0.9 * stall,
        "it waited {waited:.2} s, not {stall} s"
    );
    stop.fire();
    ctl.await.unwrap().unwrap();
    router.close().await.unwrap();
}
