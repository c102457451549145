//! [`Recorder`]: takes what a subscriber receives, key by key, and writes a gannet recording
//! ([`crate::format`]). It is synchronous and does its compression in the caller's thread:
//! the shells run it on a thread of its own, beside the loop.

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use crate::format::*;
use crate::view::{self, Viewed, Viewer};
use crate::wire::{decode_wire, type_of, Refusal, Wire};
use crate::RecordingError;
use foxglove::Encode;

/// How to record.
#[derive(Debug, Clone, Default)]
pub struct RecorderOptions {
    /// The key expression subscribed to (written in the metadata).
    pub keyexpr: String,
    /// Keep only the camera frames the arm had settled on; every other message is kept.
    pub settled_frames_only: bool,
    /// Leave out the viewer channels (the wire channels alone replay the run).
    pub no_viewer: bool,
    /// The run file (TOML) of the run, when known: `gannet learn --from` takes it from here.
    pub run_file: Option<String>,
    /// The robot's joint names, for the joints channel.
    pub joint_names: Vec<String>,
}

/// What a recording holds, when it is finished.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Summary {
    pub path: PathBuf,
    /// Messages per channel topic (wire keys and viewer channels).
    pub messages: BTreeMap<String, u64>,
    /// Camera frames left out because the arm was moving (with `settled_frames_only`).
    pub unsettled_frames_left_out: u64,
    /// Payloads not recorded, by reason.
    pub refused: BTreeMap<&'static str, u64>,
    /// Simulated time covered, seconds.
    pub sim_span_s: f64,
    /// The file's size, bytes.
    pub bytes: u64,
}

/// Writes one recording.
pub struct Recorder {
    path: PathBuf,
    out: mcap::Writer<BufWriter<File>>,
    opts: RecorderOptions,
    /// Channel id per topic.
    channels: HashMap<String, u16>,
    /// Next sequence number per channel.
    seq: HashMap<u16, u32>,
    /// The newest simulated time received, nanoseconds.
    clock_ns: u64,
    first_ns: Option<u64>,
    viewer: Viewer,
    summary: Summary,
}

impl std::fmt::Debug for Recorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recorder")
            .field("path", &self.path)
            .field("summary", &self.summary)
            .finish_non_exhaustive()
    }
}

fn mcap_err(path: &Path) -> impl Fn(mcap::McapError) -> RecordingError + '_ {
    move |source| RecordingError::Mcap {
        path: path.display().to_string(),
        source,
    }
}

impl Recorder {
    /// Creates `path` (refusing to overwrite one that exists) and writes the header and
    /// metadata.
    pub fn create(path: &Path, opts: RecorderOptions) -> Result<Self, RecordingError> {
        let io = |source| RecordingError::Io {
            path: path.display().to_string(),
            source,
        };
        let file = File::options()
            .write(true)
            .create_new(true)
            .open(path)
            .map_err(io)?;
        let mut out = mcap::WriteOptions::new()
            .profile(PROFILE)
            .library(format!("gannet {}", env!("CARGO_PKG_VERSION")))
            // zstd's fastest level: a run's images compress well at any level, and the
            // recorder shares the machine with the loop.
            .compression(Some(mcap::Compression::Zstd))
            .compression_level(1)
            // Chunk CRCs are over the uncompressed bytes, most of them images; the file's
            // data and summary sections keep theirs.
            .calculate_chunk_crcs(false)
            // In the caller's thread: the recorder's thread is already beside the loop.
            .compression_threads(0)
            .create(BufWriter::new(file))
            .map_err(mcap_err(path))?;
        let mut meta = BTreeMap::from([
            (
                META_VERSION.to_string(),
                env!("CARGO_PKG_VERSION").to_string(),
            ),
            (
                META_SCHEMA_VERSION.to_string(),
                gannet_schema::SCHEMA_VERSION.to_string(),
            ),
            (META_KEYEXPR.to_string(), opts.keyexpr.clone()),
            (
                META_FRAMES.to_string(),
                if opts.settled_frames_only {
                    "settled"
                } else {
                    "all"
                }
                .to_string(),
            ),
        ]);
        if let Some(run) = &opts.run_file {
            meta.insert(META_RUN_FILE.to_string(), run.clone());
        }
        out.write_metadata(&mcap::records::Metadata {
            name: METADATA.to_string(),
            metadata: meta,
        })
        .map_err(mcap_err(path))?;
        Ok(Self {
            path: path.to_path_buf(),
            out,
            viewer: Viewer::new(opts.joint_names.clone()).settled_only(opts.settled_frames_only),
            opts,
            channels: HashMap::new(),
            seq: HashMap::new(),
            clock_ns: 0,
            first_ns: None,
            summary: Summary {
                path: path.to_path_buf(),
                ..Summary::default()
            },
        })
    }

    fn channel(
        &mut self,
        topic: &str,
        encoding: &str,
        schema: (&str, &str, &[u8]),
    ) -> Result<u16, RecordingError> {
        if let Some(&id) = self.channels.get(topic) {
            return Ok(id);
        }
        let err = mcap_err(&self.path);
        let schema_id = self
            .out
            .add_schema(schema.0, schema.1, schema.2)
            .map_err(&err)?;
        let id = self
            .out
            .add_channel(schema_id, topic, encoding, &BTreeMap::new())
            .map_err(&err)?;
        self.channels.insert(topic.to_string(), id);
        Ok(id)
    }

    fn write(
        &mut self,
        channel: u16,
        topic: &str,
        log_time: u64,
        wall_ns: u64,
        data: &[u8],
    ) -> Result<(), RecordingError> {
        let seq = self.seq.entry(channel).or_insert(0);
        *seq = seq.wrapping_add(1);
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: *seq,
            log_time,
            publish_time: wall_ns,
        };
        self.out
            .write_to_known_channel(&header, data)
            .map_err(mcap_err(&self.path))?;
        *self.summary.messages.entry(topic.to_string()).or_insert(0) += 1;
        Ok(())
    }

    fn viewer_message<T: Encode>(
        &mut self,
        topic: &str,
        msg: &T,
        log_time: u64,
        wall_ns: u64,
    ) -> Result<(), RecordingError> {
        let Some(schema) = T::get_schema() else {
            return Ok(());
        };
        let id = self.channel(
            topic,
            &T::get_message_encoding(),
            (&schema.name, &schema.encoding, &schema.data),
        )?;
        let mut buf = Vec::new();
        if msg.encode(&mut buf).is_err() {
            *self
                .summary
                .refused
                .entry("a viewer message did not encode")
                .or_insert(0) += 1;
            return Ok(());
        }
        self.write(id, topic, log_time, wall_ns, &buf)
    }

    /// Records one payload received on `key`, its Zenoh encoding's schema `schema` (the type
    /// is taken from it, else from the key's topic), at wall time `wall_ns`. A payload that
    /// is not a gannet message of its type is counted in the summary, not written.
    pub fn put(
        &mut self,
        key: &str,
        schema: Option<&str>,
        bytes: &[u8],
        wall_ns: u64,
    ) -> Result<(), RecordingError> {
        let decoded = type_of(key, schema)
            .ok_or(Refusal::UnknownType)
            .and_then(|ty| decode_wire(&ty, bytes).map(|w| (ty, w)));
        let (ty, wire) = match decoded {
            Ok(d) => d,
            Err(r) => {
                *self.summary.refused.entry(r.reason()).or_insert(0) += 1;
                return Ok(());
            }
        };
        if let Wire::Frame(f) = &wire {
            if self.opts.settled_frames_only && !f.settled {
                self.summary.unsettled_frames_left_out += 1;
                return Ok(());
            }
        }
        let log_time = match wire.sim_time_s() {
            Some(t) => {
                let ns = view::sim_ns(t);
                self.clock_ns = self.clock_ns.max(ns);
                ns
            }
            None => self.clock_ns,
        };
        self.first_ns.get_or_insert(log_time);
        let name = wire_schema_name(&ty);
        let data = wire_schema_data(&ty);
        let id = self.channel(key, WIRE_ENCODING, (&name, WIRE_SCHEMA_ENCODING, &data))?;
        self.write(id, key, log_time, wall_ns, bytes)?;
        if self.opts.no_viewer {
            return Ok(());
        }
        match self.viewer.view(key, &wire) {
            Some(Viewed::Image(m)) => self.viewer_message(IMAGE, &m, log_time, wall_ns),
            Some(Viewed::Blob(m)) => self.viewer_message(BLOB, &m, log_time, wall_ns),
            Some(Viewed::Joints(m)) => self.viewer_message(JOINTS, &m, log_time, wall_ns),
            Some(Viewed::Transforms(m)) => self.viewer_message(TF, &m, log_time, wall_ns),
            Some(Viewed::Errors(v)) => {
                let id = self.channel(
                    ERRORS,
                    "json",
                    ("gannet.GoalErrors", "jsonschema", ERRORS_SCHEMA.as_bytes()),
                )?;
                self.write(id, ERRORS, log_time, wall_ns, v.to_string().as_bytes())
            }
            None => Ok(()),
        }
    }

    /// Writes the summary section and closes the file.
    pub fn finish(mut self) -> Result<Summary, RecordingError> {
        self.out.finish().map_err(mcap_err(&self.path))?;
        drop(self.out);
        self.summary.bytes = std::fs::metadata(&self.path).map_or(0, |m| m.len());
        self.summary.sim_span_s =
            self.clock_ns.saturating_sub(self.first_ns.unwrap_or(0)) as f64 / 1e9;
        Ok(self.summary)
    }
}
