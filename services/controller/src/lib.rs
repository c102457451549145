//! gannet-controller
