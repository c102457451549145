//! The `gannet` binary's library: flags to configurations ([`setup`]), `gannet up` ([`up`])
//! the bus-free lockstep loop used by tests and sweeps ([`lockstep`]), and each service as
//! its own process ([`procs`]), the monitoring tools ([`tools`]) and two hosts on one machine
//! for tests and benchmarks ([`netns`]).

pub mod bench;
pub mod land;
pub mod launch;
pub mod lockstep;
pub mod netns;
pub mod noise;
pub mod procs;
pub mod setup;
pub mod tools;
pub mod up;
