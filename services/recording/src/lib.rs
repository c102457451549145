//! Recordings of the bus: MCAP files that hold every gannet message as its wire bytes, on a
//! channel per key, beside viewer channels in Foxglove's well-known schemas (the camera image,
//! the blob, the joints, the camera's and the target's poses, each goal's errors).
//!
//! - [`format`]: what a gannet recording is: its profile, channels, schemas and metadata.
//! - [`write`]: [`Recorder`], which takes what a subscriber receives and writes the file.
//! - [`read`]: [`Recording`], the file read back: its wire messages in order, its metadata.
//! - [`wire`]: a received payload's type, its decoding and its simulated time.
//! - [`view`]: the viewer channels' messages made from gannet messages, for the file and for
//!   `gannet view`'s live server alike.
//!
//! No Zenoh in here: `gannet record`, `replay`, `learn --from` and `view` are the shells.

pub mod format;
pub mod read;
pub mod view;
pub mod wire;
pub mod write;

pub use read::{Recording, WireMessage};
pub use write::{Recorder, RecorderOptions, Summary};

/// Why a recording could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("{path}: not a readable MCAP file: {source}")]
    Mcap {
        path: String,
        source: mcap::McapError,
    },
    #[error("{path}: {detail}")]
    NotGannet { path: String, detail: String },
}
