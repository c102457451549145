//! gannet-bus
