//! The bus under bad input: an undecodable payload is counted and dropped, and the service
//! goes on.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::time::Duration;

use gannet_bus::{shutdown, Bus};
use gannet_schema::{encode, CameraFrame, Header, Observation};
use gannet_tests::loopback_router;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_service_survives_undecodable_payloads() {
    let (router, client) = loopback_router().await;
    let vision = Bus::open(&client, "testbot", "vision").await.unwrap();
    let tester = Bus::open(&client, "testbot", "plant").await.unwrap();
    let keys = tester.keys().clone();
    let (stop, stopped) = shutdown();
    let task = tokio::spawn(gannet_vision::run(vision, 100, stopped));
    let mut obs = tester
        .subscribe::<Observation>(&keys.observation())
        .await
        .unwrap();
    // Also count what a typed subscriber makes of garbage on the frame key.
    let mut frames = tester
        .subscribe::<CameraFrame>(&keys.frame())
        .await
        .unwrap();
    tokio::time::sleep(Duration::from_millis(300)).await;

    let raw = tester
        .session()
        .declare_publisher(keys.frame())
        .await
        .unwrap();
    raw.put(vec![1u8, 2, 3]).await.unwrap();
    raw.put(vec![0xffu8; 40]).await.unwrap();
    let mut bits = vec![0u8; CameraFrame::packed_len(16, 16)];
    bits[17] = 0xff; // a row of 8 white pixels
    let frame = CameraFrame {
        header: Header::now(0),
        goal: 3,
        step: 1,
        frame: 9,
        settled: true,
        sim_time_s: 1.0,
        joints_rad: vec![0.0; 6],
        width: 16,
        height: 16,
        bits,
        velocities_rad_s: vec![0.5; 6],
        accelerations_rad_s2: vec![-1.0; 6],
        land_at_s: Some(3.0),
        learn_every: 0,
    };
    raw.put(encode(&frame).unwrap()).await.unwrap();
    let o = tokio::time::timeout(Duration::from_secs(10), obs.recv())
        .await
        .unwrap()
        .unwrap();
    assert_eq!((o.goal, o.step, o.frame), (3, 1, 9));
    assert_eq!(
        (o.velocities_rad_s, o.accelerations_rad_s2),
        (vec![0.5; 6], vec![-1.0; 6]),
        "vision passes the joint rates on"
    );
    assert_eq!(o.land_at_s, Some(3.0), "and the landing time");
    assert!(o.visible && o.xi.area_px == 8.0);
    let f = tokio::time::timeout(Duration::from_secs(10), frames.recv())
        .await
        .unwrap()
        .unwrap();
    assert_eq!(f.frame, 9, "the good frame comes through");
    assert_eq!(frames.undecodable(), 2, "both bad payloads were counted");
    stop.fire();
    task.await.unwrap().unwrap();
    router.close().await.unwrap();
}
