//! gannet
