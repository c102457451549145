//! gannet-experiment
