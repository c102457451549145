//! gannet-vision: turns a camera frame into the observation ξ = (ξx, ξy, ξA).
//!
//! The logic ([`blob`]) is pure: the largest 8-connected blob of white pixels, its centroid
//! relative to the image centre and its area, both in pixels, and whether it touches the
//! border. The service ([`run`]) subscribes to `plant/frame` and publishes
//! `vision/observation` through a cached publisher, so that a learner that restarts or loses
//! the network for a moment gets the observations it missed (the last `cache` of them); it
//! knows nothing about robots.

pub mod blob;

pub use blob::{find_blob, observe, Blob};

use gannet_bus::{Bus, BusError, Shutdown};
use gannet_schema::{CameraFrame, Observation};

/// Runs the vision service until `shutdown` fires or its input closes.
pub async fn run(bus: Bus, cache: usize, mut shutdown: Shutdown) -> Result<(), BusError> {
    let keys = bus.keys().clone();
    let mut frames = bus.subscribe::<CameraFrame>(&keys.frame()).await?;
    let out = bus
        .cached_publisher::<Observation>(&keys.observation(), cache)
        .await?;
    let _alive = bus.alive().await?;
    loop {
        tokio::select! {
            _ = shutdown.wait() => break,
            f = frames.recv() => {
                let Some(frame) = f else { break };
                let obs = observe(&frame, bus.header());
                out.put(&obs).await?;
            }
        }
    }
    Ok(())
}
