//! The `gannet` binary's library.
//!
//! - [`config`]: the run file (and [`checked`], its range-checked numbers); [`setup`]: from
//!   the run file and the robot to the configuration of every service.
//! - [`up`]: `gannet up`, over [`reaching`] (Setup I) and [`landing`] (Setup II), which play
//!   through [`play`]: over Zenoh, or in [`lockstep`] without a bus.
//! - [`procs`]: each service as its own process; [`launch`]: many processes from a file.
//! - [`sweep`]: `gannet sweep`, one run per seed and the figures across seeds.
//! - [`tools`]: echo, hz and monitor; [`bench`]: benchmarks; [`netns`]: two hosts on one
//!   machine for tests and benchmarks; [`noise_unit`]: Setup II's unit of camera noise.

pub mod bench;
pub mod bench_train;
pub mod certs;
pub mod checked;
pub mod compare;
pub mod config;
pub mod landing;
pub mod launch;
pub mod learn;
pub mod lockstep;
pub mod netns;
pub mod noise_unit;
pub mod play;
pub mod procs;
pub mod reaching;
pub mod record;
pub mod recorder;
pub mod replay;
pub mod robot_check;
pub mod secure;
pub mod setup;
pub mod sweep;
pub mod tools;
pub mod up;
pub mod view;
