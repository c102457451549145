//! The learner's state directory: bins and weights in one file, written atomically
//! (a temporary file, synced, then renamed over the old one).

use std::path::{Path, PathBuf};

use thiserror::Error;

use crate::learner::LearnerState;

const FILE: &str = "learner-state.postcard";
/// Bumped when [`LearnerState`]'s layout changes.
const FORMAT: u16 = 4;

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
    #[error("encoding the learner state for {path}: {detail}; the file is left as it was")]
    Encode { path: PathBuf, detail: String },
}

/// The state file inside `dir`.
pub fn path(dir: &Path) -> PathBuf {
    dir.join(FILE)
}

/// Loads the state kept in `dir`, if there is one.
pub fn load(dir: &Path) -> Result<Option<LearnerState>, StoreError> {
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
    let (state, rest): (LearnerState, &[u8]) =
        postcard::take_from_bytes(rest).map_err(|e| corrupt(e.to_string()))?;
    if !rest.is_empty() {
        return Err(corrupt(format!("{} trailing bytes", rest.len())));
    }
    Ok(Some(state))
}

/// Saves `state` into `dir` atomically.
pub fn save(dir: &Path, state: &LearnerState) -> Result<(), StoreError> {
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| StoreError::Io { path, source }
    };
    let encode = |e: postcard::Error| StoreError::Encode {
        path: path(dir),
        detail: e.to_string(),
    };
    let mut bytes = postcard::to_stdvec(&FORMAT).map_err(encode)?;
    bytes.extend(postcard::to_stdvec(state).map_err(encode)?);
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
        }
    }

    #[test]
    fn saves_atomically_and_loads_back() {
        let dir = std::env::temp_dir().join(format!("gannet-store-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        assert_eq!(load(&dir).unwrap(), None);
        save(&dir, &state()).unwrap();
        assert_eq!(load(&dir).unwrap(), Some(state()));
        assert!(!dir.join(format!("{FILE}.tmp")).exists());
        // A damaged file is refused with its name, not silently replaced.
        std::fs::write(path(&dir), b"\x01garbage").unwrap();
        let e = load(&dir).unwrap_err().to_string();
        assert!(e.contains(FILE) && e.contains("move it away"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
