//! The output directory is published by the workspace's one policy ([`shared::files`]):
//! everything is written into `<DIR>.partial` (which also holds checkpoints while the run goes
//! on) and renamed to `<DIR>` at the end, so `<DIR>` either does not exist or is complete. A
//! failed run that can be resumed keeps `<DIR>.partial`, with the reason in
//! [`shared::files::FAILURE_FILE`]; one that cannot is removed (`crate::app`), so a rerun is
//! not refused.

use std::path::{Path, PathBuf};

/// Name of the newest checkpoint inside the work directory.
pub const CHECKPOINT_FILE: &str = "checkpoint.bin";

/// Name of the checkpoint before the newest (see `crate::checkpoint`).
pub const PREVIOUS_CHECKPOINT_FILE: &str = "checkpoint.prev.bin";

/// The final and the work directory of one run.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OutputDir {
    /// Where the results appear at the end.
    pub target: PathBuf,
    /// Where they are written first.
    pub work: PathBuf,
}

impl OutputDir {
    /// The pair for `target`.
    pub fn new(target: &Path) -> OutputDir {
        OutputDir {
            target: target.to_path_buf(),
            work: shared::files::partial_path(target),
        }
    }

    /// The newest checkpoint's path.
    pub fn checkpoint(&self) -> PathBuf {
        self.work.join(CHECKPOINT_FILE)
    }

    /// The previous checkpoint's path.
    pub fn previous_checkpoint(&self) -> PathBuf {
        self.work.join(PREVIOUS_CHECKPOINT_FILE)
    }

    /// Whether the run has a checkpoint to continue from (newest or previous).
    pub fn has_checkpoint(&self) -> bool {
        self.checkpoint().exists() || self.previous_checkpoint().exists()
    }

    /// Creates the work directory if needed.
    pub fn ensure_work(&self) -> std::io::Result<()> {
        std::fs::create_dir_all(&self.work)
    }

    /// Removes the checkpoints (and what a crash or a damaged file left of them) and renames
    /// the work directory to the target.
    pub fn publish(&self) -> std::io::Result<()> {
        let newest = self.checkpoint();
        let leftovers = [
            shared::files::temporary_path(&newest),
            self.work.join(format!("{CHECKPOINT_FILE}.corrupt")),
            self.previous_checkpoint(),
            newest,
        ];
        for f in leftovers {
            if f.exists() {
                std::fs::remove_file(f)?;
            }
        }
        shared::files::publish(&self.work, &self.target, false)
    }
}
