//! gannet-neural
