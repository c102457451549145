//! gannet-vision: turns a camera frame into the observation ξ = (ξx, ξy, ξA).
//!
//! The logic ([`blob`]) is pure: the largest 8-connected blob of white pixels, its centroid
//! relative to the image centre and its area, both in pixels, and whether it touches the
//! border. The service ([`run`]) subscribes to `plant/frame` and publishes
//! `vision/observation` through a cached publisher, so that a learner that restarts or loses
//! the network for a moment gets the observations it missed (the last `cache` of them); each
//! settled observation goes on `vision/settled` too, for the readers that act on a step's
//! settled frame only. It knows nothing about robots.

pub mod blob;

pub use blob::{find_blob, observe, Blob};

use gannet_bus::{Bus, BusError, Reask, Shutdown};
use gannet_schema::{CameraFrame, Observation};

use gannet_schema::Verdict;

/// Settled observations kept for a controller or an experiment that restarts: as many as
/// they ask for.
pub const SETTLED_CACHE: usize = 4096;
#[cfg(test)]
use gannet_schema::MAX_FRAMES_AHEAD;

/// Which frames vision takes: each once, in order, the next goal's at most (the loop cannot
/// run ahead of its vision) — a [`gannet_schema::Window`]. Vision keeps no state: a restarted
/// one takes the first frame it gets, and what it republishes its readers drop as already
/// taken.
#[derive(Debug)]
pub struct Window {
    window: gannet_schema::Window,
    /// Frames refused as beyond the window.
    pub refused: u64,
}

impl Default for Window {
    fn default() -> Self {
        Self {
            window: gannet_schema::Window::new(Some(1)),
            refused: 0,
        }
    }
}

impl Window {
    /// Whether to take frame `frame` of goal `goal` (moving the window if so).
    pub fn take(&mut self, goal: u32, frame: u32) -> bool {
        match self.window.check(goal, frame) {
            Verdict::Take => {
                self.window.take(goal, frame);
                true
            }
            Verdict::Taken => false,
            Verdict::Ahead => {
                self.refused += 1;
                false
            }
        }
    }
}

/// Runs the vision service until `shutdown` fires or its input closes. It asks the plant's
/// frame cache for what it missed when it starts and whenever no frame came for a while.
pub async fn run(bus: Bus, cache: usize, mut shutdown: Shutdown) -> Result<(), BusError> {
    let keys = bus.keys().clone();
    let mut frames = bus.subscribe_ordered::<CameraFrame>(&keys.frame()).await?;
    let out = bus
        .cached_publisher::<Observation>(&keys.observation(), cache)
        .await?;
    let settled = bus
        .cached_publisher::<Observation>(&keys.settled(), SETTLED_CACHE.min(cache))
        .await?;
    let _alive = bus.alive().await?;
    let mut window = Window::default();
    let mut reask = Reask::new();
    let refusals = gannet_bus::throttle::Throttle::default();
    let mut batch = asked(&bus).await?;
    loop {
        for frame in batch {
            let before = window.refused;
            if window.take(frame.goal, frame.frame) {
                reask.progressed();
                let obs = observe(&frame, bus.header());
                out.put(&obs).await?;
                if obs.settled {
                    settled.put(&obs).await?;
                }
            } else if window.refused != before {
                if let Some(held) = refusals.check(std::time::Instant::now()) {
                    tracing::warn!(
                        goal = frame.goal,
                        frame = frame.frame,
                        refused = window.refused,
                        held_back = held,
                        "vision refused a frame beyond the next goal or too far ahead"
                    );
                }
            }
        }
        batch = tokio::select! {
            _ = shutdown.wait() => break,
            f = frames.recv() => match f { Some(f) => vec![f], None => break },
            _ = reask.due() => {
                reask.asked();
                asked(&bus).await?
            }
        };
    }
    Ok(())
}

/// What the plant's frame cache holds, in order.
async fn asked(bus: &Bus) -> Result<Vec<CameraFrame>, BusError> {
    let mut h = bus
        .history::<CameraFrame>(&bus.keys().frame(), None, Reask::TIMEOUT)
        .await?;
    h.sort_by_key(|f| (f.goal, f.frame));
    Ok(h)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_are_taken_once_in_order_within_the_next_goal() {
        let mut w = Window::default();
        assert!(w.take(3, 7), "a fresh vision takes what comes first");
        assert!(w.take(3, 8));
        assert!(
            !w.take(3, 8) && !w.take(3, 2) && !w.take(2, 50),
            "taken or older"
        );
        assert!(w.take(3, 20), "frames lost on the way leave a gap");
        assert!(!w.take(5, 0), "a goal beyond the next");
        assert!(!w.take(3, 20 + MAX_FRAMES_AHEAD + 1));
        assert!(!w.take(u32::MAX, 0));
        assert_eq!(w.refused, 3);
        assert!(w.take(4, 0));
        assert_eq!(w.window.last(), Some((4, 0)));
    }
}
