//! The learner's state directory: bins and weights in one file, written atomically
//! (a temporary file, synced, then renamed over the old one). The file names whose state it
//! is ([`Identity`]: robot, setup, seed and a hash of the settings that shape it) and carries
//! a checksum of the state, so a learner never resumes another's state or a damaged one.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::learner::LearnerState;

const FILE: &str = "learner-state.postcard";
/// Bumped when the file's or [`LearnerState`]'s layout changes.
const FORMAT: u16 = 6;

/// Whose state a file holds.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Identity {
    pub robot: String,
    pub setup: String,
    pub seed: u64,
    /// A hash of the learner's settings (CRC-32 of their description).
    pub settings: u32,
}

impl std::fmt::Display for Identity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "robot {}, setup {}, seed {}, settings {:08x}",
            self.robot, self.setup, self.seed, self.settings
        )
    }
}

#[derive(Debug, Error)]
pub enum StoreError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error(
        "{path}: not a learner state of this version ({detail}); move it away to start afresh"
    )]
    Corrupt { path: PathBuf, detail: String },
    #[error("{path} is the state of {saved}, and this learner is {this}; give it another --state-dir or move the file away")]
    Foreign {
        path: PathBuf,
        saved: Box<Identity>,
        this: Box<Identity>,
    },
    #[error("encoding the learner state for {path}: {detail}; the file is left as it was")]
    Encode { path: PathBuf, detail: String },
}

/// The state file inside `dir`.
pub fn path(dir: &Path) -> PathBuf {
    dir.join(FILE)
}

/// Loads the state kept in `dir`, if there is one, with whose it is; a file whose checksum
/// does not match its state is refused as damaged.
pub fn load(dir: &Path) -> Result<Option<(Identity, LearnerState)>, StoreError> {
    let p = path(dir);
    let bytes = match std::fs::read(&p) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(source) => return Err(StoreError::Io { path: p, source }),
    };
    let corrupt = |detail: String| StoreError::Corrupt {
        path: p.clone(),
        detail,
    };
    let (format, rest): (u16, &[u8]) =
        postcard::take_from_bytes(&bytes).map_err(|e| corrupt(e.to_string()))?;
    if format != FORMAT {
        return Err(corrupt(format!("format {format}, want {FORMAT}")));
    }
    let (id, rest): (Identity, &[u8]) =
        postcard::take_from_bytes(rest).map_err(|e| corrupt(e.to_string()))?;
    let (sum, rest): (u32, &[u8]) =
        postcard::take_from_bytes(rest).map_err(|e| corrupt(e.to_string()))?;
    if crc32fast::hash(rest) != sum {
        return Err(corrupt(
            "its checksum does not match: the file is damaged".into(),
        ));
    }
    let (state, rest): (LearnerState, &[u8]) =
        postcard::take_from_bytes(rest).map_err(|e| corrupt(e.to_string()))?;
    if !rest.is_empty() {
        return Err(corrupt(format!("{} trailing bytes", rest.len())));
    }
    Ok(Some((id, state)))
}

/// The state kept in `dir` for the learner `this`, if there is one; another's is refused by
/// name.
pub fn load_for(dir: &Path, this: &Identity) -> Result<Option<LearnerState>, StoreError> {
    match load(dir)? {
        Some((saved, state)) if saved == *this => Ok(Some(state)),
        Some((saved, _)) => Err(StoreError::Foreign {
            path: path(dir),
            saved: Box::new(saved),
            this: Box::new(this.clone()),
        }),
        None => Ok(None),
    }
}

/// Saves `state` into `dir` atomically.
pub fn save(dir: &Path, id: &Identity, state: &LearnerState) -> Result<(), StoreError> {
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| StoreError::Io { path, source }
    };
    let encode = |e: postcard::Error| StoreError::Encode {
        path: path(dir),
        detail: e.to_string(),
    };
    let body = postcard::to_stdvec(state).map_err(encode)?;
    let mut bytes = postcard::to_stdvec(&FORMAT).map_err(encode)?;
    bytes.extend(postcard::to_stdvec(id).map_err(encode)?);
    bytes.extend(postcard::to_stdvec(&crc32fast::hash(&body)).map_err(encode)?);
    bytes.extend(body);
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let tmp = dir.join(format!("{FILE}.tmp"));
    {
        use std::io::Write;
        let mut f = std::fs::File::create(&tmp).map_err(io(&tmp))?;
        f.write_all(&bytes).map_err(io(&tmp))?;
        f.sync_all().map_err(io(&tmp))?;
    }
    let p = path(dir);
    std::fs::rename(&tmp, &p).map_err(io(&p))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use gannet_neural::Bins;

    fn state() -> LearnerState {
        LearnerState {
            setup: "reach".into(),
            kept: crate::Kept {
                bins: Bins::new(vec![]),
                net: None,
                last_cost: 0.5,
            },
            version: 4,
            trained_through_goal: Some(3),
            observations: 99,
            missed_frames: 1,
            missed_goals: 0,
            memory: vec![1, 2, 3],
            epoch: 9,
        }
    }

    fn id() -> Identity {
        Identity {
            robot: "oscar6".into(),
            setup: "reach".into(),
            seed: 1,
            settings: 0xdead_beef,
        }
    }

    #[test]
    fn saves_atomically_and_loads_back() {
        let dir = std::env::temp_dir().join(format!("gannet-store-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        assert_eq!(load(&dir).unwrap(), None);
        save(&dir, &id(), &state()).unwrap();
        assert_eq!(load(&dir).unwrap(), Some((id(), state())));
        assert_eq!(load_for(&dir, &id()).unwrap(), Some(state()));
        assert!(!dir.join(format!("{FILE}.tmp")).exists());
        // Another robot's, seed's or settings' state is refused by name.
        for other in [
            Identity {
                robot: "kuka_kr6".into(),
                ..id()
            },
            Identity { seed: 2, ..id() },
            Identity {
                settings: 1,
                ..id()
            },
        ] {
            let e = load_for(&dir, &other).unwrap_err().to_string();
            assert!(e.contains(FILE) && e.contains("another --state-dir"), "{e}");
        }
        // A flipped byte inside the state is caught by the checksum.
        let mut bytes = std::fs::read(path(&dir)).unwrap();
        let last = bytes.len() - 2;
        bytes[last] ^= 0x10;
        std::fs::write(path(&dir), &bytes).unwrap();
        let e = load(&dir).unwrap_err().to_string();
        assert!(e.contains("checksum"), "{e}");
        // A damaged file is refused with its name, not silently replaced.
        std::fs::write(path(&dir), b"\x01garbage").unwrap();
        let e = load(&dir).unwrap_err().to_string();
        assert!(e.contains(FILE) && e.contains("move it away"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
