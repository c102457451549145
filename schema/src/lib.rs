//! gannet-schema: every message that crosses the bus, every key expression, and the wire format.
//!
//! Every service of the loop (plant, vision, controller, learner, experiment) and every monitor
//! speaks through the types here. Nothing else in gannet builds a key or encodes a message.
//!
//! # Wire format
//!
//! A payload is one [postcard](https://docs.rs/postcard) encoding of one message struct, with
//! no framing and no trailing bytes. Field order and enum variant order are the protocol:
//! fields are appended, never reordered. Every message starts with a [`Header`]
//! (`version: u16`, `seq: u64`, `stamp_ns: u64`, as postcard varints), so a decoder reads the
//! header first and rejects an unknown version before it reads anything else
//! ([`wire::decode`]). Each Zenoh put carries the encoding
//! `application/octet-stream;gannet.<Type>.v<version>` ([`Message::encoding_schema`]), so a generic
//! tool can tell which type it sees. In postcard, integers other than `u8` are LEB128 varints
//! (signed ones zig-zag encoded), `f64` is 8 little-endian bytes, `bool` one byte, a `Vec` or
//! `String` is a varint length followed by its items, an `Option` is a `0`/`1` byte followed by
//! the value, and an enum is a varint variant index followed by its fields.
//!
//! The golden-byte tests in `wire.rs` pin the format: a change that breaks them is a protocol
//! change and must bump [`SCHEMA_VERSION`].

pub mod keys;
pub mod messages;
pub mod window;
pub mod wire;

pub use keys::{topic_of, KeyError, Keys, Topic, SERVICES, TOPICS};
pub use messages::*;
pub use window::{Verdict, Window};
pub use wire::{decode, decode_header, encode, DecodeError, EncodeError, Message};

/// The version written in every [`Header`]; decoders reject any other.
///
/// - 1: Setup I (step mode).
/// - 2: stream mode for Setup II: [`CommandKind::Acceleration`]; [`CameraFrame`] and
///   [`Observation`] end with the joints' velocities and accelerations; [`Goal`] ends with
///   `landing`; [`EndReason::Time`]; [`Weights`] end with the learner's observation counts.
/// - 3: [`Observation`] ends with `edge`, the disc seen whole from its edge when it is cut by
///   the image border.
/// - 4: learning within a landing goal: [`CameraFrame`] and [`Observation`] end with
///   `land_at_s` (the goal's τd, so the learner reads the constraint before the goal is over);
///   [`Weights`] carry `trained_through_frame` after `trained_through_goal`.
/// - 5: the schedule of learning within a landing goal travels with it: [`Landing`] ends with
///   `learn_every`, and so do [`CameraFrame`] and [`Observation`].
/// - 6: [`Weights`] end with `epoch`, the learner incarnation that made them.
/// - 7: [`JointState`] ends with `refused`, what the plant has refused by reason.
/// - 8: vision also puts each settled [`Observation`] on `vision/settled`, which the
///   controller and the experiment read in step mode instead of every observation.
/// - 9: [`Weights`] end with `world` ([`World`]), what the learner's change detection has
///   found; the experiment reads it too, into each goal's record.
/// - 10: [`World`] ends with `new_ground`, the surprises the learner did not take for a
///   change.
pub const SCHEMA_VERSION: u16 = 10;

/// Frames a message may lie ahead of the last one of its goal a reader took (a goal has tens
/// to hundreds of frames, and a reader that missed some skips them): further than this is no
/// plant's, and is refused.
pub const MAX_FRAMES_AHEAD: u32 = 10_000;
