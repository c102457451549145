//! gannet-plant
