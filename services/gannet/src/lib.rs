//! The `gannet` binary's library: flags to configurations ([`setup`]), `gannet up` ([`up`])
//! and the bus-free lockstep loop used by tests and sweeps ([`lockstep`]).

pub mod lockstep;
pub mod setup;
pub mod up;
