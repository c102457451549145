//! gannet-store: a service's state file in its `--state-dir`.
//!
//! One file per service, written atomically (a temporary file, then renamed over the old
//! one). The file names whose state it is ([`Identity`]: robot, setup, seed and a hash of the
//! settings that shape it) and carries a CRC-32 of the state, so a service never resumes
//! another's state or a damaged one; both are refused by name with what to do.
//!
//! [`StateFile::sync`] chooses whether a save waits for the disk: the learner's state is
//! worth a power cut, the plant's and the experiment's (saved every step or goal) need only
//! survive their process being killed, which the rename alone gives.

use std::path::{Path, PathBuf};

use serde::{de::DeserializeOwned, Deserialize, Serialize};
use thiserror::Error;

/// Whose state a file holds.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Identity {
    pub robot: String,
    pub setup: String,
    pub seed: u64,
    /// A hash of the service's settings (CRC-32 of their description).
    pub settings: u32,
}

impl Identity {
    /// The identity of a state shaped by `settings` (any description that changes when they
    /// do, e.g. their `Debug` text).
    pub fn new(robot: &str, setup: &str, seed: u64, settings: &str) -> Self {
        Self {
            robot: robot.into(),
            setup: setup.into(),
            seed,
            settings: crc32fast::hash(settings.as_bytes()),
        }
    }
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
    #[error("{path}: not a {what} state of this version ({detail}); move it away to start afresh")]
    Corrupt {
        path: PathBuf,
        what: &'static str,
        detail: String,
    },
    #[error("{path} is the state of {saved}, and this {what} is {this}; give it another --state-dir or move the file away")]
    Foreign {
        path: PathBuf,
        what: &'static str,
        saved: Box<Identity>,
        this: Box<Identity>,
    },
    #[error("encoding the {what} state for {path}: {detail}; the file is left as it was")]
    Encode {
        path: PathBuf,
        what: &'static str,
        detail: String,
    },
}

/// Where a service keeps its state, and whose it is.
#[derive(Debug, Clone)]
pub struct Keep {
    pub dir: PathBuf,
    pub id: Identity,
}

/// One service's state file: its name, the service it is for, and the layout version of
/// the state it holds.
#[derive(Debug, Clone, Copy)]
pub struct StateFile {
    /// File name inside the state directory.
    pub file: &'static str,
    /// The service, as messages name it ("learner").
    pub what: &'static str,
    /// Bumped when the state's layout changes.
    pub format: u16,
    /// Whether a save waits until the file is on the disk.
    pub sync: bool,
}

impl StateFile {
    /// The state file inside `dir`.
    pub fn path(&self, dir: &Path) -> PathBuf {
        dir.join(self.file)
    }

    /// Loads the state kept in `dir`, if there is one, with whose it is; a file whose
    /// checksum does not match its state is refused as damaged.
    pub fn load<T: DeserializeOwned>(
        &self,
        dir: &Path,
    ) -> Result<Option<(Identity, T)>, StoreError> {
        let p = self.path(dir);
        let bytes = match std::fs::read(&p) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(source) => return Err(StoreError::Io { path: p, source }),
        };
        let corrupt = |detail: String| StoreError::Corrupt {
            path: p.clone(),
            what: self.what,
            detail,
        };
        let (format, rest): (u16, &[u8]) =
            postcard::take_from_bytes(&bytes).map_err(|e| corrupt(e.to_string()))?;
        if format != self.format {
            return Err(corrupt(format!("format {format}, want {}", self.format)));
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
        let (state, rest): (T, &[u8]) =
            postcard::take_from_bytes(rest).map_err(|e| corrupt(e.to_string()))?;
        if !rest.is_empty() {
            return Err(corrupt(format!("{} trailing bytes", rest.len())));
        }
        Ok(Some((id, state)))
    }

    /// The state kept in `dir` for `this`, if there is one; another's is refused by name.
    pub fn load_for<T: DeserializeOwned>(
        &self,
        dir: &Path,
        this: &Identity,
    ) -> Result<Option<T>, StoreError> {
        match self.load(dir)? {
            Some((saved, state)) if saved == *this => Ok(Some(state)),
            Some((saved, _)) => Err(StoreError::Foreign {
                path: self.path(dir),
                what: self.what,
                saved: Box::new(saved),
                this: Box::new(this.clone()),
            }),
            None => Ok(None),
        }
    }

    /// Saves `state` into `dir` atomically.
    pub fn save<T: Serialize>(
        &self,
        dir: &Path,
        id: &Identity,
        state: &T,
    ) -> Result<(), StoreError> {
        let io = |path: &Path| {
            let path = path.to_path_buf();
            move |source| StoreError::Io { path, source }
        };
        let encode = |e: postcard::Error| StoreError::Encode {
            path: self.path(dir),
            what: self.what,
            detail: e.to_string(),
        };
        let body = postcard::to_stdvec(state).map_err(encode)?;
        let mut bytes = postcard::to_stdvec(&self.format).map_err(encode)?;
        bytes.extend(postcard::to_stdvec(id).map_err(encode)?);
        bytes.extend(postcard::to_stdvec(&crc32fast::hash(&body)).map_err(encode)?);
        bytes.extend(body);
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        let tmp = dir.join(format!("{}.tmp", self.file));
        {
            use std::io::Write;
            let mut f = std::fs::File::create(&tmp).map_err(io(&tmp))?;
            f.write_all(&bytes).map_err(io(&tmp))?;
            if self.sync {
                f.sync_all().map_err(io(&tmp))?;
            }
        }
        let p = self.path(dir);
        std::fs::rename(&tmp, &p).map_err(io(&p))?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    const FILE: StateFile = StateFile {
        file: "thing-state.postcard",
        what: "thing",
        format: 3,
        sync: false,
    };

    fn id() -> Identity {
        Identity::new("oscar6", "reach", 1, "settings")
    }

    #[test]
    fn saves_atomically_and_loads_back_and_refuses_another_or_a_damaged_state() {
        let dir = std::env::temp_dir().join(format!("gannet-store-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let state = (vec![1.5f64, -2.0], "x".to_string());
        assert_eq!(FILE.load::<(Vec<f64>, String)>(&dir).unwrap(), None);
        FILE.save(&dir, &id(), &state).unwrap();
        assert_eq!(FILE.load(&dir).unwrap(), Some((id(), state.clone())));
        assert_eq!(FILE.load_for(&dir, &id()).unwrap(), Some(state.clone()));
        assert!(!dir.join("thing-state.postcard.tmp").exists());
        // Another robot's, seed's or settings' state is refused by name.
        for other in [
            Identity::new("kuka_kr6", "reach", 1, "settings"),
            Identity::new("oscar6", "reach", 2, "settings"),
            Identity::new("oscar6", "reach", 1, "other settings"),
        ] {
            let e = FILE
                .load_for::<(Vec<f64>, String)>(&dir, &other)
                .unwrap_err()
                .to_string();
            assert!(
                e.contains(FILE.file) && e.contains("another --state-dir"),
                "{e}"
            );
            assert!(e.contains("this thing is"), "{e}");
        }
        // A flipped byte inside the state is caught by the checksum.
        let mut bytes = std::fs::read(FILE.path(&dir)).unwrap();
        let last = bytes.len() - 2;
        bytes[last] ^= 0x10;
        std::fs::write(FILE.path(&dir), &bytes).unwrap();
        let e = FILE
            .load::<(Vec<f64>, String)>(&dir)
            .unwrap_err()
            .to_string();
        assert!(e.contains("checksum"), "{e}");
        // A damaged file or another format is refused with its name, not silently replaced.
        std::fs::write(FILE.path(&dir), b"\x01garbage").unwrap();
        let e = FILE
            .load::<(Vec<f64>, String)>(&dir)
            .unwrap_err()
            .to_string();
        assert!(e.contains(FILE.file) && e.contains("move it away"), "{e}");
        assert!(e.contains("not a thing state"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
