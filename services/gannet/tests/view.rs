//! `gannet view` beside a running `gannet up`: a WebSocket client speaking the Foxglove
//! WebSocket protocol subscribes to the camera image and receives images of the camera's
//! size while the run plays.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::time::{Duration, Instant};

use foxglove::Decode;
use futures_util::{SinkExt, StreamExt};
use tokio_tungstenite::tungstenite::client::IntoClientRequest;
use tokio_tungstenite::tungstenite::Message;

use common::{default_setup, spawn, Kill};
use gannet::config::SetupArg;

#[test]
fn a_foxglove_client_receives_the_camera_images_while_a_run_plays() {
    let port = gannet_bus::free_port().unwrap();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let ws = gannet_bus::free_port().unwrap();
    let out = std::env::temp_dir().join(format!("gannet-view-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let listen = format!("127.0.0.1:{ws}");
    let mut kids = Kill(vec![spawn(&[
        "view",
        "--listen",
        &listen,
        "--mode",
        "client",
        "-e",
        &endpoint,
        "--no-multicast-scouting",
    ])]);
    // The run's router listens where the viewer connects (it retries until it is there).
    kids.0.push(spawn(&[
        "up",
        "--quiet",
        "--goals",
        "400",
        "-l",
        &endpoint,
        "--out",
        out.to_str().unwrap(),
    ]));
    let cam = default_setup(SetupArg::Reach, 1).profile.camera;
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    let images = rt.block_on(async {
        let t0 = Instant::now();
        let deadline = Duration::from_secs(120);
        let mut request = format!("ws://{listen}").into_client_request().unwrap();
        request
            .headers_mut()
            .insert("sec-websocket-protocol", "foxglove.sdk.v1".parse().unwrap());
        let (mut socket, _) = loop {
            match tokio_tungstenite::connect_async(request.clone()).await {
                Ok(s) => break s,
                Err(e) => {
                    assert!(
                        t0.elapsed() < deadline,
                        "no Foxglove server on {listen}: {e}"
                    );
                    tokio::time::sleep(Duration::from_millis(100)).await;
                }
            }
        };
        let mut subscribed = false;
        let mut images = Vec::new();
        while images.len() < 3 {
            let left = deadline.saturating_sub(t0.elapsed());
            let msg = tokio::time::timeout(left, socket.next())
                .await
                .expect("images within 120 s")
                .expect("the server keeps the connection")
                .unwrap();
            match msg {
                Message::Text(t) if !subscribed => {
                    let v: serde_json::Value = serde_json::from_str(&t).unwrap();
                    if v["op"] != "advertise" {
                        continue;
                    }
                    let chans = v["channels"].as_array().unwrap();
                    let Some(c) = chans.iter().find(|c| c["topic"] == "/camera/image") else {
                        continue;
                    };
                    assert_eq!(c["schemaName"], "foxglove.RawImage");
                    let sub = serde_json::json!({
                        "op": "subscribe",
                        "subscriptions": [{"id": 7, "channelId": c["id"]}],
                    });
                    socket.send(Message::text(sub.to_string())).await.unwrap();
                    subscribed = true;
                }
                Message::Binary(b) if b.first() == Some(&1) => {
                    // opcode 1 (message data), subscription id, log time, payload
                    assert_eq!(u32::from_le_bytes(b[1..5].try_into().unwrap()), 7);
                    let img = foxglove::schemas::RawImage::decode(&b[13..]).unwrap();
                    images.push(img);
                }
                _ => {}
            }
        }
        images
    });
    drop(kids);
    for img in &images {
        assert_eq!((img.width, img.height), (cam.width_px, cam.height_px));
        assert_eq!(img.encoding, "mono8");
        assert_eq!(img.data.len(), (cam.width_px * cam.height_px) as usize);
    }
    // The object is in view in some of them: white pixels.
    assert!(images.iter().any(|i| i.data.contains(&255)));
    std::fs::remove_dir_all(&out).ok();
}
