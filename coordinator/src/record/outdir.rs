//! The output directory is published atomically: everything is written into `<DIR>.partial`
//! (which also holds checkpoints while the run goes on) and renamed to `<DIR>` at the end, so
//! `<DIR>` either does not exist or is complete.

use std::path::{Path, PathBuf};

/// Name of the checkpoint file inside the work directory.
pub const CHECKPOINT_FILE: &str = "checkpoint.bin";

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
        let mut work = target.as_os_str().to_owned();
        work.push(".partial");
        OutputDir {
            target: target.to_path_buf(),
            work: PathBuf::from(work),
        }
    }

    /// The checkpoint path.
    pub fn checkpoint(&self) -> PathBuf {
        self.work.join(CHECKPOINT_FILE)
    }

    /// Creates the work directory if needed.
    pub fn ensure_work(&self) -> std::io::Result<()> {
        std::fs::create_dir_all(&self.work)
    }

    /// Removes the checkpoint and renames the work directory to the target.
    pub fn publish(&self) -> std::io::Result<()> {
        let cp = self.checkpoint();
        if cp.exists() {
            std::fs::remove_file(cp)?;
        }
        std::fs::rename(&self.work, &self.target)
    }
}
