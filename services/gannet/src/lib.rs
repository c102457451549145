//! The `gannet` binary's library: flags to configurations ([`setup`]), `gannet up` ([`up`])
//! the bus-free lockstep loop used by tests and sweeps ([`lockstep`]), and each service as
//! its own process ([`procs`]), and the monitoring tools ([`tools`]).

pub mod launch;
pub mod lockstep;
pub mod procs;
pub mod setup;
pub mod tools;
pub mod up;
