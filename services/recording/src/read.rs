//! [`Recording`]: a gannet recording read back. Its wire messages come in the order they were
//! received, with the key, the gannet type and both times; its metadata says what was
//! recorded and, when known, the run file.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::format::*;
use crate::RecordingError;

/// One recorded wire message.
#[derive(Debug, Clone, PartialEq)]
pub struct WireMessage {
    /// The Zenoh key it was put on.
    pub key: String,
    /// Its gannet type (`Goal`, `Observation`, …).
    pub ty: String,
    /// Simulated time, nanoseconds.
    pub log_time: u64,
    /// Wall time when it was received, nanoseconds since the Unix epoch.
    pub publish_time: u64,
    /// The payload as it was put.
    pub data: Vec<u8>,
}

/// A recording, read whole into memory.
#[derive(Debug)]
pub struct Recording {
    path: PathBuf,
    bytes: Vec<u8>,
    metadata: BTreeMap<String, String>,
}

impl Recording {
    /// Reads `path`; an MCAP file without gannet's metadata is refused by name.
    pub fn open(path: &Path) -> Result<Self, RecordingError> {
        let name = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|source| RecordingError::Io {
            path: name.clone(),
            source,
        })?;
        let mcap = |source| RecordingError::Mcap {
            path: name.clone(),
            source,
        };
        let summary = mcap::Summary::read(&bytes).map_err(mcap)?.ok_or_else(|| {
            RecordingError::NotGannet {
                path: name.clone(),
                detail: "it has no summary section (was the recording cut short?)".into(),
            }
        })?;
        let mut metadata = None;
        for idx in &summary.metadata_indexes {
            if idx.name == METADATA {
                metadata = Some(mcap::read::metadata(&bytes, idx).map_err(mcap)?.metadata);
            }
        }
        let metadata = metadata.ok_or_else(|| RecordingError::NotGannet {
            path: name.clone(),
            detail: format!("it holds no {METADATA:?} metadata record: not a gannet recording"),
        })?;
        if let Some(v) = metadata.get(META_SCHEMA_VERSION) {
            if v != &gannet_schema::SCHEMA_VERSION.to_string() {
                return Err(RecordingError::NotGannet {
                    path: name,
                    detail: format!(
                        "recorded with schema version {v}, this build speaks {}",
                        gannet_schema::SCHEMA_VERSION
                    ),
                });
            }
        }
        Ok(Self {
            path: path.to_path_buf(),
            bytes,
            metadata,
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The gannet metadata record.
    pub fn metadata(&self) -> &BTreeMap<String, String> {
        &self.metadata
    }

    /// The run file of the run recorded, when the recorder knew it.
    pub fn run_file(&self) -> Option<&str> {
        self.metadata.get(META_RUN_FILE).map(String::as_str)
    }

    /// Every wire message in the order it was received, those of `keep` (a key's last part,
    /// `observation`, `goal`, …, or its whole key) only when it is given.
    pub fn wire(&self, keep: Option<&[String]>) -> Result<Vec<WireMessage>, RecordingError> {
        let stream =
            mcap::MessageStream::new(&self.bytes).map_err(|source| RecordingError::Mcap {
                path: self.path.display().to_string(),
                source,
            })?;
        let mut out = Vec::new();
        for m in stream {
            let m = m.map_err(|source| RecordingError::Mcap {
                path: self.path.display().to_string(),
                source,
            })?;
            if m.channel.message_encoding != WIRE_ENCODING {
                continue;
            }
            let Some((ty, _)) = m
                .channel
                .schema
                .as_ref()
                .and_then(|s| parse_wire_schema(&s.name))
            else {
                continue;
            };
            let key = &m.channel.topic;
            if let Some(keep) = keep {
                let last = key.rsplit('/').next().unwrap_or(key);
                if !keep.iter().any(|k| k == key || k == last) {
                    continue;
                }
            }
            out.push(WireMessage {
                key: key.clone(),
                ty: ty.to_string(),
                log_time: m.log_time,
                publish_time: m.publish_time,
                data: m.data.into_owned(),
            });
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Recorder, RecorderOptions};
    use gannet_schema::{encode, CommandKind, Header, JointCommand, JointState, Refused};

    fn scratch(name: &str) -> PathBuf {
        let p = std::env::temp_dir().join(format!("gannet-rec-{name}-{}.mcap", std::process::id()));
        let _ = std::fs::remove_file(&p);
        p
    }

    fn state(t: f64) -> JointState {
        JointState {
            header: Header::now(1),
            goal: 0,
            step: 0,
            sim_time_s: t,
            position_rad: vec![0.1, 0.2],
            velocity_rad_s: vec![0.0, 0.0],
            refused: Refused::default(),
        }
    }

    #[test]
    fn what_is_put_reads_back_in_order_with_simulated_log_times() {
        let path = scratch("order");
        let mut r = Recorder::create(
            &path,
            RecorderOptions {
                keyexpr: "gannet/**".into(),
                run_file: Some("seed = 4\n".into()),
                ..RecorderOptions::default()
            },
        )
        .unwrap();
        let s = encode(&state(2.5)).unwrap();
        let c = encode(&JointCommand {
            header: Header::now(2),
            goal: 0,
            step: 1,
            kind: CommandKind::DeltaPosition,
            values: vec![0.01, 0.02],
        })
        .unwrap();
        r.put("gannet/x/plant/state", None, &s, 111).unwrap();
        r.put(
            "gannet/x/controller/command",
            Some("gannet.JointCommand.v8"),
            &c,
            222,
        )
        .unwrap();
        r.put("gannet/x/controller/command", None, b"\x01\x02", 333)
            .unwrap();
        r.put("elsewhere/key", None, &c, 444).unwrap();
        let summary = r.finish().unwrap();
        assert_eq!(summary.refused.values().sum::<u64>(), 2, "{summary:?}");
        assert_eq!(summary.messages["gannet/x/plant/state"], 1);
        assert_eq!(summary.messages[JOINTS], 1);
        // An existing file is not overwritten.
        assert!(Recorder::create(&path, RecorderOptions::default()).is_err());

        let rec = Recording::open(&path).unwrap();
        assert_eq!(rec.run_file(), Some("seed = 4\n"));
        let wire = rec.wire(None).unwrap();
        assert_eq!(wire.len(), 2);
        assert_eq!(
            (wire[0].ty.as_str(), wire[0].log_time, wire[0].publish_time),
            ("JointState", 2_500_000_000, 111)
        );
        // A command carries no simulated time: it takes the newest received before it.
        assert_eq!(
            (wire[1].ty.as_str(), wire[1].log_time, &wire[1].data),
            ("JointCommand", 2_500_000_000, &c)
        );
        let only = rec.wire(Some(&["command".to_string()])).unwrap();
        assert_eq!(only.len(), 1);
        std::fs::remove_file(&path).ok();
    }

    #[test]
    fn a_file_that_is_not_a_gannet_recording_is_named() {
        let path = scratch("not");
        std::fs::write(&path, b"hello").unwrap();
        let e = Recording::open(&path).unwrap_err().to_string();
        assert!(e.contains(&path.display().to_string()), "{e}");
        let missing = Recording::open(Path::new("/nonexistent/x.mcap")).unwrap_err();
        assert!(missing.to_string().contains("/nonexistent/x.mcap"));
        std::fs::remove_file(&path).ok();
    }
}
