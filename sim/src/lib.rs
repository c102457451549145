//! gannet-sim: the simulated plant. Pure and deterministic: no Zenoh, no clocks, no threads.
//!
//! - [`robot`]: a serial arm read from a URDF (meshes ignored), forward kinematics, and the
//!   wrist's tool-orientation lock that keeps the optical axis pointing straight down.
//! - [`builtin`]: the arms and profiles shipped inside the binary (OSCAR-6 by default).
//! - [`profile`]: the small robot profile beside a URDF: which joints move the hand, which hold
//!   the camera, where the camera sits, where goals may start.
//! - [`dynamics`]: per-joint PID position control on an inertia with friction, at 1 ms.
//! - [`camera`]: an eye-in-hand pinhole camera that renders a disc on the table into a
//!   thresholded binary image, supersampled at the disc's edge.
//! - [`simulator`]: all of it together, executing step-mode commands and grabbing frames.
//! - [`oracle`]: the controller that knows the true kinematics and camera model, the floor of
//!   what perception allows.
//!
//! In the loop this crate sits behind the plant service (and the experiment uses its
//! kinematics to place reachable targets).

pub mod builtin;
pub mod camera;
pub mod dynamics;
pub mod error;
pub mod oracle;
pub mod profile;
pub mod robot;
pub mod simulator;

pub use builtin::RobotSource;
pub use camera::{Camera, RenderNoise};
pub use error::SimError;
pub use profile::Profile;
pub use robot::{Chain, RobotModel};
pub use simulator::{Frame, SimState, Simulator, WristDemand};
