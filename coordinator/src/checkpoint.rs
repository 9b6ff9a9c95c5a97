//! Checkpoints: everything needed to continue a run bit for bit (the resolved spec, how the
//! slaves were launched, the master's surface state, both slaves' state blobs, the samples
//! recorded so far), encoded with serde + bincode 2 and written atomically (temp file beside
//! the target, fsync, rename), so a crash never leaves a half-written checkpoint.

use crate::app::LaunchPlan;
use crate::master::{MasterState, Timing};
use crate::record::Recorder;
use crate::settings::CoordinatorSpec;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Format version of the checkpoint file; bumped when [`Checkpoint`] changes.
pub const CHECKPOINT_FORMAT: u32 = 3;

/// One checkpoint.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Checkpoint {
    /// [`CHECKPOINT_FORMAT`] of the writer.
    pub format: u32,
    /// The resolved spec as TOML.
    pub spec_toml: String,
    /// The `[coordinator]` section.
    pub settings: CoordinatorSpec,
    /// How the slaves were launched.
    pub launch: LaunchPlan,
    /// Master and slave states.
    pub master: MasterState,
    /// Samples so far.
    pub recorder: Recorder,
    /// Time spent so far.
    pub timing: Timing,
}

/// Why a checkpoint could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// A file operation failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The file is not a checkpoint of this format.
    #[error("{path}: not a readable checkpoint: {message}")]
    Format {
        /// The file.
        path: PathBuf,
        /// Why.
        message: String,
    },
}

fn config() -> bincode::config::Configuration {
    bincode::config::standard()
}

impl Checkpoint {
    /// Writes `self` to `path` atomically.
    pub fn write_atomic(&self, path: &Path) -> Result<(), CheckpointError> {
        let io = |source| CheckpointError::Io {
            path: path.to_path_buf(),
            source,
        };
        let bytes =
            bincode::serde::encode_to_vec(self, config()).map_err(|e| CheckpointError::Format {
                path: path.to_path_buf(),
                message: e.to_string(),
            })?;
        let mut tmp = path.as_os_str().to_owned();
        tmp.push(".tmp");
        let tmp = PathBuf::from(tmp);
        let mut f = std::fs::File::create(&tmp).map_err(io)?;
        f.write_all(&bytes).map_err(io)?;
        f.sync_all().map_err(io)?;
        std::fs::rename(&tmp, path).map_err(io)
    }

    /// Reads a checkpoint written by [`Checkpoint::write_atomic`].
    pub fn read(path: &Path) -> Result<Checkpoint, CheckpointError> {
        let bytes = std::fs::read(path).map_err(|source| CheckpointError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let format = |message: String| CheckpointError::Format {
            path: path.to_path_buf(),
            message,
        };
        let (cp, used): (Checkpoint, usize) = bincode::serde::decode_from_slice(&bytes, config())
            .map_err(|e| format(e.to_string()))?;
        if used != bytes.len() {
            return Err(format(format!("{} trailing bytes", bytes.len() - used)));
        }
        if cp.format != CHECKPOINT_FORMAT {
            return Err(format(format!(
                "format {} but this coordinator reads {CHECKPOINT_FORMAT}",
                cp.format
            )));
        }
        Ok(cp)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::app::Slaves;
    use shared::slave::SurfaceMesh;

    fn sample() -> Checkpoint {
        let mesh = SurfaceMesh {
            triangles: vec![[0, 1, 2]],
            initial: (0..18).map(|i| i as f64 * 0.1).collect(),
        };
        Checkpoint {
            format: CHECKPOINT_FORMAT,
            spec_toml: "[run]\nperiods = 1.0\n".into(),
            settings: CoordinatorSpec::default(),
            launch: LaunchPlan {
                slaves: Slaves::InProcessTestDoubles,
                timeout_s: 3.0,
                checkpoint_every: Some(0.5),
            },
            master: MasterState {
                step: 7,
                surface: mesh.initial.clone(),
                fluid: vec![1, 2, 3],
                solid: vec![],
                frame: crate::master::GridFrame {
                    velocity: [-0.01, 0.0, 0.0],
                    displacement: [-3.5, 0.0, 0.0],
                },
                previous_forces: vec![0.25; 9],
            },
            recorder: Recorder::new(&mesh, 40.0, 5),
            timing: Timing::default(),
        }
    }

    #[test]
    fn round_trip_and_refusals() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("cp.bin");
        let cp = sample();
        cp.write_atomic(&path).unwrap();
        assert!(!dir.path().join("cp.bin.tmp").exists());
        let back = Checkpoint::read(&path).unwrap();
        assert_eq!(back.master.step, 7);
        assert_eq!(back.master.fluid, vec![1, 2, 3]);
        assert_eq!(back.master.frame, cp.master.frame);
        assert_eq!(back.settings, cp.settings);
        assert_eq!(back.recorder, cp.recorder);
        assert_eq!(back.launch, cp.launch);

        let mut bytes = std::fs::read(&path).unwrap();
        bytes.push(0);
        std::fs::write(&path, &bytes).unwrap();
        let err = Checkpoint::read(&path).unwrap_err().to_string();
        assert!(err.contains("trailing"), "{err}");
        std::fs::write(&path, b"not a checkpoint").unwrap();
        assert!(matches!(
            Checkpoint::read(&path),
            Err(CheckpointError::Format { .. })
        ));
        let missing = dir.path().join("missing.bin");
        let err = Checkpoint::read(&missing).unwrap_err().to_string();
        assert!(err.contains("missing.bin"), "{err}");
    }
}
