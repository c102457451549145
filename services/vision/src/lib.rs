//! gannet-vision
