//! The learner's state directory: bins and weights in one file (`gannet-store`: written
//! atomically and synced, naming whose state it is, with a checksum).

use std::path::{Path, PathBuf};

use gannet_store::StateFile;
pub use gannet_store::{Identity, StoreError};

use crate::learner::LearnerState;

/// The learner's file; its format is bumped when [`LearnerState`]'s layout changes. Saves
/// wait for the disk: the bins are the fruit of the whole run.
const FILE: StateFile = StateFile {
    file: "learner-state.postcard",
    what: "learner",
    format: 10,
    sync: true,
};

/// The state file inside `dir`.
pub fn path(dir: &Path) -> PathBuf {
    FILE.path(dir)
}

/// Loads the state kept in `dir`, if there is one, with whose it is; a file whose checksum
/// does not match its state is refused as damaged.
pub fn load(dir: &Path) -> Result<Option<(Identity, LearnerState)>, StoreError> {
    FILE.load(dir)
}

/// The state kept in `dir` for the learner `this`, if there is one; another's is refused by
/// name.
pub fn load_for(dir: &Path, this: &Identity) -> Result<Option<LearnerState>, StoreError> {
    FILE.load_for(dir, this)
}

/// Saves `state` into `dir` atomically.
pub fn save(dir: &Path, id: &Identity, state: &LearnerState) -> Result<(), StoreError> {
    FILE.save(dir, id, state)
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
        assert!(!dir.join(format!("{}.tmp", FILE.file)).exists());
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
            assert!(
                e.contains(FILE.file) && e.contains("another --state-dir"),
                "{e}"
            );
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
        assert!(e.contains(FILE.file) && e.contains("move it away"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
