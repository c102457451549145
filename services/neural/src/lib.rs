//! gannet-neural: the learning machinery, pure and deterministic.
//!
//! - [`mlp`]: a feed-forward network (tanh hidden layers, linear outputs) with input and
//!   output normalisation, evaluated one input at a time.
//! - [`kernel`]: the cost and gradient of a network over a batch of samples, forward and
//!   backward in one pass, vectorised and allocation-free.
//! - [`train`]: training by Polak–Ribière conjugate gradient with Powell restarts (argmin's
//!   `NonlinearConjugateGradient` with a Moré–Thuente line search), warm-started.
//! - [`bins`]: the hypercube of bins that decides which learning samples are kept.
//! - [`reach`]: Setup I's inputs and outputs, shared by the learner and the controller.
//! - [`land`]: Setup II's inputs and outputs, from the scale-free features ([`features`]),
//!   local polynomial fits ([`fits`]) and the time-to-contact constraint ([`constraint`]).
//! - [`noise`]: how clean the camera is, read from a goal's frames (a Kalman filter's
//!   likeliest signal-to-noise ratio).
//!
//! The learner service trains with it; the controller evaluates it.

pub mod bins;
pub mod constraint;
pub mod features;
pub mod fits;
pub mod kernel;
pub mod land;
pub mod mlp;
pub mod noise;
pub mod reach;
pub mod train;

pub use bins::{BinAxis, Bins, Sample};
pub use land::Land;
pub use mlp::{Mlp, NetError};
pub use reach::{AreaFeature, Reach};
pub use train::{train, Method, TrainConfig, TrainReport};
