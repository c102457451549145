//! gannet-tests
