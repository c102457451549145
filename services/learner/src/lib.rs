//! gannet-learner
